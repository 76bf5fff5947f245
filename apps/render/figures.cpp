// SPDX-License-Identifier: BSD-3-Clause
// Height maps, routes over maps, and the Figure 5 / Figure 6 compositions.

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "render/draw_detail.hpp"
#include "render/render.hpp"

namespace undergrowth::render {

namespace {

using detail::HAlign;
using detail::VAlign;

constexpr int kColorbarGap = 10;
constexpr int kPanelGap = 24;  // between panels of a row: keeps "10" and "0" tick labels apart
const cv::Scalar kMarkerColor(40, 40, 215);  // BGR red

// World x, y [m] -> raster pixel (sub-pixel), for a raster of `size` covering geometry `g`.
cv::Point2d world_to_raster(const GridGeometry& g, cv::Size size, const Eigen::Vector2d& p) {
  const double sx = size.width / (g.cols * g.resolution);
  const double sy = size.height / (g.rows * g.resolution);
  return {(p.x() - g.origin.x()) * sx, size.height - (p.y() - g.origin.y()) * sy};
}

void draw_routes(cv::Mat& raster,
                 const GridGeometry& g,
                 const std::vector<Route>& routes,
                 const std::vector<Marker>& markers) {
  constexpr int kShift = 4;
  constexpr double kSub = 1 << kShift;
  const auto to_fixed = [&](const Eigen::Vector2d& p) {
    const cv::Point2d q = world_to_raster(g, raster.size(), p);
    return cv::Point(static_cast<int>(std::lround(std::clamp(q.x * kSub, -1e6, 1e6))),
                     static_cast<int>(std::lround(std::clamp(q.y * kSub, -1e6, 1e6))));
  };
  // Halos first, so that a later route's halo never cuts an earlier route's line.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t k = 0; k < routes.size(); ++k) {
      const Route& route = routes[k];
      const cv::Scalar color = pass == 0 ? detail::kWhite : route.color.value_or(palette_color(k));
      const int thickness = pass == 0 ? 6 : 3;
      std::vector<cv::Point> run;
      const auto flush = [&]() {
        if (run.size() > 1)
          cv::polylines(raster, run, false, color, thickness, cv::LINE_AA, kShift);
        run.clear();
      };
      for (const Eigen::Vector2d& p : route.points) {
        if (!p.allFinite()) {
          flush();
          continue;
        }
        run.push_back(to_fixed(p));
      }
      flush();
      // A dot at the first finite point marks the start.
      for (const Eigen::Vector2d& p : route.points) {
        if (!p.allFinite()) continue;
        cv::circle(raster, to_fixed(p), static_cast<int>((pass == 0 ? 7 : 5) * kSub), color,
                   cv::FILLED, cv::LINE_AA, kShift);
        break;
      }
    }
  }
  const double px_per_m = raster.cols / (g.cols * g.resolution);
  for (const Marker& m : markers) {
    if (!m.position.allFinite()) continue;
    const cv::Point c = to_fixed(m.position);
    const double radius_px = std::max(6.0, std::isfinite(m.radius) ? m.radius * px_per_m : 6.0);
    const int r = static_cast<int>(std::lround(radius_px * kSub));
    cv::circle(raster, c, r, detail::kWhite, 4, cv::LINE_AA, kShift);
    cv::circle(raster, c, r, kMarkerColor, 2, cv::LINE_AA, kShift);
    if (m.label.empty()) continue;
    const cv::Size ts = detail::text_size(m.label, detail::kTickText);
    const int lx = std::clamp(static_cast<int>(c.x / kSub + radius_px + 4), 2,
                              std::max(2, raster.cols - ts.width - 4));
    const int ly = std::clamp(static_cast<int>(c.y / kSub) - ts.height / 2, 2,
                              std::max(2, raster.rows - ts.height - 4));
    detail::fill_rect_alpha(raster, {lx - 3, ly - 2, ts.width + 6, ts.height + 4}, detail::kWhite,
                            0.8);
    detail::put_text(raster, m.label, {lx, ly}, detail::kTickText, HAlign::kLeft, VAlign::kTop);
  }
  // Legend of route names in the top-left corner.
  std::vector<std::size_t> named;
  for (std::size_t k = 0; k < routes.size(); ++k) {
    if (!routes[k].name.empty()) named.push_back(k);
  }
  if (named.empty()) return;
  constexpr int kSwatch = 24;
  const int row_h = detail::text_size("Xy", detail::kTickText).height + 8;
  int text_w = 0;
  for (const std::size_t k : named) {
    text_w = std::max(text_w, detail::text_size(routes[k].name, detail::kTickText).width);
  }
  const cv::Rect box(6, 6, kSwatch + 18 + text_w, static_cast<int>(named.size()) * row_h + 8);
  detail::fill_rect_alpha(raster, box, detail::kWhite, 0.82);
  cv::rectangle(raster, box, detail::kAxis, 1);
  for (std::size_t i = 0; i < named.size(); ++i) {
    const Route& route = routes[named[i]];
    const int cy = box.y + 4 + static_cast<int>(i) * row_h + row_h / 2;
    cv::line(raster, {box.x + 6, cy}, {box.x + 6 + kSwatch, cy},
             route.color.value_or(palette_color(named[i])), 3, cv::LINE_AA);
    detail::put_text(raster, route.name, {box.x + 12 + kSwatch, cy}, detail::kTickText,
                     HAlign::kLeft, VAlign::kMiddle);
  }
}

cv::Mat map_figure(const Grid<float>& grid,
                   const ColorScale& scale,
                   cv::Size raster_size,
                   const std::string& title,
                   bool axes,
                   bool colorbar,
                   const std::vector<Route>& routes,
                   const std::vector<Marker>& markers) {
  cv::Mat raster = detail::rasterize_to_size(grid, scale, raster_size);
  draw_routes(raster, grid.geometry, routes, markers);
  detail::FrameOptions frame;
  frame.title = title;
  frame.x_axis = axes;
  frame.y_axis = axes;
  detail::Framed framed = detail::frame_map(raster, grid.geometry, frame);
  if (colorbar) framed = detail::attach_colorbar(framed, scale, kColorbarGap);
  return framed.image;
}

void require_same_geometry(const Grid<float>& truth, const Panel& panel, const char* row) {
  if (!detail::same_geometry(truth.geometry, panel.grid.geometry) ||
      panel.grid.data.size() != panel.grid.geometry.size()) {
    throw std::invalid_argument(
        std::string("compose_figure5: ") + row + " panel '" + panel.title + "' is " +
        std::to_string(panel.grid.rows()) + " x " + std::to_string(panel.grid.cols()) +
        " but the truth is " + std::to_string(truth.rows()) + " x " + std::to_string(truth.cols()) +
        " (origin and resolution must match too)");
  }
}

// A raster size `scale` times the grid, or fitting max_width when scale < 1 (large grids).
cv::Size scaled_size(const GridGeometry& g, double scale) {
  if (scale >= 1.0) {
    const int p = std::min(64, static_cast<int>(std::floor(scale)));
    return {g.cols * p, g.rows * p};
  }
  return {std::max(1, static_cast<int>(std::floor(g.cols * scale))),
          std::max(1, static_cast<int>(std::floor(g.rows * scale)))};
}

// One row of equally sized panels sharing the first panel's y labels, with one colour bar.
cv::Mat panel_row(const std::vector<Panel>& panels,
                  const std::vector<std::string>& titles,
                  const ColorScale& scale,
                  cv::Size raster_size) {
  std::vector<cv::Mat> images;
  cv::Rect first_plot;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const cv::Mat raster = detail::rasterize_to_size(panels[i].grid, scale, raster_size);
    detail::FrameOptions frame;
    frame.title = titles[i];
    frame.y_tick_labels = i == 0;
    const detail::Framed framed = detail::frame_map(raster, panels[i].grid.geometry, frame);
    if (i == 0) first_plot = framed.plot;
    images.push_back(framed.image);
  }
  detail::Framed row;
  row.image = stack_horizontal(images, kPanelGap, Align::kStart);
  row.plot = first_plot;
  return detail::attach_colorbar(row, scale, kColorbarGap).image;
}

std::string rmse_text(const Grid<float>& error, double factor, const std::string& unit) {
  const double e = rmse(error);
  if (!std::isfinite(e)) return "RMSE n/a";
  const double v = e * factor;
  const int decimals = v >= 100.0 ? 0 : (v >= 10.0 ? 1 : 2);
  return "RMSE " + detail::format_fixed(v, decimals) + " " + unit;
}

}  // namespace

cv::Mat draw_height_map(const Grid<float>& grid, const ColorScale& scale, const MapStyle& style) {
  return map_figure(grid, scale, detail::raster_size(grid.geometry, style.pixels_per_cell),
                    style.title, style.axes, style.colorbar, {}, {});
}

cv::Mat draw_route_on_map(const Grid<float>& grid,
                          const ColorScale& scale,
                          const std::vector<Route>& routes,
                          const std::vector<Marker>& markers,
                          const MapStyle& style) {
  return map_figure(grid, scale, detail::raster_size(grid.geometry, style.pixels_per_cell),
                    style.title, style.axes, style.colorbar, routes, markers);
}

cv::Mat compose_figure5(const Grid<float>& truth,
                        const std::vector<Panel>& maps,
                        const std::vector<Panel>& errors,
                        const Figure5Options& options) {
  if (truth.rows() <= 0 || truth.cols() <= 0 || truth.data.size() != truth.geometry.size()) {
    throw std::invalid_argument("compose_figure5: the truth grid is empty or inconsistent");
  }
  if (!errors.empty() && errors.size() != maps.size()) {
    throw std::invalid_argument("compose_figure5: " + std::to_string(errors.size()) +
                                " error panels for " + std::to_string(maps.size()) +
                                " maps (give one per map, or none)");
  }
  if (options.max_width < 400) throw std::invalid_argument("compose_figure5: max_width < 400");
  if (!std::isfinite(options.display_factor) || !(options.display_factor > 0.0)) {
    throw std::invalid_argument("compose_figure5: display_factor must be finite and > 0");
  }
  if (options.error_limit && !(std::isfinite(*options.error_limit) && *options.error_limit > 0.0)) {
    throw std::invalid_argument("compose_figure5: error_limit must be finite and > 0");
  }
  for (const Panel& p : maps) require_same_geometry(truth, p, "map");
  for (const Panel& p : errors) require_same_geometry(truth, p, "error");

  // Heights as displayed (detrended: minus the truth's quadratic surface, paper Sec. 5.1).
  Grid<float> truth_shown = truth;
  std::vector<Panel> maps_shown = maps;
  if (options.detrend) {
    const Grid<float> trend = fit_quadratic_surface(truth);
    truth_shown = subtract(truth, trend);
    for (Panel& p : maps_shown) p.grid = subtract(p.grid, trend);
  }
  std::vector<Panel> error_panels = errors;
  if (error_panels.empty()) {
    for (const Panel& p : maps)
      error_panels.push_back({p.title + " error", subtract(p.grid, truth)});
  }

  const std::string& unit = options.unit;
  const std::string height_label = (options.detrend ? "height - trend [" : "height [") + unit + "]";
  std::vector<const Grid<float>*> height_grids{&truth_shown};
  bool truth_known = false;
  for (const float v : truth_shown.data) truth_known |= std::isfinite(v);
  if (!truth_known) {
    for (const Panel& p : maps_shown) height_grids.push_back(&p.grid);
  }
  const ColorScale height_scale =
      robust_scale(height_grids, options.height_lo_pct, options.height_hi_pct, height_label,
                   options.height_map, options.display_factor);
  std::vector<const Grid<float>*> error_grids;
  for (const Panel& p : error_panels) error_grids.push_back(&p.grid);
  ColorScale error_scale = symmetric_scale(
      error_grids, options.error_pct, "estimate - truth [" + unit + "]", options.display_factor);
  if (options.error_limit) {
    error_scale.min = -*options.error_limit;
    error_scale.max = *options.error_limit;
  }

  // Cell size: the largest whole number of pixels per cell that fits max_width, from the frame
  // overhead measured on a probe panel (first panel with y labels, others without).
  const std::size_t n = maps.size();
  const cv::Mat probe_raster(truth.rows(), truth.cols(), CV_8UC3, detail::kWhite);
  detail::FrameOptions probe;
  probe.title = "x";
  const int first_overhead =
      detail::frame_map(probe_raster, truth.geometry, probe).image.cols - probe_raster.cols;
  probe.y_tick_labels = false;
  const int other_overhead = detail::frame_map(probe_raster, truth.geometry, probe).image.cols -
                             probe_raster.cols + kPanelGap;
  const int bar_w = detail::colorbar_image(error_scale, 100, 10, 44, true).cols + kColorbarGap + 20;
  const int columns = static_cast<int>(std::max<std::size_t>(n, 1));
  const int fixed = first_overhead + (columns - 1) * other_overhead + bar_w;
  const double small_scale =
      std::min(64.0, static_cast<double>(options.max_width - fixed) / (columns * truth.cols()));
  const cv::Size small = scaled_size(truth.geometry, std::max(small_scale, 0.05));
  // The truth is drawn about twice as large, but no wider than half the figure.
  const double big_limit = 0.5 * options.max_width / truth.cols();
  const double big_scale = n == 0 ? small_scale
                                  : std::max(std::min(2.0 * small.width / truth.cols(), big_limit),
                                             static_cast<double>(small.width) / truth.cols());
  const cv::Size big = scaled_size(truth.geometry, std::max(big_scale, 0.05));

  std::vector<cv::Mat> rows;
  const std::string truth_title =
      options.detrend ? "Ground truth (quadratic trend removed)" : "Ground truth";
  rows.push_back(map_figure(truth_shown, height_scale, big, truth_title, true, true, {}, {}));
  if (n > 0) {
    std::vector<std::string> map_titles;
    for (const Panel& p : maps_shown) map_titles.push_back(p.title);
    rows.push_back(panel_row(maps_shown, map_titles, height_scale, small));
    std::vector<std::string> error_titles;
    for (const Panel& p : error_panels) {
      error_titles.push_back(options.show_rmse
                                 ? p.title + ", " + rmse_text(p.grid, options.display_factor, unit)
                                 : p.title);
    }
    rows.push_back(panel_row(error_panels, error_titles, error_scale, small));
  }
  return add_title(stack_vertical(rows, 16, Align::kCenter), options.title);
}

cv::Mat compose_figure6(const std::vector<Series>& runs,
                        const std::vector<Interval>& hazards,
                        const Grid<float>& map,
                        const std::vector<Route>& routes,
                        const std::vector<Marker>& markers,
                        const Figure6Options& options) {
  const cv::Mat plot = draw_line_plot(runs, hazards, options.plot);
  if (map.rows() <= 0 || map.cols() <= 0) {
    throw std::invalid_argument("compose_figure6: the map grid is empty");
  }
  const ColorScale scale = options.map_scale.value_or(
      robust_scale({&map}, 1.0, 99.0, "height [mm]", ColorMap::kViridis, 1000.0));
  // Fit the map panel (with axes and colour bar, ~190 px) to the plot's width, at most 700 px
  // high; whole pixels per cell when the grid is small enough.
  const double fit_w = static_cast<double>(options.plot.size.width - 190) / map.cols();
  const double fit_h = 700.0 / map.rows();
  const cv::Size raster = scaled_size(map.geometry, std::max(std::min(fit_w, fit_h), 0.05));
  const cv::Mat map_panel =
      map_figure(map, scale, raster, options.map_title, true, true, routes, markers);
  return add_title(stack_vertical({plot, map_panel}, 16, Align::kCenter), options.title);
}

}  // namespace undergrowth::render
