// SPDX-License-Identifier: BSD-3-Clause
// Colour maps, colour scales, percentiles, grid arithmetic and rasterisation.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "render/draw_detail.hpp"
#include "render/render.hpp"
#include "undergrowth/metrics.hpp"

namespace undergrowth::render {

namespace {

using Lut = std::array<cv::Vec3b, 256>;

// OpenCV's own table for `cv_map`, read back through applyColorMap on a 0..255 ramp.
Lut opencv_lut(int cv_map) {
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<unsigned char>(0, i) = static_cast<unsigned char>(i);
  cv::Mat colored;
  cv::applyColorMap(ramp, colored, cv_map);
  Lut lut{};
  for (int i = 0; i < 256; ++i) lut[static_cast<std::size_t>(i)] = colored.at<cv::Vec3b>(0, i);
  return lut;
}

// ColorBrewer RdBu (11 classes), reversed so that low is blue and high is red; interpolated
// linearly in RGB between the published control colours. Stored as RGB, returned as BGR.
Lut diverging_lut() {
  constexpr std::array<std::array<int, 3>, 11> kRgb{{{5, 48, 97},
                                                     {33, 102, 172},
                                                     {67, 147, 195},
                                                     {146, 197, 222},
                                                     {209, 229, 240},
                                                     {247, 247, 247},
                                                     {253, 219, 199},
                                                     {244, 165, 130},
                                                     {214, 96, 77},
                                                     {178, 24, 43},
                                                     {103, 0, 31}}};
  Lut lut{};
  for (int i = 0; i < 256; ++i) {
    const double u = i / 255.0 * 10.0;
    const int k = std::min(static_cast<int>(u), 9);
    const double f = u - k;
    cv::Vec3b bgr;
    for (int ch = 0; ch < 3; ++ch) {
      const double a = kRgb[static_cast<std::size_t>(k)][static_cast<std::size_t>(ch)];
      const double b = kRgb[static_cast<std::size_t>(k + 1)][static_cast<std::size_t>(ch)];
      bgr[2 - ch] = cv::saturate_cast<unsigned char>(a + f * (b - a));
    }
    lut[static_cast<std::size_t>(i)] = bgr;
  }
  return lut;
}

const Lut& lut_of(ColorMap map) {
  // Function-local statics: initialised once, thread-safe.
  static const Lut kViridis = opencv_lut(cv::COLORMAP_VIRIDIS);
  static const Lut kTurbo = opencv_lut(cv::COLORMAP_TURBO);
  static const Lut kDiverging = diverging_lut();
  switch (map) {
    case ColorMap::kViridis:
      return kViridis;
    case ColorMap::kTurbo:
      return kTurbo;
    case ColorMap::kDiverging:
      return kDiverging;
  }
  throw std::invalid_argument("render: unknown ColorMap value");
}

std::vector<double> finite_values(const std::vector<const Grid<float>*>& grids, bool absolute) {
  std::vector<double> values;
  for (const Grid<float>* g : grids) {
    if (g == nullptr) continue;
    for (const float v : g->data) {
      if (std::isfinite(v)) values.push_back(absolute ? std::fabs(double{v}) : double{v});
    }
  }
  return values;
}

}  // namespace

void ColorScale::validate() const {
  if (!std::isfinite(min) || !std::isfinite(max) || !(max > min)) {
    throw std::invalid_argument("ColorScale: need finite min < max, got [" + std::to_string(min) +
                                ", " + std::to_string(max) + "]");
  }
  if (!std::isfinite(display_factor) || !(display_factor > 0.0)) {
    throw std::invalid_argument("ColorScale: display_factor must be finite and > 0, got " +
                                std::to_string(display_factor));
  }
}

cv::Vec3b colormap_color(ColorMap map, double t) {
  if (std::isnan(t)) return kNanLight;
  const double clamped = std::clamp(t, 0.0, 1.0);
  const auto index = static_cast<std::size_t>(std::lround(clamped * 255.0));
  return lut_of(map)[index];
}

cv::Vec3b color_of(const ColorScale& scale, double value) {
  if (!std::isfinite(value)) return kNanLight;
  return colormap_color(scale.map, (value - scale.min) / (scale.max - scale.min));
}

double percentile(std::vector<double> values, double pct) {
  if (!(pct >= 0.0 && pct <= 100.0)) {
    throw std::invalid_argument("percentile: pct must be in [0, 100], got " + std::to_string(pct));
  }
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
      values.end());
  return undergrowth::percentile(std::move(values), pct);  // the core's, over the finite entries
}

ColorScale robust_scale(const std::vector<const Grid<float>*>& grids,
                        double lo_pct,
                        double hi_pct,
                        const std::string& label,
                        ColorMap map,
                        double display_factor) {
  if (!(lo_pct >= 0.0 && lo_pct < hi_pct && hi_pct <= 100.0)) {
    throw std::invalid_argument("robust_scale: need 0 <= lo_pct < hi_pct <= 100, got " +
                                std::to_string(lo_pct) + ", " + std::to_string(hi_pct));
  }
  ColorScale scale;
  scale.label = label;
  scale.map = map;
  scale.display_factor = display_factor;
  const std::vector<double> values = finite_values(grids, false);
  if (values.empty()) {
    scale.min = 0.0;
    scale.max = 1.0;
  } else {
    scale.min = percentile(values, lo_pct);
    scale.max = percentile(values, hi_pct);
    if (!(scale.max > scale.min)) {
      const double v = scale.min;
      const double d = std::max(1e-3, 1e-3 * std::fabs(v));
      scale.min = v - d;
      scale.max = v + d;
    }
  }
  scale.validate();
  return scale;
}

ColorScale symmetric_scale(const std::vector<const Grid<float>*>& grids,
                           double pct,
                           const std::string& label,
                           double display_factor) {
  if (!(pct > 0.0 && pct <= 100.0)) {
    throw std::invalid_argument("symmetric_scale: need 0 < pct <= 100, got " + std::to_string(pct));
  }
  const std::vector<double> values = finite_values(grids, true);
  double limit = values.empty() ? 0.0 : percentile(values, pct);
  if (!(limit > 0.0)) limit = 1e-3;
  ColorScale scale;
  scale.min = -limit;
  scale.max = limit;
  scale.label = label;
  scale.map = ColorMap::kDiverging;
  scale.display_factor = display_factor;
  scale.validate();
  return scale;
}

Grid<float> subtract(const Grid<float>& a, const Grid<float>& b) {
  if (!detail::same_geometry(a.geometry, b.geometry) || a.data.size() != b.data.size()) {
    throw std::invalid_argument("render::subtract: grids differ in geometry (" +
                                std::to_string(a.rows()) + " x " + std::to_string(a.cols()) +
                                " vs " + std::to_string(b.rows()) + " x " +
                                std::to_string(b.cols()) + ", or origin / resolution)");
  }
  Grid<float> out = a;
  for (std::size_t i = 0; i < out.data.size(); ++i) {
    const float va = a.data[i];
    const float vb = b.data[i];
    out.data[i] = (std::isfinite(va) && std::isfinite(vb))
                      ? va - vb
                      : std::numeric_limits<float>::quiet_NaN();
  }
  return out;
}

double rmse(const Grid<float>& error) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const float v : error.data) {
    if (!std::isfinite(v)) continue;
    sum += double{v} * double{v};
    ++n;
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN()
                : std::sqrt(sum / static_cast<double>(n));
}

Grid<float> fit_quadratic_surface(const Grid<float>& grid) {
  const GridGeometry& g = grid.geometry;
  // Centre and scale the coordinates so the normal equations stay well conditioned.
  const Position2 centre = g.origin + 0.5 * g.resolution * Position2(g.cols, g.rows);
  const double half = std::max(0.5 * g.resolution * std::max(g.cols, g.rows), 1e-9);
  const auto basis = [&](const CellIndex& c) {
    const Position2 p = (g.cell_center(c) - centre) / half;
    Eigen::Matrix<double, 6, 1> row;
    row << 1.0, p.x(), p.y(), p.x() * p.x(), p.x() * p.y(), p.y() * p.y();
    return row;
  };
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
  std::size_t n = 0;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const float v = grid(r, c);
      if (!std::isfinite(v)) continue;
      const Eigen::Matrix<double, 6, 1> a = basis({c, r});
      ata += a * a.transpose();
      atb += a * double{v};
      ++n;
    }
  }
  if (n < 6) {
    throw std::invalid_argument("fit_quadratic_surface: need at least 6 finite cells, got " +
                                std::to_string(n));
  }
  // Pseudo-inverse solve: cells on a line (rank-deficient) still give a least-squares surface.
  const Eigen::Matrix<double, 6, 1> coef = ata.completeOrthogonalDecomposition().solve(atb);
  Grid<float> out(g, 0.0f);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      out(r, c) = static_cast<float>(basis({c, r}).dot(coef));
    }
  }
  return out;
}

namespace detail {

bool same_geometry(const GridGeometry& a, const GridGeometry& b) {
  const double tol = 1e-6 * std::max(a.resolution, b.resolution);
  return a.rows == b.rows && a.cols == b.cols && std::fabs(a.resolution - b.resolution) <= tol &&
         (a.origin - b.origin).cwiseAbs().maxCoeff() <= tol;
}

cv::Mat rasterize_to_size(const Grid<float>& grid, const ColorScale& scale, cv::Size size) {
  scale.validate();
  const int rows = grid.rows();
  const int cols = grid.cols();
  if (rows <= 0 || cols <= 0) throw std::invalid_argument("render: cannot draw an empty grid");
  if (grid.data.size() != grid.geometry.size()) {
    throw std::invalid_argument("render: grid data size does not match its geometry");
  }
  if (size.width <= 0 || size.height <= 0) {
    throw std::invalid_argument("render: raster size must be positive");
  }
  // One colour per cell, then nearest-neighbour lookup per pixel (integer arithmetic, so whole
  // pixel-per-cell scales give exact squares).
  std::vector<cv::Vec3b> cell_color(grid.data.size());
  std::vector<unsigned char> unknown(grid.data.size(), 0);
  for (std::size_t i = 0; i < grid.data.size(); ++i) {
    const float v = grid.data[i];
    unknown[i] = std::isfinite(v) ? 0 : 1;
    cell_color[i] = color_of(scale, double{v});
  }
  cv::Mat image(size, CV_8UC3);
  const long long w = size.width;
  const long long h = size.height;
  for (int py = 0; py < size.height; ++py) {
    const int flipped = static_cast<int>(py * static_cast<long long>(rows) / h);
    const int r = rows - 1 - flipped;  // image top = highest y
    auto* out = image.ptr<cv::Vec3b>(py);
    for (int px = 0; px < size.width; ++px) {
      const int c = static_cast<int>(px * static_cast<long long>(cols) / w);
      const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
                            static_cast<std::size_t>(c);
      if (unknown[i] != 0) {
        const bool dark = ((px / kNanCheckerPx) + (py / kNanCheckerPx)) % 2 == 1;
        out[px] = dark ? kNanDark : kNanLight;
      } else {
        out[px] = cell_color[i];
      }
    }
  }
  return image;
}

cv::Size raster_size(const GridGeometry& g, int pixels_per_cell) {
  if (pixels_per_cell < 1 || pixels_per_cell > 64) {
    throw std::invalid_argument("render: pixels_per_cell must be in [1, 64], got " +
                                std::to_string(pixels_per_cell));
  }
  if (g.rows <= 0 || g.cols <= 0) throw std::invalid_argument("render: cannot draw an empty grid");
  return {g.cols * pixels_per_cell, g.rows * pixels_per_cell};
}

}  // namespace detail

int fit_pixels_per_cell(const GridGeometry& geometry, int max_side_px) {
  if (max_side_px < 1) {
    throw std::invalid_argument("fit_pixels_per_cell: max_side_px must be >= 1, got " +
                                std::to_string(max_side_px));
  }
  const int side = std::max({geometry.cols, geometry.rows, 1});
  return std::clamp(max_side_px / side, 1, 64);
}

cv::Mat rasterize(const Grid<float>& grid, const ColorScale& scale, int pixels_per_cell) {
  return detail::rasterize_to_size(grid, scale,
                                   detail::raster_size(grid.geometry, pixels_per_cell));
}

}  // namespace undergrowth::render
