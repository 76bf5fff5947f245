// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/grid/rolling_window.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

using undergrowth::GlobalCell;
using undergrowth::RollingWindow;

namespace {
std::set<std::pair<std::int64_t, std::int64_t>> cells_of(const RollingWindow& w) {
  std::set<std::pair<std::int64_t, std::int64_t>> out;
  for (std::size_t s = 0; s < w.size(); ++s) {
    const GlobalCell g = w.cell_in_slot(s);
    out.insert({g.col, g.row});
  }
  return out;
}
}  // namespace

TEST_CASE("The first placement reports every slot as new", "[grid][rolling]") {
  RollingWindow w(0.1, 5, 4);
  CHECK_FALSE(w.placed());
  const auto entered = w.move_to({-7, 3});
  CHECK(entered.size() == 20);
  CHECK(w.placed());
}

TEST_CASE("Each slot holds exactly the window's cells, wherever the window is", "[grid][rolling]") {
  RollingWindow w(0.1, 5, 4);
  for (const GlobalCell first : {GlobalCell{0, 0}, GlobalCell{-3, 2}, GlobalCell{101, -57}}) {
    w.move_to(first);
    const auto cells = cells_of(w);
    CHECK(cells.size() == 20);
    for (const auto& [c, r] : cells) {
      CHECK(c >= first.col);
      CHECK(c < first.col + 5);
      CHECK(r >= first.row);
      CHECK(r < first.row + 4);
      CHECK(w.slot_of({c, r}) ==
            w.slot_of_local({static_cast<int>(c - first.col), static_cast<int>(r - first.row)}));
    }
  }
}

TEST_CASE("Moving keeps surviving cells in their slots and reports exactly the entered ones",
          "[grid][rolling]") {
  RollingWindow w(0.25, 6, 5);
  w.move_to({0, 0});
  std::map<std::pair<std::int64_t, std::int64_t>, std::size_t> before;
  for (std::size_t s = 0; s < w.size(); ++s) {
    const GlobalCell g = w.cell_in_slot(s);
    before[{g.col, g.row}] = s;
  }
  const auto entered = w.move_to({2, -1});  // two columns right, one row down
  // Entered = cells now inside that were not inside before: 2 * 5 + 1 * 6 - 2 * 1 = 14.
  CHECK(entered.size() == 14);
  for (std::size_t s = 0; s < w.size(); ++s) {
    const GlobalCell g = w.cell_in_slot(s);
    const auto it = before.find({g.col, g.row});
    const bool is_entered = std::find(entered.begin(), entered.end(), s) != entered.end();
    if (it != before.end()) {
      CHECK(it->second == s);  // survived: same slot
      CHECK_FALSE(is_entered);
    } else {
      CHECK(is_entered);
    }
  }
  CHECK(w.move_to({2, -1}).empty());          // not moving enters nothing
  CHECK(w.move_to({100, 100}).size() == 30);  // a jump renews everything
}

TEST_CASE("Geometry and positions agree with the global lattice", "[grid][rolling]") {
  RollingWindow w(0.1, 10, 10, undergrowth::Position2(0.05, 0.0));
  w.center_on(undergrowth::Position2(3.0, -2.0));
  const undergrowth::GridGeometry g = w.geometry();
  CHECK(g.cols == 10);
  const auto slot = w.slot_at(undergrowth::Position2(3.0, -2.0));
  REQUIRE(slot);
  const GlobalCell cell = w.cell_in_slot(*slot);
  CHECK(cell == w.global_cell_of(undergrowth::Position2(3.0, -2.0)));
  const auto local = g.cell_of(undergrowth::Position2(3.0, -2.0));
  REQUIRE(local);
  CHECK(w.slot_of_local(*local) == *slot);
  CHECK_FALSE(w.slot_at(undergrowth::Position2(30.0, -2.0)));
}

TEST_CASE("Entered slots equal a brute-force set difference for random moves", "[grid][rolling]") {
  RollingWindow w(0.1, 7, 5);
  w.move_to({3, -2});
  std::uint64_t state = 12345;
  const auto next = [&state](int span) {  // small deterministic LCG: moves in [-span, span]
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<std::int64_t>((state >> 33) % static_cast<std::uint64_t>(2 * span + 1)) -
           span;
  };
  for (int trial = 0; trial < 200; ++trial) {
    const GlobalCell old = w.first_cell();
    const GlobalCell target{old.col + next(9), old.row + next(7)};
    const auto entered = w.move_to(target);
    std::vector<std::size_t> expected;
    for (std::size_t s = 0; s < w.size(); ++s) {
      const GlobalCell g = w.cell_in_slot(s);
      const bool was_inside =
          g.col >= old.col && g.col < old.col + 7 && g.row >= old.row && g.row < old.row + 5;
      if (!was_inside) expected.push_back(s);
    }
    INFO("move from (" << old.col << ", " << old.row << ") to (" << target.col << ", " << target.row
                       << ")");
    CHECK(entered == expected);
  }
}

TEST_CASE("center_on and move_to reject a place beyond 1e8 m of the anchor and do not move",
          "[grid][rolling][validation]") {
  const undergrowth::Position2 anchor(5.0, -3.0);
  RollingWindow w(0.1, 10, 10, anchor);
  w.center_on(anchor + undergrowth::Position2(1e8, -1e8));  // the bound itself is fine
  w.center_on(undergrowth::Position2(2.0, 1.0));
  const GlobalCell before = w.first_cell();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const undergrowth::Position2& p : std::vector<undergrowth::Position2>{
           undergrowth::Position2(1e30, 0.0), undergrowth::Position2(0.0, -1e30),
           undergrowth::Position2(-1e300, 1e300), anchor + undergrowth::Position2(1.001e8, 0.0),
           anchor + undergrowth::Position2(0.0, -1.001e8), undergrowth::Position2(inf, 0.0),
           undergrowth::Position2(0.0, nan)}) {
    INFO("p = (" << p.x() << ", " << p.y() << ")");
    CHECK_THROWS_AS(w.center_on(p), std::invalid_argument);
    CHECK(w.first_cell() == before);
  }
  const std::int64_t big = std::numeric_limits<std::int64_t>::max();
  const std::int64_t small = std::numeric_limits<std::int64_t>::min();
  for (const GlobalCell first : {GlobalCell{big, 0}, GlobalCell{0, small}, GlobalCell{small, big},
                                 GlobalCell{2'000'000'000, 0}, GlobalCell{0, -2'000'000'000}}) {
    INFO("first = (" << first.col << ", " << first.row << ")");
    CHECK_THROWS_AS(w.move_to(first), std::invalid_argument);
    CHECK(w.first_cell() == before);
  }
  CHECK(w.move_to({1'000'000'000, -1'000'000'000}).size() == 100);  // 1e8 m at 0.1 m a cell
}

TEST_CASE("center_on keeps cell numbers exact at a tiny resolution",
          "[grid][rolling][validation]") {
  RollingWindow w(1e-12, 4, 4);  // 1e8 m would be 1e20 cells: more than int64 holds
  CHECK_THROWS_AS(w.center_on(undergrowth::Position2(1e8, 0.0)), std::invalid_argument);
  CHECK_FALSE(w.placed());
  const undergrowth::Position2 p(1e5, -1e5);  // 1e17 cells from the anchor
  w.center_on(p);
  CHECK(w.slot_at(p).has_value());
  CHECK(w.first_cell().col > 99'000'000'000'000'000);
  CHECK(w.first_cell().row < -99'000'000'000'000'000);
}

TEST_CASE("local_cell_of drops points far outside any window instead of overflowing",
          "[grid][rolling][validation]") {
  RollingWindow w(0.1, 10, 10);
  w.center_on(undergrowth::Position2(0.0, 0.0));
  std::int64_t col = 7;
  std::int64_t row = 7;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{
           {1e30, 0.0}, {0.0, -1e30}, {1e300, 1e300}, {-1e18, 0.0}, {nan, 0.0}}) {
    INFO("x = " << x << ", y = " << y);
    CHECK_FALSE(w.local_cell_of(x, y, col, row));
    CHECK(col == 7);  // no output
    CHECK(row == 7);
  }
  // 1e8 m from the anchor at 0.1 m a cell is 1e9 cells: kept, and far outside the window.
  REQUIRE(w.local_cell_of(1e8 + 0.05, 0.05, col, row));
  CHECK(col == 1'000'000'000 + 5);
  CHECK(row == 5);
}
