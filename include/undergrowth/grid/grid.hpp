// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Grid<T>: a GridGeometry plus one value per cell, row-major (see grid_geometry.hpp).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "undergrowth/grid/grid_geometry.hpp"

namespace undergrowth {

/// One layer of values on a grid. For heights, NaN means unknown.
/// Class invariant: data.size() == geometry.size().
template <typename T>
struct Grid {
  GridGeometry geometry;
  std::vector<T> data;

  Grid() = default;
  /// @throws std::invalid_argument for an invalid geometry.
  explicit Grid(const GridGeometry& g, T fill = T{}) : geometry(g) {
    g.validate();
    data.assign(g.size(), fill);
  }

  [[nodiscard]] int rows() const noexcept { return geometry.rows; }
  [[nodiscard]] int cols() const noexcept { return geometry.cols; }
  [[nodiscard]] T& operator()(int row, int col) noexcept {
    return data[geometry.linear_index({col, row})];
  }
  [[nodiscard]] const T& operator()(int row, int col) const noexcept {
    return data[geometry.linear_index({col, row})];
  }
  [[nodiscard]] T& at(const CellIndex& c) noexcept { return data[geometry.linear_index(c)]; }
  [[nodiscard]] const T& at(const CellIndex& c) const noexcept {
    return data[geometry.linear_index(c)];
  }
};

/// Makes a grid filled with NaN (unknown everywhere).
template <typename T>
Grid<T> make_unknown_grid(const GridGeometry& g) {
  return Grid<T>(g, std::numeric_limits<T>::quiet_NaN());
}

/// Bilinear interpolation between cell centres at world position `p`, reading cell (row, col)
/// through `value_at(row, col)` (so any storage can use it). Returns NaN when `p` is not
/// surrounded by four cell centres inside the grid, or when any of the four is NaN (unknown ground
/// is never interpolated into a value). Exactly at a cell centre it returns that cell's value.
template <typename ValueAt>
double bilinear(const GridGeometry& g, const Position2& p, ValueAt&& value_at) {
  const double u = (p.x() - g.origin.x()) / g.resolution - 0.5;
  const double v = (p.y() - g.origin.y()) / g.resolution - 0.5;
  if (!(u >= 0.0 && v >= 0.0 && u <= g.cols - 1 && v <= g.rows - 1)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const int c0 = std::min(static_cast<int>(u), std::max(g.cols - 2, 0));
  const int r0 = std::min(static_cast<int>(v), std::max(g.rows - 2, 0));
  const int c1 = std::min(c0 + 1, g.cols - 1);
  const int r1 = std::min(r0 + 1, g.rows - 1);
  const double fu = u - c0;
  const double fv = v - r0;
  const double h00 = static_cast<double>(value_at(r0, c0));
  const double h01 = static_cast<double>(value_at(r0, c1));
  const double h10 = static_cast<double>(value_at(r1, c0));
  const double h11 = static_cast<double>(value_at(r1, c1));
  return (1.0 - fv) * ((1.0 - fu) * h00 + fu * h01) + fv * ((1.0 - fu) * h10 + fu * h11);
}

/// bilinear() over a Grid's own values.
template <typename T>
double bilinear(const Grid<T>& grid, const Position2& p) {
  return bilinear(grid.geometry, p, [&grid](int row, int col) { return grid(row, col); });
}

}  // namespace undergrowth
