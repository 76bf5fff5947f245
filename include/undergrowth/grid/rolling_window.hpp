// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A fixed-size window of world-aligned cells that scrolls with the vehicle without copying cell
/// state (a circular buffer, as grid_map's GridMap::move()).
///
/// The world is tiled by a global lattice of cells of side `resolution` anchored at `anchor`:
/// global cell (gc, gr) covers x in [anchor.x + gc * res, ...), y in [anchor.y + gr * res, ...).
/// The window covers global columns [col0, col0 + cols) and rows [row0, row0 + rows). A global cell
/// lives in storage slot (gr mod rows) * cols + (gc mod cols), whatever the window's position, so
/// moving the window moves no data: cells that stay keep their slot, and each cell that enters
/// takes the slot of one that left. move_to() reports those slots so the owner can reset them.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "undergrowth/detail/floor_to_int.hpp"
#include "undergrowth/grid/grid_geometry.hpp"

namespace undergrowth {

/// A cell of the global lattice.
struct GlobalCell {
  std::int64_t col = 0;
  std::int64_t row = 0;
  friend bool operator==(const GlobalCell& a, const GlobalCell& b) noexcept {
    return a.col == b.col && a.row == b.row;
  }
};

/// A rectangle of global lattice cells: columns [c0, c1) x rows [r0, r1).
struct GlobalRect {
  std::int64_t c0 = 0, c1 = 0, r0 = 0, r1 = 0;
  [[nodiscard]] bool empty() const noexcept { return c0 >= c1 || r0 >= r1; }
  /// The cells within Chebyshev distance d >= 0 of this rectangle's (empty stays empty).
  [[nodiscard]] GlobalRect dilated(std::int64_t d) const noexcept {
    return empty() ? GlobalRect{} : GlobalRect{c0 - d, c1 + d, r0 - d, r1 + d};
  }
  /// The cells of both (empty when they do not overlap).
  [[nodiscard]] GlobalRect intersected(const GlobalRect& o) const noexcept {
    const GlobalRect x{std::max(c0, o.c0), std::min(c1, o.c1), std::max(r0, o.r0),
                       std::min(r1, o.r1)};
    return x.empty() ? GlobalRect{} : x;
  }
  /// The smallest rectangle holding the cells of both.
  [[nodiscard]] GlobalRect united(const GlobalRect& o) const noexcept {
    if (empty()) return o;
    if (o.empty()) return *this;
    return {std::min(c0, o.c0), std::max(c1, o.c1), std::min(r0, o.r0), std::max(r1, o.r1)};
  }
};

class RollingWindow {
 public:
  /// The window may be placed within this distance [m] of the anchor (each of x, y); the same
  /// bound EstimatorParams puts on grid_anchor. Beyond it, center_on() and move_to() throw.
  static constexpr double kMaxOffset = 1e8;

  /// @throws std::invalid_argument for a non-positive resolution or size.
  RollingWindow(double resolution, int cols, int rows, const Position2& anchor = Position2::Zero())
      : resolution_(resolution), cols_(cols), rows_(rows), anchor_(anchor) {
    if (!(resolution > 0.0) || !std::isfinite(resolution)) {
      throw std::invalid_argument("RollingWindow: resolution must be finite and > 0");
    }
    if (cols <= 0 || rows <= 0) throw std::invalid_argument("RollingWindow: size must be > 0");
    if (!anchor.allFinite()) throw std::invalid_argument("RollingWindow: anchor must be finite");
    // Cells within kMaxOffset of the anchor, capped so that cell arithmetic stays exact in int64.
    max_cell_ = static_cast<std::int64_t>(std::min(std::ceil(kMaxOffset / resolution_), 0x1.0p60));
    row_base_.resize(static_cast<std::size_t>(rows_));
    col_slot_.resize(static_cast<std::size_t>(cols_));
    update_slot_tables();
  }

  [[nodiscard]] int cols() const noexcept { return cols_; }
  [[nodiscard]] int rows() const noexcept { return rows_; }
  [[nodiscard]] std::size_t size() const noexcept {
    return static_cast<std::size_t>(cols_) * static_cast<std::size_t>(rows_);
  }
  [[nodiscard]] double resolution() const noexcept { return resolution_; }
  /// False until the first move_to() / center_on().
  [[nodiscard]] bool placed() const noexcept { return placed_; }
  [[nodiscard]] GlobalCell first_cell() const noexcept { return first_; }
  [[nodiscard]] const Position2& anchor() const noexcept { return anchor_; }

  /// The window's current geometry in the world frame (cell (0, 0) = global cell first_cell()).
  [[nodiscard]] GridGeometry geometry() const noexcept {
    GridGeometry g;
    g.origin = anchor_ + resolution_ * Position2(static_cast<double>(first_.col),
                                                 static_cast<double>(first_.row));
    g.resolution = resolution_;
    g.cols = cols_;
    g.rows = rows_;
    return g;
  }

  /// Global lattice cell containing world position `p` (p must be finite and within
  /// kMaxOffset of the anchor; local_cell_of() takes any point).
  [[nodiscard]] GlobalCell global_cell_of(const Position2& p) const noexcept {
    return {static_cast<std::int64_t>(std::floor((p.x() - anchor_.x()) / resolution_)),
            static_cast<std::int64_t>(std::floor((p.y() - anchor_.y()) / resolution_))};
  }

  [[nodiscard]] bool contains(const GlobalCell& g) const noexcept {
    return placed_ && g.col >= first_.col && g.col < first_.col + cols_ && g.row >= first_.row &&
           g.row < first_.row + rows_;
  }

  /// Storage slot of a global cell (meaningful for any cell; the cell is in the window only if
  /// contains() says so).
  [[nodiscard]] std::size_t slot_of(const GlobalCell& g) const noexcept {
    const std::int64_t c = positive_mod(g.col, cols_);
    const std::int64_t r = positive_mod(g.row, rows_);
    return static_cast<std::size_t>(r * cols_ + c);
  }

  /// Storage slot of the window cell at world position `p`, or nullopt outside the window.
  [[nodiscard]] std::optional<std::size_t> slot_at(const Position2& p) const noexcept {
    if (!p.allFinite()) return std::nullopt;
    const GlobalCell g = global_cell_of(p);
    if (!contains(g)) return std::nullopt;
    return slot_of(g);
  }

  /// Storage slot of window-local cell `c` (c.col in [0, cols), c.row in [0, rows)).
  [[nodiscard]] std::size_t slot_of_local(const CellIndex& c) const noexcept {
    return slot_of_local(c.row, c.col);
  }
  /// Storage slot of window-local row r in [0, rows), column c in [0, cols) (table lookups).
  [[nodiscard]] std::size_t slot_of_local(int r, int c) const noexcept {
    return row_slot_base(r) + col_slot_offset(c);
  }
  /// The slot of local (r, c) is row_slot_base(r) + col_slot_offset(c); loops over a row hoist
  /// the first term.
  [[nodiscard]] std::size_t row_slot_base(std::size_t r) const noexcept { return row_base_[r]; }
  [[nodiscard]] std::size_t col_slot_offset(std::size_t c) const noexcept { return col_slot_[c]; }
  [[nodiscard]] std::size_t row_slot_base(int r) const noexcept {
    return row_base_[static_cast<std::size_t>(r)];
  }
  [[nodiscard]] std::size_t col_slot_offset(int c) const noexcept {
    return col_slot_[static_cast<std::size_t>(c)];
  }

  /// Window-local cell of the world point (x, y) [m], without bounds check against the window:
  /// (floor((x - anchor.x) / res) - first.col, likewise for y). False (and no output) for a
  /// non-finite point or one beyond +-2^61 cells of the anchor.
  [[nodiscard]] bool local_cell_of(double x,
                                   double y,
                                   std::int64_t& col,
                                   std::int64_t& row) const noexcept {
    const double gx = (x - anchor_.x()) / resolution_;
    const double gy = (y - anchor_.y()) / resolution_;
    if (!(std::abs(gx) < 0x1.0p61 && std::abs(gy) < 0x1.0p61)) return false;
    col = detail::floor_to_int(gx) - first_.col;
    row = detail::floor_to_int(gy) - first_.row;
    return true;
  }

  /// Window-local cell (row, col) of storage slot `slot` at the window's current position.
  [[nodiscard]] CellIndex local_of_slot(std::size_t slot) const noexcept {
    const GlobalCell g = cell_in_slot(slot);
    return {static_cast<int>(g.col - first_.col), static_cast<int>(g.row - first_.row)};
  }

  /// Global cell held in storage slot `slot` at the window's current position.
  [[nodiscard]] GlobalCell cell_in_slot(std::size_t slot) const noexcept {
    const auto sc = static_cast<std::int64_t>(slot % static_cast<std::size_t>(cols_));
    const auto sr = static_cast<std::int64_t>(slot / static_cast<std::size_t>(cols_));
    return {first_.col + positive_mod(sc - first_.col, cols_),
            first_.row + positive_mod(sr - first_.row, rows_)};
  }

  /// Moves the window so that its first cell is `first`. Returns the storage slots of the cells
  /// that entered the window (every slot on the first call), in increasing slot order.
  /// @throws std::invalid_argument (and does not move) for a first cell more than
  /// kMaxOffset / resolution + cols columns (or + rows rows) from the anchor's cell.
  std::vector<std::size_t> move_to(const GlobalCell& first) {
    if (!within(first.col, max_cell_ + cols_) || !within(first.row, max_cell_ + rows_)) {
      throw std::invalid_argument("RollingWindow::move_to: first cell (" +
                                  std::to_string(first.col) + ", " + std::to_string(first.row) +
                                  ") is more than 1e8 m from the anchor");
    }
    std::vector<std::size_t> entered;
    const bool all_new = !placed_ || std::llabs(first.col - first_.col) >= cols_ ||
                         std::llabs(first.row - first_.row) >= rows_;
    const GlobalCell old = first_;
    first_ = first;
    const bool was_placed = placed_;
    placed_ = true;
    update_slot_tables();
    if (all_new) {
      entered.resize(size());
      for (std::size_t s = 0; s < entered.size(); ++s) entered[s] = s;
      return entered;
    }
    if (!was_placed || old == first) return entered;
    // Entered = new rectangle minus old rectangle, visited directly: O(cells that entered).
    for (std::int64_t r = first.row; r < first.row + rows_; ++r) {
      const bool row_was_inside = r >= old.row && r < old.row + rows_;
      for (std::int64_t c = first.col; c < first.col + cols_; ++c) {
        if (row_was_inside && c >= old.col && c < old.col + cols_) {
          c = old.col + cols_ - 1;  // skip the columns that stayed
          continue;
        }
        entered.push_back(slot_of({c, r}));
      }
    }
    std::sort(entered.begin(), entered.end());
    return entered;
  }

  /// Moves the window so that world position `p` falls in its central cell. Returns the entered
  /// slots as move_to() does.
  /// @throws std::invalid_argument (and does not move) when `p` is not finite or is more than
  /// kMaxOffset from the anchor in x or y.
  std::vector<std::size_t> center_on(const Position2& p) {
    const Position2 d = (p - anchor_) / resolution_;  // [cells]
    const auto max_cells = static_cast<double>(max_cell_);
    if (!(std::abs(p.x() - anchor_.x()) <= kMaxOffset &&
          std::abs(p.y() - anchor_.y()) <= kMaxOffset && std::abs(d.x()) <= max_cells &&
          std::abs(d.y()) <= max_cells)) {
      throw std::invalid_argument("RollingWindow::center_on: position (" + std::to_string(p.x()) +
                                  ", " + std::to_string(p.y()) +
                                  ") is not finite or more than 1e8 m from the anchor");
    }
    const GlobalCell g = global_cell_of(p);
    return move_to({g.col - cols_ / 2, g.row - rows_ / 2});
  }

 private:
  static bool within(std::int64_t v, std::int64_t bound) noexcept {
    return v >= -bound && v <= bound;
  }
  static std::int64_t positive_mod(std::int64_t a, std::int64_t n) noexcept {
    const std::int64_t m = a % n;
    return m < 0 ? m + n : m;
  }
  void update_slot_tables() {
    for (std::int64_t r = 0; r < rows_; ++r) {
      row_base_[static_cast<std::size_t>(r)] =
          static_cast<std::size_t>(positive_mod(first_.row + r, rows_) * cols_);
    }
    for (std::int64_t c = 0; c < cols_; ++c) {
      col_slot_[static_cast<std::size_t>(c)] =
          static_cast<std::size_t>(positive_mod(first_.col + c, cols_));
    }
  }

  double resolution_;
  int cols_;
  int rows_;
  Position2 anchor_;
  std::int64_t max_cell_ = 0;  ///< Cells within kMaxOffset of the anchor (at most 2^60).
  GlobalCell first_{};
  bool placed_ = false;
  std::vector<std::size_t>
      row_base_;  ///< Local row -> slot of its local column 0 minus its offset.
  std::vector<std::size_t> col_slot_;  ///< Local column -> slot offset within a row.
};

}  // namespace undergrowth
