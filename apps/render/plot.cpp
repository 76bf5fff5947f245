// SPDX-License-Identifier: BSD-3-Clause
// Line plots: palette, max filter, axes, legend, intervals, reference lines.

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "render/draw_detail.hpp"
#include "render/render.hpp"

namespace undergrowth::render {

cv::Scalar palette_color(std::size_t index) {
  // Tableau 10, RGB.
  constexpr std::array<std::array<int, 3>, 10> kRgb{{{31, 119, 180},
                                                     {255, 127, 14},
                                                     {44, 160, 44},
                                                     {214, 39, 40},
                                                     {148, 103, 189},
                                                     {140, 86, 75},
                                                     {227, 119, 194},
                                                     {127, 127, 127},
                                                     {188, 189, 34},
                                                     {23, 190, 207}}};
  const std::array<int, 3>& c = kRgb[index % kRgb.size()];
  return {static_cast<double>(c[2]), static_cast<double>(c[1]), static_cast<double>(c[0])};
}

std::vector<double> max_filter(const std::vector<double>& x,
                               const std::vector<double>& y,
                               double window) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("max_filter: x and y sizes differ (" + std::to_string(x.size()) +
                                " vs " + std::to_string(y.size()) + ")");
  }
  if (!std::isfinite(window) || window < 0.0) {
    throw std::invalid_argument("max_filter: window must be finite and >= 0, got " +
                                std::to_string(window));
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> order;  // indices with finite x, which must be non-decreasing
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) continue;
    if (!order.empty() && x[i] < x[order.back()]) {
      throw std::invalid_argument("max_filter: x must be non-decreasing (x[" + std::to_string(i) +
                                  "] < an earlier x)");
    }
    order.push_back(i);
  }
  std::vector<double> out(y.size(), kNaN);
  if (window == 0.0) {
    for (const std::size_t i : order) out[i] = y[i];
    return out;
  }
  const double half = 0.5 * window;
  // Sliding window over `order`: [lo, hi) holds x within [x_i - half, x_i + half]; `best` is a
  // monotone deque of positions whose y decreases from the front (the window's max).
  std::deque<std::size_t> best;
  std::size_t hi = 0;
  std::size_t lo = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const double xi = x[order[k]];
    while (hi < order.size() && x[order[hi]] <= xi + half) {
      const double v = y[order[hi]];
      if (std::isfinite(v)) {
        while (!best.empty() && y[order[best.back()]] <= v) best.pop_back();
        best.push_back(hi);
      }
      ++hi;
    }
    while (lo < hi && x[order[lo]] < xi - half) ++lo;
    while (!best.empty() && best.front() < lo) best.pop_front();
    out[order[k]] = best.empty() ? kNaN : y[order[best.front()]];
  }
  return out;
}

namespace {

using detail::HAlign;
using detail::VAlign;

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  [[nodiscard]] bool valid() const { return lo <= hi; }
  // A non-empty span: widened around a single value, [0, 1] when nothing was added.
  void finish(double pad_fraction) {
    if (!valid()) {
      lo = 0.0;
      hi = 1.0;
      return;
    }
    if (hi - lo <= 0.0) {
      const double d = std::max(0.5, 0.05 * std::fabs(lo));
      lo -= d;
      hi += d;
      return;
    }
    const double pad = pad_fraction * (hi - lo);
    lo -= pad;
    hi += pad;
  }
};

// Dashed horizontal line inside `image`.
void dashed_hline(cv::Mat& image, int x0, int x1, int y, const cv::Scalar& color) {
  for (int x = x0; x < x1; x += 12) {
    cv::line(image, {x, y}, {std::min(x + 7, x1), y}, color, 1, cv::LINE_AA);
  }
}

const cv::Scalar kIntervalFill(110, 110, 235);  // light red (BGR), blended
const cv::Scalar kIntervalEdge(60, 60, 200);
const cv::Scalar kReference(40, 40, 40);

}  // namespace

cv::Mat draw_line_plot(const std::vector<Series>& series,
                       const std::vector<Interval>& intervals,
                       const PlotOptions& options) {
  if (options.size.width < 240 || options.size.height < 160) {
    throw std::invalid_argument("draw_line_plot: size must be at least 240 x 160 px");
  }
  if (options.y_min && options.y_max && !(*options.y_min < *options.y_max)) {
    throw std::invalid_argument("draw_line_plot: need y_min < y_max");
  }
  if ((options.y_min && !std::isfinite(*options.y_min)) ||
      (options.y_max && !std::isfinite(*options.y_max))) {
    throw std::invalid_argument("draw_line_plot: y_min / y_max must be finite");
  }
  if (options.max_filter_window < 0.0 || !std::isfinite(options.max_filter_window)) {
    throw std::invalid_argument("draw_line_plot: max_filter_window must be finite and >= 0");
  }
  // The y values to draw (max-filtered when asked), and the data ranges.
  std::vector<std::vector<double>> ys(series.size());
  std::vector<bool> has_data(series.size(), false);
  Range xr;
  Range yr;
  for (std::size_t s = 0; s < series.size(); ++s) {
    const Series& se = series[s];
    if (se.x.size() != se.y.size()) {
      throw std::invalid_argument("draw_line_plot: series '" + se.name + "' has " +
                                  std::to_string(se.x.size()) + " x but " +
                                  std::to_string(se.y.size()) + " y values");
    }
    if (se.thickness < 1 || se.thickness > 10) {
      throw std::invalid_argument("draw_line_plot: series '" + se.name +
                                  "' thickness must be in [1, 10]");
    }
    ys[s] =
        options.max_filter_window > 0.0 ? max_filter(se.x, se.y, options.max_filter_window) : se.y;
    for (std::size_t i = 0; i < se.x.size(); ++i) {
      if (std::isfinite(se.x[i]) && std::isfinite(ys[s][i])) {
        has_data[s] = true;
        xr.add(se.x[i]);
        yr.add(ys[s][i]);
      }
    }
  }
  const bool any_data = xr.valid();
  if (any_data) {
    for (const ReferenceLine& ref : options.reference_lines) yr.add(ref.y);
    if (options.include_zero) yr.add(0.0);
  }
  xr.finish(0.0);
  yr.finish(0.06);
  if (options.y_min) yr.lo = *options.y_min;
  if (options.y_max) yr.hi = *options.y_max;
  if (!(yr.hi > yr.lo)) yr.hi = yr.lo + 1.0;  // one fixed limit beyond all the data

  // Layout: title, legend row(s), plot area, x ticks, x label; y label and ticks on the left.
  const int w = options.size.width;
  const int h = options.size.height;
  const int tick_h = detail::text_size("0", detail::kTickText).height;
  const int label_h = detail::text_size("Xy", detail::kLabelText).height;
  const std::vector<double> yt_probe = detail::nice_ticks(yr.lo, yr.hi, std::max(3, h / 70));
  const double ystep = yt_probe.size() > 1 ? yt_probe[1] - yt_probe[0] : 1.0;
  int ytick_w = 0;
  for (const double v : yt_probe) {
    ytick_w = std::max(ytick_w,
                       detail::text_size(detail::format_tick(v, ystep), detail::kTickText).width);
  }

  // Legend entries: series, then an entry for shaded intervals when any is drawn.
  struct Entry {
    std::string text;
    cv::Scalar color;
    bool band = false;
  };
  std::vector<Entry> entries;
  for (std::size_t s = 0; s < series.size(); ++s) {
    const std::string name =
        series[s].name.empty() ? "series " + std::to_string(s + 1) : series[s].name;
    entries.push_back({has_data[s] ? name : name + " (no data)",
                       series[s].color.value_or(palette_color(s)), false});
  }
  bool any_interval = false;
  for (const Interval& iv : intervals) any_interval |= std::isfinite(iv.x0) && std::isfinite(iv.x1);
  if (any_interval && !options.interval_legend.empty()) {
    entries.push_back({options.interval_legend, kIntervalFill, true});
  }

  const int left = 10 + (options.ylabel.empty() ? 0 : label_h + 10) + ytick_w + 10;
  const int right = 20;
  const int title_h =
      options.title.empty() ? 8 : detail::text_size(options.title, detail::kTitleText).height + 16;
  // Legend rows, wrapped to the plot width.
  constexpr int kSwatch = 26;
  const int legend_row_h = tick_h + 10;
  std::vector<std::vector<std::size_t>> legend_rows(1);
  {
    int x = 0;
    for (std::size_t e = 0; e < entries.size(); ++e) {
      const int ew = kSwatch + 6 + detail::text_size(entries[e].text, detail::kTickText).width + 24;
      if (x + ew > w - left - right && !legend_rows.back().empty()) {
        legend_rows.emplace_back();
        x = 0;
      }
      legend_rows.back().push_back(e);
      x += ew;
    }
  }
  const int legend_h =
      entries.empty() ? 0 : static_cast<int>(legend_rows.size()) * legend_row_h + 4;
  // Interval bands in pixels (x only depends on the left and right margins), and their labels'
  // rows in a strip above the plot: a label moves to the next row when it would touch its
  // left neighbour (at most 3 rows).
  const int plot_w = w - left - right;
  const auto to_px = [&](double x) {
    return left + (x - xr.lo) / (xr.hi - xr.lo) * (plot_w - 1);
  };
  const auto clamp_px = [](double v) {
    return static_cast<int>(std::lround(std::clamp(v, -1e5, 1e5)));
  };
  struct Band {
    int px0 = 0;
    int px1 = 0;
    std::string label;
    int label_x = 0;
    int label_row = 0;
  };
  std::vector<Band> bands;
  std::array<int, 3> row_right{-1000000, -1000000, -1000000};
  int label_rows = 0;
  for (const Interval& iv : intervals) {
    if (!std::isfinite(iv.x0) || !std::isfinite(iv.x1)) continue;
    const double a = std::min(iv.x0, iv.x1);
    const double b = std::max(iv.x0, iv.x1);
    if (b < xr.lo || a > xr.hi) continue;
    Band band;
    band.px0 = std::max(left, clamp_px(to_px(a)));
    band.px1 = std::min(left + plot_w - 1, std::max(band.px0 + 2, clamp_px(to_px(b))));
    band.label = iv.label;
    if (!band.label.empty()) {
      const int tw = detail::text_size(band.label, detail::kTickText).width;
      band.label_x = std::clamp((band.px0 + band.px1) / 2 - tw / 2, left, left + plot_w - tw);
      int row = 0;
      while (row < 3 && band.label_x - 8 < row_right[static_cast<std::size_t>(row)]) ++row;
      if (row < 3) {
        row_right[static_cast<std::size_t>(row)] = band.label_x + tw;
        band.label_row = row;
        label_rows = std::max(label_rows, row + 1);
      } else {
        band.label.clear();  // no room left: the band stays, its label is left out
      }
    }
    bands.push_back(band);
  }
  const int label_row_h = tick_h + 6;
  const int top = title_h + legend_h + 6 + label_rows * label_row_h;
  const int bottom = 6 + tick_h + 10 + (options.xlabel.empty() ? 0 : label_h + 10);
  const cv::Rect plot(left, top, w - left - right, h - top - bottom);
  if (plot.width < 40 || plot.height < 40) {
    throw std::invalid_argument("draw_line_plot: size too small for the labels and legend");
  }

  cv::Mat image = detail::white(h, w);
  const auto to_py = [&](double y) {
    return plot.y + (1.0 - (y - yr.lo) / (yr.hi - yr.lo)) * (plot.height - 1);
  };

  // Intervals: bands under everything else, labels in the strip above the plot.
  for (const Band& band : bands) {
    const cv::Rect r(band.px0, plot.y, band.px1 - band.px0 + 1, plot.height);
    detail::fill_rect_alpha(image, r, kIntervalFill, 0.28);
    cv::line(image, {band.px0, plot.y}, {band.px0, plot.y + plot.height - 1}, kIntervalEdge, 1);
    cv::line(image, {band.px1, plot.y}, {band.px1, plot.y + plot.height - 1}, kIntervalEdge, 1);
    if (band.label.empty()) continue;
    // A tick from the label down to the band's top edge.
    const int ly = plot.y - 4 - (label_rows - band.label_row) * label_row_h + 3;
    const int cx = (band.px0 + band.px1) / 2;
    cv::line(image, {cx, ly + tick_h + 1}, {cx, plot.y - 1}, kIntervalEdge, 1);
  }
  // Labels after all ticks, on white, so that a tick never runs through a label.
  for (const Band& band : bands) {
    if (band.label.empty()) continue;
    const int ly = plot.y - 4 - (label_rows - band.label_row) * label_row_h + 3;
    const cv::Size ts = detail::text_size(band.label, detail::kTickText);
    cv::rectangle(image, cv::Rect(band.label_x - 2, ly - 1, ts.width + 4, ts.height + 2),
                  detail::kWhite, cv::FILLED);
    detail::put_text(image, band.label, {band.label_x, ly}, detail::kTickText, HAlign::kLeft,
                     VAlign::kTop);
  }
  // Grid lines and ticks.
  const std::vector<double> xt = detail::nice_ticks(xr.lo, xr.hi, std::max(3, plot.width / 110));
  const std::vector<double> yt = detail::nice_ticks(yr.lo, yr.hi, std::max(3, h / 70));
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0;
  for (const double v : xt) {
    const int px = clamp_px(to_px(v));
    cv::line(image, {px, plot.y}, {px, plot.y + plot.height - 1}, detail::kGridLine, 1);
  }
  for (const double v : yt) {
    const int py = clamp_px(to_py(v));
    cv::line(image, {plot.x, py}, {plot.x + plot.width - 1, py}, detail::kGridLine, 1);
  }
  if (yr.lo < 0.0 && yr.hi > 0.0) {
    const int py = clamp_px(to_py(0.0));
    cv::line(image, {plot.x, py}, {plot.x + plot.width - 1, py}, cv::Scalar(170, 170, 170), 1);
  }
  // Reference lines.
  for (const ReferenceLine& ref : options.reference_lines) {
    if (!std::isfinite(ref.y) || ref.y < yr.lo || ref.y > yr.hi) continue;
    const int py = clamp_px(to_py(ref.y));
    dashed_hline(image, plot.x, plot.x + plot.width - 1, py, kReference);
    detail::put_text(image, ref.label, {plot.x + plot.width - 6, py - 4}, detail::kTickText,
                     HAlign::kRight, VAlign::kBottom);
  }
  // Series, clipped to the plot area (drawn on the ROI) with sub-pixel coordinates.
  constexpr int kShift = 4;
  constexpr double kSub = 1 << kShift;
  cv::Mat roi = image(plot);
  for (std::size_t s = 0; s < series.size(); ++s) {
    const Series& se = series[s];
    const cv::Scalar color = se.color.value_or(palette_color(s));
    std::vector<cv::Point> run;
    const auto flush = [&]() {
      if (run.size() == 1) {
        cv::circle(roi, run.front(), static_cast<int>(se.thickness * kSub), color, cv::FILLED,
                   cv::LINE_AA, kShift);
      } else if (run.size() > 1) {
        cv::polylines(roi, run, false, color, se.thickness, cv::LINE_AA, kShift);
      }
      run.clear();
    };
    for (std::size_t i = 0; i < se.x.size(); ++i) {
      const double xv = se.x[i];
      const double yv = ys[s][i];
      if (!std::isfinite(xv) || !std::isfinite(yv)) {
        flush();
        continue;
      }
      const double px = std::clamp((to_px(xv) - plot.x) * kSub, -1e6, 1e6);
      const double py = std::clamp((to_py(yv) - plot.y) * kSub, -1e6, 1e6);
      run.emplace_back(static_cast<int>(std::lround(px)), static_cast<int>(std::lround(py)));
    }
    flush();
  }
  if (!any_data) {
    detail::put_text(image, "no data", {plot.x + plot.width / 2, plot.y + plot.height / 2},
                     detail::kTitleText, HAlign::kCenter, VAlign::kMiddle);
  }
  // Frame, ticks, labels.
  cv::rectangle(image, {plot.x - 1, plot.y - 1}, {plot.x + plot.width, plot.y + plot.height},
                detail::kAxis, 1);
  const int base = plot.y + plot.height;
  for (const double v : xt) {
    const int px = clamp_px(to_px(v));
    cv::line(image, {px, base}, {px, base + 5}, detail::kAxis, 1);
    detail::put_text(image, detail::format_tick(v, xstep), {px, base + 8}, detail::kTickText,
                     HAlign::kCenter, VAlign::kTop);
  }
  for (const double v : yt) {
    const int py = clamp_px(to_py(v));
    cv::line(image, {plot.x - 6, py}, {plot.x - 1, py}, detail::kAxis, 1);
    detail::put_text(image, detail::format_tick(v, ystep), {plot.x - 9, py}, detail::kTickText,
                     HAlign::kRight, VAlign::kMiddle);
  }
  if (!options.xlabel.empty()) {
    detail::put_text(image, options.xlabel, {plot.x + plot.width / 2, base + 8 + tick_h + 10},
                     detail::kLabelText, HAlign::kCenter, VAlign::kTop);
  }
  if (!options.ylabel.empty()) {
    detail::put_text_vertical(image, options.ylabel, {10 + label_h / 2, plot.y + plot.height / 2},
                              detail::kLabelText, plot.height);
  }
  if (!options.title.empty()) {
    detail::put_text(image, options.title, {w / 2, 8}, detail::kTitleText, HAlign::kCenter,
                     VAlign::kTop);
  }
  // Legend rows, centred under the title.
  for (std::size_t row = 0; row < legend_rows.size() && !entries.empty(); ++row) {
    int row_w = 0;
    for (const std::size_t e : legend_rows[row]) {
      row_w += kSwatch + 6 + detail::text_size(entries[e].text, detail::kTickText).width + 24;
    }
    int x = plot.x + std::max(0, (plot.width - row_w) / 2);
    const int cy = title_h + static_cast<int>(row) * legend_row_h + legend_row_h / 2;
    for (const std::size_t e : legend_rows[row]) {
      const Entry& en = entries[e];
      if (en.band) {
        const cv::Rect sw(x, cy - 6, kSwatch, 12);
        detail::fill_rect_alpha(image, sw, en.color, 0.28);
        cv::rectangle(image, sw, kIntervalEdge, 1);
      } else {
        cv::line(image, {x, cy}, {x + kSwatch, cy}, en.color, 3, cv::LINE_AA);
      }
      detail::put_text(image, en.text, {x + kSwatch + 6, cy}, detail::kTickText, HAlign::kLeft,
                       VAlign::kMiddle);
      x += kSwatch + 6 + detail::text_size(en.text, detail::kTickText).width + 24;
    }
  }
  return image;
}

}  // namespace undergrowth::render
