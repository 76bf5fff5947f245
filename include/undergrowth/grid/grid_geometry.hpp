// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// World-aligned grid geometry and the position <-> cell functions.
///
/// Convention (the dataset format's raster convention; pinned by grid_geometry_test.cpp): cell
/// (row r, col c) covers x in [origin.x + c * resolution, origin.x + (c + 1) * resolution) and
/// y in [origin.y + r * resolution, origin.y + (r + 1) * resolution). Columns run along +x, rows
/// along +y. Storage is row-major: linear = r * cols + c.

#include <cmath>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

#include "undergrowth/types.hpp"

namespace undergrowth {

/// A cell of a grid: column (along +x) and row (along +y).
struct CellIndex {
  int col = 0;
  int row = 0;
  friend bool operator==(const CellIndex& a, const CellIndex& b) noexcept {
    return a.col == b.col && a.row == b.row;
  }
  friend bool operator!=(const CellIndex& a, const CellIndex& b) noexcept { return !(a == b); }
};

struct GridGeometry {
  Position2 origin = Position2::Zero();  ///< World x, y of the outer corner of cell (0, 0) [m].
  double resolution = 0.1;               ///< Cell side length [m]. > 0.
  int cols = 0;                          ///< Number of cells along x. >= 0.
  int rows = 0;                          ///< Number of cells along y. >= 0.

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    if (!(resolution > 0.0) || !std::isfinite(resolution)) {
      throw std::invalid_argument("GridGeometry: resolution must be finite and > 0, got " +
                                  std::to_string(resolution));
    }
    if (cols < 0 || rows < 0) {
      throw std::invalid_argument("GridGeometry: rows and cols must be >= 0, got " +
                                  std::to_string(rows) + " x " + std::to_string(cols));
    }
    if (!origin.allFinite()) throw std::invalid_argument("GridGeometry: origin must be finite");
  }

  [[nodiscard]] std::size_t size() const noexcept {
    return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  }
  [[nodiscard]] bool contains(const CellIndex& c) const noexcept {
    return c.col >= 0 && c.row >= 0 && c.col < cols && c.row < rows;
  }
  /// Row-major index of a cell inside the grid.
  [[nodiscard]] std::size_t linear_index(const CellIndex& c) const noexcept {
    return static_cast<std::size_t>(c.row) * static_cast<std::size_t>(cols) +
           static_cast<std::size_t>(c.col);
  }
  [[nodiscard]] CellIndex cell_at(std::size_t linear) const noexcept {
    return {static_cast<int>(linear % static_cast<std::size_t>(cols)),
            static_cast<int>(linear / static_cast<std::size_t>(cols))};
  }
  /// Cell containing `p`, or std::nullopt outside the grid (or for a non-finite `p`).
  [[nodiscard]] std::optional<CellIndex> cell_of(const Position2& p) const noexcept {
    const double fc = std::floor((p.x() - origin.x()) / resolution);
    const double fr = std::floor((p.y() - origin.y()) / resolution);
    if (!(fc >= 0.0 && fr >= 0.0 && fc < cols && fr < rows)) return std::nullopt;
    return CellIndex{static_cast<int>(fc), static_cast<int>(fr)};
  }
  /// World x, y of a cell's centre [m].
  [[nodiscard]] Position2 cell_center(const CellIndex& c) const noexcept {
    return origin + resolution * Position2(c.col + 0.5, c.row + 0.5);
  }
};

}  // namespace undergrowth
