// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// WheelCheckedError: the ground map's error as the wheels measure it, by how deep the ground
/// lies below what the sensor sees.
///
/// Where a wheel rolls, the ground height is known mechanically (the contact plane). Each patch
/// of one wheel at one pose gives one check: its error e = mean over the patch's points of
/// (map height - contact height), and its depth d = the median over those points of (point
/// height - map height), i.e. how far the cell's returns lie above the map's ground. Where the
/// ground is seen (d near 0) the sampler's own std covers the map's error; where it is hidden
/// under vegetation the map rests on the learned canopy offset, whose error is shared by every
/// point of a cell and by neighbouring cells (the canopy's depth varies in patches), and the
/// sampler's std, which treats the points and the cells as independent, misses it.
///
/// The checks are pooled in depth classes (edges kDepthEdges [m]). A class with at least
/// kMinWeight of checks measures an error std at its mean depth, robustly (map errors under
/// vegetation are heavy-tailed): its median |e| / 0.6745 (Gaussian-consistent), less in
/// quadrature that of the seen-ground class (depth below kDepthEdges[0]), whose checks measure
/// the contact reference's own error (the plane through the four wheels misses each patch by
/// centimetres) and a map error the sampler's std already covers. Without enough seen-ground
/// checks nothing is taken out (a larger, safe std). error_std(d) interpolates linearly in depth
/// between the classes that measured one (the seen-ground class at depth 0, std 0), and holds
/// the nearest one's outside them: the map's error, as the wheels see it, at depth d. |e| is
/// binned at kErrorBin up to kErrorBins * kErrorBin (larger errors count in the last bin), its
/// median interpolated within its bin. Units: metres.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>

namespace undergrowth {

class WheelCheckedError {
 public:
  /// Upper edges of the depth classes [m]; the last class is open above.
  static constexpr std::array<double, 7> kDepthEdges = {0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5};
  static constexpr std::size_t kClasses = kDepthEdges.size() + 1;
  /// Weight of checks (each weighs 1 when added) a class needs before it is used.
  static constexpr double kMinWeight = 100.0;
  static constexpr double kErrorBin = 0.005;      ///< [m]
  static constexpr std::size_t kErrorBins = 100;  ///< Up to 0.5 m.

  /// The class of depth d [m] (below 0 counts as seen ground). NaN: class 0.
  [[nodiscard]] static std::size_t depth_class(double d) noexcept {
    std::size_t k = 0;
    while (k < kDepthEdges.size() && !(d < kDepthEdges[k])) ++k;
    return d == d ? k : 0;
  }

  /// Adds one check: map error e [m] at depth d [m], weight w > 0. Non-finite input is ignored.
  void add(double depth, double error, double weight = 1.0) noexcept {
    if (!std::isfinite(depth) || !std::isfinite(error) || !(weight > 0.0) ||
        !std::isfinite(weight)) {
      return;
    }
    const std::size_t k = depth_class(depth);
    const double b = std::floor(std::abs(error) / kErrorBin);
    const std::size_t bin =
        b < static_cast<double>(kErrorBins) ? static_cast<std::size_t>(b) : kErrorBins - 1;
    weight_[k] += weight;
    sum_depth_[k] += weight * depth;
    sum_error_[k] += weight * error;
    abs_error_[k][bin] += weight;
  }

  /// Multiplies every weight by factor in (0, 1] (forgetting, as HeightModel::decay()).
  /// @throws std::invalid_argument for a factor outside (0, 1].
  void decay(double factor) {
    if (!(factor > 0.0 && factor <= 1.0)) {
      throw std::invalid_argument("WheelCheckedError::decay: factor must be in (0, 1]");
    }
    for (std::size_t k = 0; k < kClasses; ++k) {
      weight_[k] *= factor;
      sum_depth_[k] *= factor;
      sum_error_[k] *= factor;
      for (double& w : abs_error_[k]) w *= factor;
    }
  }

  /// Class k's weight of checks, their mean depth [m] and their median |error| [m] (NaN when
  /// empty). @throws std::out_of_range for k >= kClasses.
  [[nodiscard]] double weight(std::size_t k) const { return weight_.at(k); }
  [[nodiscard]] double mean_depth(std::size_t k) const {
    return weight_.at(k) > 0.0 ? sum_depth_[k] / weight_[k] : kNaN;
  }
  /// Class k's mean (signed) error [m], map less contact (NaN when empty).
  [[nodiscard]] double mean_error(std::size_t k) const {
    return weight_.at(k) > 0.0 ? sum_error_[k] / weight_[k] : kNaN;
  }
  [[nodiscard]] double median_abs_error(std::size_t k) const {
    return weight_.at(k) > 0.0 ? median_of(k) : kNaN;
  }

  /// Whether error_std() is above 0 anywhere: some class below the seen-ground one has
  /// kMinWeight of checks and a std above the seen-ground class's.
  [[nodiscard]] bool has_floor() const noexcept {
    const double base = seen_ground_std();
    for (std::size_t k = 1; k < kClasses; ++k) {
      if (weight_[k] >= kMinWeight && class_std(k, base) > 0.0) return true;
    }
    return false;
  }

  /// The map's error std [m] at depth d [m] (see the file comment); 0 while no class has
  /// kMinWeight of checks, and for a NaN depth.
  [[nodiscard]] double error_std(double depth) const noexcept {
    if (!(depth == depth)) return 0.0;
    const double base = seen_ground_std();
    double d0 = 0.0;  // the last measured class below `depth`, when found
    double s0 = 0.0;
    bool below = false;
    for (std::size_t k = 0; k < kClasses; ++k) {
      if (!(weight_[k] >= kMinWeight)) continue;
      const double dk = k == 0 ? 0.0 : sum_depth_[k] / weight_[k];
      const double sk = k == 0 ? 0.0 : class_std(k, base);
      if (dk >= depth) {
        if (!below || !(dk > d0)) return sk;
        return s0 + (sk - s0) * (depth - d0) / (dk - d0);
      }
      d0 = dk;
      s0 = sk;
      below = true;
    }
    return s0;
  }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  static constexpr double kMadToStd = 1.0 / 0.6744897501960817;  ///< median |e| of N(0, 1)
  /// The median |error| of class k < kClasses, weight_[k] > 0 (interpolated within its bin).
  [[nodiscard]] double median_of(std::size_t k) const noexcept {
    const double half = 0.5 * weight_[k];
    double below = 0.0;
    for (std::size_t b = 0; b < kErrorBins; ++b) {
      const double w = abs_error_[k][b];
      if (w > 0.0 && below + w >= half) {
        return (static_cast<double>(b) + (half - below) / w) * kErrorBin;
      }
      below += w;
    }
    return static_cast<double>(kErrorBins) * kErrorBin;
  }
  /// The seen-ground class's robust std [m], 0 without kMinWeight of checks there.
  [[nodiscard]] double seen_ground_std() const noexcept {
    return weight_[0] >= kMinWeight ? median_of(0) * kMadToStd : 0.0;
  }
  /// Class k's robust std [m] less `base` in quadrature (k < kClasses, weight_[k] > 0).
  [[nodiscard]] double class_std(std::size_t k, double base) const noexcept {
    const double s = median_of(k) * kMadToStd;
    return std::sqrt(std::max(s * s - base * base, 0.0));
  }
  std::array<double, kClasses> weight_{};
  std::array<double, kClasses> sum_depth_{};
  std::array<double, kClasses> sum_error_{};
  std::array<std::array<double, kErrorBins>, kClasses> abs_error_{};
};

}  // namespace undergrowth
