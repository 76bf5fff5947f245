// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The paper's comparison methods (section 4.1): per-cell mean, median and minimum of the observed
/// point heights. The median of an even count is the mean of the two middle values.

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

  /// Computes the three maps over everything inserted so far.
  [[nodiscard]] BaselineMaps maps() const {
    BaselineMaps out{make_unknown_grid<float>(geometry_), make_unknown_grid<float>(geometry_),
                     make_unknown_grid<float>(geometry_), Grid<float>(geometry_, 0.0F)};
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
    }
    return out;
  }

 private:
  GridGeometry geometry_;
  std::vector<std::vector<float>> heights_;
};

}  // namespace undergrowth
