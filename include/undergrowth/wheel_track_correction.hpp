// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Correcting a ground map by the wheels' tracks. A wheel rests on the ground, so every contact
/// (the contact plane's point under a wheel, at one pose) measures the map's error there: the
/// map's height in the contact's cell less the contact's height. Where the ground is hidden the
/// map rests on the learned canopy offset, whose error varies over the field in patches of
/// metres; the tracks sample that error along the vehicle's paths. The correction field is a
/// kernel regression of those errors, shrunk towards zero where few contacts lie near:
///   corr(x) = sum_i K(x - x_i) e_i / (sum_i K(x - x_i) + shrinkage),
/// K a Gaussian of std `sigma` (truncated at 3 sigma), each contact counted at its cell's
/// centre. The corrected map is the map less corr. Heights and positions share one frame [m].

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth {

struct TrackCorrectionParams {
  static constexpr double kMaxSigma = 100.0;    ///< [m]: sigma's upper bound.
  static constexpr double kMaxShrinkage = 1e9;  ///< [contacts]: shrinkage's upper bound.

  /// Std of the kernel [m], in (0, 100]: how far from a track one contact informs the map (the
  /// scale of a canopy's patches). The work grows with it: cells x 6 sigma / resolution.
  double sigma = 1.0;
  /// Contacts' worth of "no correction" in every cell's sum, >= 0: a cell with kernel weight W
  /// of contacts near it is corrected by W / (W + shrinkage) of their mean error, so single
  /// contacts, each off by the contact plane's own error, move the map little.
  double shrinkage = 20.0;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    if (!(sigma > 0.0) || !(sigma <= kMaxSigma)) {
      throw std::invalid_argument("TrackCorrectionParams.sigma must be in (0, 100] m");
    }
    if (!(shrinkage >= 0.0) || !(shrinkage <= kMaxShrinkage)) {
      throw std::invalid_argument("TrackCorrectionParams.shrinkage must be in [0, 1e9]");
    }
  }
};

/// The correction field corr(x) of `height` (NaN where height is NaN or no contact lies within
/// 3 sigma) from `contacts` (x, y, contact height; the frame of height's geometry). Contacts
/// outside the raster, non-finite, or on a cell without a height are ignored.
/// @throws std::invalid_argument for invalid params.
[[nodiscard]] inline Grid<float> wheel_track_correction(
    const Grid<float>& height,
    const std::vector<Eigen::Vector3d>& contacts,
    const TrackCorrectionParams& params) {
  params.validate();
  const GridGeometry& g = height.geometry;
  const auto rows = static_cast<std::size_t>(g.rows);
  const auto cols = static_cast<std::size_t>(g.cols);
  // Per cell, the sum of the contacts' errors and their number.
  std::vector<double> sum(rows * cols, 0.0);
  std::vector<double> num(rows * cols, 0.0);
  for (const Eigen::Vector3d& p : contacts) {
    if (!p.allFinite()) continue;
    const std::optional<CellIndex> cell = g.cell_of(Position2(p.x(), p.y()));
    if (!cell) continue;
    const std::size_t i = g.linear_index(*cell);
    const float h = height.data[i];
    if (!std::isfinite(h)) continue;
    sum[i] += static_cast<double>(h) - p.z();
    num[i] += 1.0;
  }
  // Separable Gaussian blur of both sums (the kernel in cells, truncated at 3 sigma).
  const double s = params.sigma / g.resolution;
  const auto radius = static_cast<std::ptrdiff_t>(std::ceil(3.0 * s));
  std::vector<double> taps(static_cast<std::size_t>(2 * radius + 1));
  for (std::ptrdiff_t k = -radius; k <= radius; ++k) {
    const double u = static_cast<double>(k) / s;
    taps[static_cast<std::size_t>(k + radius)] = std::exp(-0.5 * u * u);
  }
  // One pass: along each of `lines` lines of `n` cells (cell i of line l at l * line_step +
  // i * cell_step), out gains in's values spread over the taps.
  const auto pass = [&](const std::vector<double>& in, std::vector<double>& out,
                        std::ptrdiff_t lines, std::ptrdiff_t n, std::ptrdiff_t line_step,
                        std::ptrdiff_t cell_step) {
    for (std::ptrdiff_t l = 0; l < lines; ++l) {
      for (std::ptrdiff_t i = 0; i < n; ++i) {
        const double v = in[static_cast<std::size_t>(l * line_step + i * cell_step)];
        if (v == 0.0) continue;
        for (std::ptrdiff_t k = std::max(-radius, -i); k <= std::min(radius, n - 1 - i); ++k) {
          out[static_cast<std::size_t>(l * line_step + (i + k) * cell_step)] +=
              v * taps[static_cast<std::size_t>(k + radius)];
        }
      }
    }
  };
  const auto nr = static_cast<std::ptrdiff_t>(rows);
  const auto nc = static_cast<std::ptrdiff_t>(cols);
  std::vector<double> tmp(rows * cols);
  const auto blur = [&](std::vector<double>& a) {
    std::fill(tmp.begin(), tmp.end(), 0.0);
    pass(a, tmp, nr, nc, nc, 1);  // along rows
    std::fill(a.begin(), a.end(), 0.0);
    pass(tmp, a, nc, nr, 1, nc);  // along columns
  };
  blur(sum);
  blur(num);
  Grid<float> out = make_unknown_grid<float>(g);
  for (std::size_t i = 0; i < rows * cols; ++i) {
    if (!std::isfinite(height.data[i]) || !(num[i] > 0.0)) continue;
    out.data[i] = static_cast<float>(sum[i] / (num[i] + params.shrinkage));
  }
  return out;
}

/// `height` less its wheel_track_correction() wherever that is finite.
inline void apply_wheel_track_correction(Grid<float>& height,
                                         const std::vector<Eigen::Vector3d>& contacts,
                                         const TrackCorrectionParams& params) {
  const Grid<float> corr = wheel_track_correction(height, contacts, params);
  for (std::size_t i = 0; i < height.data.size(); ++i) {
    if (std::isfinite(corr.data[i])) height.data[i] -= corr.data[i];
  }
}

}  // namespace undergrowth
