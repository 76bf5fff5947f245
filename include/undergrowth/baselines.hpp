// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The paper's comparison methods (section 4.1): per-cell mean, median and minimum of the observed
/// point heights. The median of an even count is the mean of the two middle values. Beyond the
/// paper, two low quantiles of the same heights (q10, q25: what ground segmenters that keep a
/// cell's lowest returns report), by linear interpolation between order statistics (NumPy's
/// default, as percentile() in metrics.hpp), so minimum <= q10 <= q25 <= median in every cell.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/traits/point_source.hpp"

namespace undergrowth {

/// The three baseline maps; NaN where a cell has no observation.
struct BaselineMaps {
  Grid<float> mean;
  Grid<float> median;
  Grid<float> minimum;
  Grid<float> count;  ///< Observations per cell.
  Grid<float> q10;    ///< 10th percentile of the heights (`undergrowth evaluate`).
  Grid<float> q25;    ///< 25th percentile of the heights.
};

/// Collects every observed height per cell of a fixed world-frame grid.
/// Memory is O(points kept); insert() is O(n); maps() is O(points kept).
class BaselineAccumulator {
 public:
  /// @throws std::invalid_argument for an invalid geometry.
  explicit BaselineAccumulator(const GridGeometry& geometry)
      : geometry_(geometry), heights_((geometry.validate(), geometry.size())) {}

  [[nodiscard]] const GridGeometry& geometry() const noexcept { return geometry_; }

  /// Adds points given in the WORLD frame; points outside the grid or non-finite are ignored.
  /// Returns how many were added. Weights are ignored (the baselines are unweighted).
  template <typename Source>
  std::size_t insert(const Source& points) {
    traits::require_point_source<Source>();
    std::size_t added = 0;
    for (std::size_t i = 0; i < traits::size(points); ++i) {
      const Eigen::Vector3d p = traits::point(points, i);
      if (!p.allFinite()) continue;
      const auto cell = geometry_.cell_of(p.head<2>());
      if (!cell) continue;
      heights_[geometry_.linear_index(*cell)].push_back(static_cast<float>(p.z()));
      ++added;
    }
    return added;
  }

  /// Number of observations in a cell.
  [[nodiscard]] std::size_t count(const CellIndex& c) const {
    return heights_[geometry_.linear_index(c)].size();
  }

  /// Computes the maps over everything inserted so far. The quantiles reuse the median's partial
  /// sort (they select within its lower half), so they add about half the median's cost.
  [[nodiscard]] BaselineMaps maps() const {
    BaselineMaps out{make_unknown_grid<float>(geometry_), make_unknown_grid<float>(geometry_),
                     make_unknown_grid<float>(geometry_), Grid<float>(geometry_, 0.0F),
                     make_unknown_grid<float>(geometry_), make_unknown_grid<float>(geometry_)};
    std::vector<float> scratch;
    for (std::size_t i = 0; i < heights_.size(); ++i) {
      const std::vector<float>& h = heights_[i];
      out.count.data[i] = static_cast<float>(h.size());
      if (h.empty()) continue;
      double sum = 0.0;
      for (const float z : h) sum += static_cast<double>(z);
      out.mean.data[i] = static_cast<float>(sum / static_cast<double>(h.size()));
      out.minimum.data[i] = *std::min_element(h.begin(), h.end());
      scratch = h;
      const std::size_t mid = scratch.size() / 2;
      std::nth_element(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(mid),
                       scratch.end());
      double median = static_cast<double>(scratch[mid]);
      if (scratch.size() % 2 == 0) {
        const float below =
            *std::max_element(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(mid));
        median = 0.5 * (median + static_cast<double>(below));
      }
      out.median.data[i] = static_cast<float>(median);
      out.q25.data[i] = static_cast<float>(low_quantile(scratch, mid, 0.25));
      out.q10.data[i] = static_cast<float>(low_quantile(scratch, mid, 0.10));
    }
    return out;
  }

 private:
  /// Quantile q in [0, 0.5] of `values` (linear interpolation between order statistics), where
  /// nth_element has put the mid = size / 2 smallest values in [0, mid) and values[mid] is the
  /// next one. Selects within [0, mid), which keeps that property for the next call.
  static double low_quantile(std::vector<float>& values, std::size_t mid, double q) {
    const double rank = q * static_cast<double>(values.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(rank));
    const double f = rank - static_cast<double>(lo);
    const auto begin = values.begin();
    const auto half = begin + static_cast<std::ptrdiff_t>(mid);
    if (lo >= mid) return static_cast<double>(values[mid]);  // a single value (size 1)
    std::nth_element(begin, begin + static_cast<std::ptrdiff_t>(lo), half);
    const double a = static_cast<double>(values[lo]);
    const double b = lo + 1 < mid ? static_cast<double>(*std::min_element(
                                        begin + static_cast<std::ptrdiff_t>(lo + 1), half))
                                  : static_cast<double>(values[mid]);
    return a + f * (b - a);
  }

  GridGeometry geometry_;
  std::vector<std::vector<float>> heights_;
};

}  // namespace undergrowth
