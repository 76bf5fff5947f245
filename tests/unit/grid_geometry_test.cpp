// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/grid/grid_geometry.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/traits/height_field.hpp"

using undergrowth::CellIndex;
using undergrowth::GridGeometry;
using undergrowth::Position2;

namespace {
GridGeometry four_by_four() {
  GridGeometry g;
  g.origin = Position2(10.0, -2.0);
  g.resolution = 0.5;
  g.cols = 4;
  g.rows = 4;
  return g;
}
}  // namespace

TEST_CASE("Cell (row r, col c) covers the documented x and y ranges", "[grid]") {
  const GridGeometry g = four_by_four();
  // col 2 covers x in [11.0, 11.5), row 1 covers y in [-1.5, -1.0).
  const auto c = g.cell_of(Position2(11.2, -1.3));
  REQUIRE(c);
  CHECK(c->col == 2);
  CHECK(c->row == 1);
  CHECK(g.linear_index(*c) == 1 * 4 + 2);
  CHECK(g.cell_at(6) == *c);
}

TEST_CASE("Points exactly on a lower edge belong to that cell, upper edges to the next", "[grid]") {
  const GridGeometry g = four_by_four();
  CHECK(g.cell_of(Position2(10.0, -2.0)) == std::optional<CellIndex>(CellIndex{0, 0}));
  CHECK(g.cell_of(Position2(10.5, -2.0)) == std::optional<CellIndex>(CellIndex{1, 0}));
  CHECK_FALSE(g.cell_of(Position2(12.0, -1.0)));  // x = upper edge of the grid
  CHECK_FALSE(g.cell_of(Position2(9.999, -1.0)));
  CHECK_FALSE(g.cell_of(Position2(std::numeric_limits<double>::quiet_NaN(), 0.0)));
}

TEST_CASE("cell_center and cell_of round-trip on every cell", "[grid]") {
  const GridGeometry g = four_by_four();
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const auto back = g.cell_of(g.cell_center({c, r}));
      REQUIRE(back);
      CHECK(*back == CellIndex{c, r});
    }
  }
}

TEST_CASE("Invalid geometries are rejected", "[grid]") {
  GridGeometry g = four_by_four();
  g.resolution = 0.0;
  CHECK_THROWS_AS(g.validate(), std::invalid_argument);
  g = four_by_four();
  g.rows = -1;
  CHECK_THROWS_AS(undergrowth::Grid<float>(g), std::invalid_argument);
}

TEST_CASE("Bilinear interpolation reproduces a plane and refuses unknown cells", "[grid]") {
  undergrowth::Grid<float> grid(four_by_four());
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      const Position2 p = grid.geometry.cell_center({c, r});
      grid(r, c) = static_cast<float>(0.5 * p.x() - 2.0 * p.y());
    }
  }
  const Position2 q(11.13, -1.27);
  CHECK(undergrowth::traits::height(grid, q) == Approx(0.5 * q.x() - 2.0 * q.y()).epsilon(1e-6));
  CHECK(std::isnan(undergrowth::traits::height(grid, Position2(10.1, -1.0))));  // outside centres
  grid(1, 2) = std::numeric_limits<float>::quiet_NaN();
  CHECK(std::isnan(undergrowth::traits::height(grid, q)));
}
