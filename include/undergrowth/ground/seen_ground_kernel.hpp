// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// SeenGroundKernel: the data term's density for a cell whose points lie on the ground
/// (GroundGridParams::seen_spread): a Laplace density of scale b about the ground height,
/// p(u) = exp(-|u| / b) / (2 b) for a point u [m] above it, in the form detail::ShiftTables
/// takes a model in (bin_size(), min_offset(), log_table(), log_floor()). Its table holds log p
/// at the bin centres u = (j + 1/2) bin - half * bin for j in [0, 2 half), half = ceil(6 b / bin)
/// + 1, so it reaches past 6 b on both sides; from 6 b on, log p stays at its value there (a
/// point that far off costs no more, as under the learned model's floor). Under Eq. (3) its maximum
/// lies at the median of the cell's points, where the learned model's lies wherever the wheels'
/// contacts put the points' mode.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace undergrowth {

class SeenGroundKernel {
 public:
  /// @throws std::invalid_argument unless bin_size > 0, scale > 0 (both finite) and the table
  /// has at most 10^6 bins.
  SeenGroundKernel(double bin_size, double scale) : bin_(bin_size), scale_(scale) {
    if (!(bin_size > 0.0) || !std::isfinite(bin_size) || !(scale > 0.0) || !std::isfinite(scale) ||
        !(6.0 * scale / bin_size < 5e5)) {
      throw std::invalid_argument("SeenGroundKernel: need finite bin_size > 0 and scale > 0");
    }
    half_ = static_cast<std::size_t>(std::ceil(6.0 * scale / bin_size)) + 1;
    table_.resize(2 * half_);
    const double norm = -std::log(2.0 * scale);
    floor_ = norm - 6.0;
    for (std::size_t j = 0; j < table_.size(); ++j) {
      const double u = (static_cast<double>(j) - static_cast<double>(half_) + 0.5) * bin_size;
      table_[j] = std::max(norm - std::abs(u) / scale, floor_);
    }
  }

  [[nodiscard]] double scale() const noexcept { return scale_; }  ///< b [m].
  [[nodiscard]] double bin_size() const noexcept { return bin_; }
  /// Lower edge of the table's first bin relative to the ground [m] (negative).
  [[nodiscard]] double min_offset() const noexcept { return -static_cast<double>(half_) * bin_; }
  /// log p at the bin centres [log 1/m].
  [[nodiscard]] const std::vector<double>& log_table() const noexcept { return table_; }
  /// log p beyond the table: its value at 6 b.
  [[nodiscard]] double log_floor() const noexcept { return floor_; }

 private:
  double bin_;
  double scale_;
  std::size_t half_ = 1;
  std::vector<double> table_;
  double floor_ = 0.0;
};

}  // namespace undergrowth
