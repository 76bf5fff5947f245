// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/global_ground_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "undergrowth/ground_grid_params.hpp"

using undergrowth::CellIndex;
using undergrowth::GlobalGroundMap;
using undergrowth::Grid;
using undergrowth::GridGeometry;
using undergrowth::MapMerge;
using undergrowth::Position2;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// One snapshot of a scrolling window, shaped like an estimator (GlobalGroundMap::paint's
/// template takes anything with these four methods).
struct WindowSnapshot {
  Grid<float> h, s, n;
  Grid<std::uint8_t> st;
  [[nodiscard]] Grid<float> height() const { return h; }
  [[nodiscard]] Grid<float> height_std() const { return s; }
  [[nodiscard]] Grid<float> observation_count() const { return n; }
  [[nodiscard]] Grid<std::uint8_t> cell_states() const { return st; }
};

/// A deterministic pseudo-random integer of (window, row, col) (a fixed integer hash).
std::uint32_t hash3(int k, int r, int c) {
  std::uint32_t x = static_cast<std::uint32_t>(k) * 73856093U ^
                    static_cast<std::uint32_t>(r) * 19349663U ^
                    static_cast<std::uint32_t>(c) * 83492791U;
  x ^= x >> 13;
  x *= 0x5bd1e995U;
  x ^= x >> 15;
  return x;
}

/// Window k of a drive: `g` (its origin scrolled along the path), each layer sampled directly
/// from functions of the world cell centre and k. Counts repeat (0 ... 4) so ties occur; some
/// heights are NaN (cells the sampler has not initialised).
WindowSnapshot sample_window(const GridGeometry& g, int k) {
  WindowSnapshot w{Grid<float>(g), Grid<float>(g), Grid<float>(g), Grid<std::uint8_t>(g)};
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const Position2 p = g.cell_center({c, r});
      const std::uint32_t u = hash3(k, r, c);
      const bool unknown = u % 7 == 0;
      w.h(r, c) = unknown ? kNaN : static_cast<float>(std::sin(p.x()) + 0.5 * p.y() + 0.01 * k);
      w.s(r, c) = unknown ? kNaN : static_cast<float>(0.001 * (1 + (u >> 8) % 50));
      w.n(r, c) = static_cast<float>((u >> 4) % 5);
      w.st(r, c) = static_cast<std::uint8_t>(unknown ? 0 : 1 + (u >> 12) % 3);
    }
  }
  return w;
}

/// The oracle: for each map cell, every (window, window cell) whose centre lies in it (a map
/// finer than the windows: the window cell holding the map cell's centre), in paint order
/// (window, then row-major); of those with a finite height, the last with the largest count
/// gives the cell's layers. Unpainted cells: NaN, NaN, 0, 0.
GlobalGroundMap::Layers oracle(const GridGeometry& map,
                               const std::vector<WindowSnapshot>& windows) {
  GlobalGroundMap::Layers out{Grid<float>(map, kNaN), Grid<float>(map, kNaN), Grid<float>(map, 0.F),
                              Grid<std::uint8_t>(map, std::uint8_t{0})};
  for (int mr = 0; mr < map.rows; ++mr) {
    for (int mc = 0; mc < map.cols; ++mc) {
      const CellIndex m{mc, mr};
      const WindowSnapshot* best = nullptr;
      CellIndex best_cell;
      float best_count = -1.F;
      for (const WindowSnapshot& w : windows) {
        const bool finer = map.resolution < w.h.geometry.resolution;
        const std::optional<CellIndex> over = w.h.geometry.cell_of(map.cell_center(m));
        for (int r = 0; r < w.h.rows(); ++r) {
          for (int c = 0; c < w.h.cols(); ++c) {
            const std::optional<CellIndex> in = map.cell_of(w.h.geometry.cell_center({c, r}));
            const bool covers = finer ? over && *over == CellIndex{c, r} : in && *in == m;
            if (!covers || !std::isfinite(w.h(r, c))) continue;
            if (w.n(r, c) >= best_count) {  // the largest count, the last of equals
              best = &w;
              best_cell = {c, r};
              best_count = w.n(r, c);
            }
          }
        }
      }
      if (best == nullptr) continue;
      out.height.at(m) = best->h.at(best_cell);
      out.height_std.at(m) = best->s.at(best_cell);
      out.observation_count.at(m) = best->n.at(best_cell);
      out.state.at(m) = best->st.at(best_cell);
    }
  }
  return out;
}

/// Bitwise-equal layers (NaN equals NaN).
template <typename T>
std::size_t mismatches(const Grid<T>& a, const Grid<T>& b) {
  REQUIRE(a.data.size() == b.data.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    const bool both_nan =
        std::isnan(static_cast<double>(a.data[i])) && std::isnan(static_cast<double>(b.data[i]));
    if (!both_nan && a.data[i] != b.data[i]) ++bad;
  }
  return bad;
}

/// Paints windows of `window` (its origin moved along a curved path, `step` [m] per window) into
/// a map of `map`, and compares with the oracle.
void check_drive(const GridGeometry& map, GridGeometry window, double step, int n_windows) {
  GlobalGroundMap painted(map, MapMerge::kBestVisit);
  std::vector<WindowSnapshot> windows;
  const Position2 start = window.origin;
  for (int k = 0; k < n_windows; ++k) {
    window.origin = start + Position2(step * k, 0.3 * std::sin(0.4 * k));
    windows.push_back(sample_window(window, k));
    painted.paint(windows.back());
  }
  const GlobalGroundMap::Layers expected = oracle(map, windows);
  std::size_t painted_cells = 0;
  for (const float v : painted.height().data) painted_cells += std::isfinite(v) ? 1 : 0;
  INFO(painted_cells << " of " << map.size() << " map cells painted");
  CHECK(painted_cells > map.size() / 4);  // the drive crosses the map: the check is not vacuous
  CHECK(mismatches(painted.height(), expected.height) == 0);
  CHECK(mismatches(painted.height_std(), expected.height_std) == 0);
  CHECK(mismatches(painted.observation_count(), expected.observation_count) == 0);
  CHECK(mismatches(painted.state(), expected.state) == 0);
}

/// The 6 m x 2 m map and the 1.2 m x 0.9 m window of the drive tests (0.1 m cells).
GridGeometry drive_map() {
  GridGeometry map;
  map.origin = Position2(-0.3, -0.5);
  map.resolution = 0.1;
  map.cols = 60;
  map.rows = 20;
  return map;
}
GridGeometry drive_window() {
  GridGeometry window;
  window.resolution = 0.1;
  window.cols = 12;
  window.rows = 9;
  return window;
}

}  // namespace

TEST_CASE("GlobalGroundMap starts unknown and rejects a bad geometry or mismatched layers",
          "[global_map]") {
  GridGeometry g;
  g.cols = 4;
  g.rows = 3;
  const GlobalGroundMap map(g);
  for (const float v : map.height().data) CHECK(std::isnan(v));
  for (const float v : map.height_std().data) CHECK(std::isnan(v));
  for (const float v : map.observation_count().data) CHECK(v == 0.F);
  for (const std::uint8_t v : map.state().data) CHECK(v == 0);
  CHECK(map.geometry().size() == 12);

  GridGeometry bad = g;
  bad.resolution = 0.0;
  CHECK_THROWS_AS(GlobalGroundMap(bad), std::invalid_argument);

  GlobalGroundMap m(g);
  const Grid<float> one(g, 1.F);
  GridGeometry smaller = g;
  smaller.cols = 3;
  CHECK_THROWS_AS(m.paint(one, one, Grid<float>(smaller, 1.F), Grid<std::uint8_t>(g)),
                  std::invalid_argument);
}

TEST_CASE("kBestVisit: a scrolling window's paints equal the oracle over every window sampled",
          "[global_map]") {
  GridGeometry map = drive_map();
  GridGeometry window = drive_window();
  SECTION("window on the map's lattice, scrolling by whole cells") {
    window.origin = Position2(-1.0, -0.7);
    check_drive(map, window, 0.2, 35);
  }
  SECTION("window off the lattice, scrolling by fractions of a cell") {
    window.origin = Position2(-1.013, -0.671);
    check_drive(map, window, 0.137, 45);
  }
  SECTION("map coarser than the window: several window cells per map cell") {
    map.resolution = 0.25;
    map.cols = 26;
    map.rows = 9;
    window.origin = Position2(-0.95, -0.7);
    check_drive(map, window, 0.15, 40);
  }
  SECTION("map finer than the window, 2 x 2 map cells per window cell") {
    map.resolution = 0.05;
    map.cols = 120;
    map.rows = 40;
    window.origin = Position2(-1.0, -0.7);
    check_drive(map, window, 0.2, 35);
  }
  SECTION("map finer than the window by 2.5, off its lattice") {
    map.resolution = 0.04;
    map.cols = 150;
    map.rows = 50;
    window.origin = Position2(-1.013, -0.671);
    check_drive(map, window, 0.137, 45);
  }
}

TEST_CASE("A map finer than the window gets every cell under the window painted", "[global_map]") {
  GridGeometry window;
  window.origin = Position2(0.0, 0.0);
  window.resolution = 0.1;
  window.cols = 4;
  window.rows = 3;
  GridGeometry fine;
  fine.origin = Position2(-0.1, -0.1);
  fine.resolution = 0.03;  // no whole number of map cells per window cell
  fine.cols = 25;
  fine.rows = 20;
  for (const MapMerge merge : {MapMerge::kBestVisit, MapMerge::kFuseVisits}) {
    GlobalGroundMap map(fine, merge);
    Grid<float> h(window, 0.F);
    for (int r = 0; r < window.rows; ++r) {
      for (int c = 0; c < window.cols; ++c) h(r, c) = static_cast<float>(10 * r + c);
    }
    map.paint(h, Grid<float>(window, 0.01F), Grid<float>(window, 3.F),
              Grid<std::uint8_t>(window, std::uint8_t{1}));
    std::size_t under = 0;
    for (int r = 0; r < fine.rows; ++r) {
      for (int c = 0; c < fine.cols; ++c) {
        const std::optional<CellIndex> over = window.cell_of(fine.cell_center({c, r}));
        const float v = map.height()(r, c);
        if (!over) {
          CHECK(std::isnan(v));
          continue;
        }
        ++under;
        CHECK(v == h.at(*over));
        CHECK(map.observation_count()(r, c) == 3.F);
        CHECK(map.state()(r, c) == 1);
      }
    }
    // 0.4 m x 0.3 m of 3 cm cells: the centres at 0.005 + 0.03 k inside [0, 0.4) x [0, 0.3).
    CHECK(under == 14U * 10U);
  }
}

TEST_CASE(
    "kBestVisit: a later window with less data does not overwrite a cell, one with as much does",
    "[global_map]") {
  GridGeometry g;
  g.cols = 1;
  g.rows = 1;
  GlobalGroundMap map(g, MapMerge::kBestVisit);
  const auto window = [&](float h, float n, std::uint8_t state) {
    return WindowSnapshot{Grid<float>(g, h), Grid<float>(g, 0.01F), Grid<float>(g, n),
                          Grid<std::uint8_t>(g, state)};
  };
  map.paint(window(1.F, 5.F, 1));
  map.paint(window(2.F, 4.F, 3));  // fewer observations: kept out
  CHECK(map.height().data[0] == 1.F);
  CHECK(map.state().data[0] == 1);
  map.paint(window(3.F, 5.F, 2));  // as many: the later wins
  CHECK(map.height().data[0] == 3.F);
  CHECK(map.observation_count().data[0] == 5.F);
  CHECK(map.state().data[0] == 2);
  map.paint(window(kNaN, 9.F, 0));  // no estimate: nothing painted
  CHECK(map.height().data[0] == 3.F);
  const GlobalGroundMap::Layers layers = std::move(map).release();
  CHECK(layers.height.data[0] == 3.F);
}

TEST_CASE("covering_windows holds every window plus its margin, on the lattice, and no more",
          "[global_map]") {
  undergrowth::GroundGridParams grid;
  grid.cols = 30;
  grid.rows = 20;
  grid.resolution = 0.1;
  const double recenter = 0.5;
  const std::vector<Position2> centres{{1.234, -2.05}, {7.5, -1.0}, {4.0, 3.333}};
  const GridGeometry g = GlobalGroundMap::covering_windows(centres, grid, recenter, 1e7);
  const double res = grid.resolution;
  CHECK(g.resolution == res);
  // The origin is on the lattice of multiples of the resolution.
  CHECK(std::abs(g.origin.x() / res - std::round(g.origin.x() / res)) < 1e-9);
  CHECK(std::abs(g.origin.y() / res - std::round(g.origin.y() / res)) < 1e-9);
  // Each window, widened by the recentring distance and one cell, lies inside ...
  const double half_x = 0.5 * grid.cols * res + recenter + res;
  const double half_y = 0.5 * grid.rows * res + recenter + res;
  double lo_x = 1e9, lo_y = 1e9, hi_x = -1e9, hi_y = -1e9;
  for (const Position2& c : centres) {
    CHECK(c.x() - half_x >= g.origin.x() - 1e-9);
    CHECK(c.y() - half_y >= g.origin.y() - 1e-9);
    CHECK(c.x() + half_x <= g.origin.x() + g.cols * res + 1e-9);
    CHECK(c.y() + half_y <= g.origin.y() + g.rows * res + 1e-9);
    lo_x = std::min(lo_x, c.x() - half_x);
    lo_y = std::min(lo_y, c.y() - half_y);
    hi_x = std::max(hi_x, c.x() + half_x);
    hi_y = std::max(hi_y, c.y() + half_y);
  }
  // ... and the raster is less than a cell larger on each side than their union.
  CHECK(lo_x - g.origin.x() < res);
  CHECK(lo_y - g.origin.y() < res);
  CHECK(g.origin.x() + g.cols * res - hi_x < res);
  CHECK(g.origin.y() + g.rows * res - hi_y < res);

  // Non-finite centres are skipped; none at all gives an empty raster.
  std::vector<Position2> with_nan = centres;
  with_nan.emplace_back(std::numeric_limits<double>::quiet_NaN(), 0.0);
  const GridGeometry same = GlobalGroundMap::covering_windows(with_nan, grid, recenter, 1e7);
  CHECK(same.origin == g.origin);
  CHECK(same.cols == g.cols);
  CHECK(same.rows == g.rows);
  CHECK(GlobalGroundMap::covering_windows({}, grid, recenter, 1e7).size() == 0);

  CHECK_THROWS_AS(GlobalGroundMap::covering_windows(centres, grid, recenter, 100.0),
                  std::runtime_error);
  CHECK_THROWS_AS(GlobalGroundMap::covering_windows(centres, grid, -1.0, 1e7),
                  std::invalid_argument);
}

namespace {

/// The oracle of kFuseVisits for windows on the map's lattice (one window cell per map cell):
/// for each map cell, its visits are the runs of consecutive windows whose geometry covers the
/// cell's centre; a visit's value is its window with a finite height there and the largest count
/// (ties: the later); a visit closes when the window leaves, the last one may still be open.
/// Heights: means weighted by w = count + 1e-3; counts summed; the state of the visit with the
/// largest count (ties: the later). Stds: sqrt(rho s_sh^2 + (1 - rho) s_ind^2), rho per octave
/// of the closing visit's std from every closed visit after the first, rho = 1 - sum q d^2 /
/// sum q (s^2 + sp^2) (q the smaller weight, d the height against the earlier visits' mean, sp
/// their independent-error std), 1 below 100 such visits; where 1 - rho came out above 1, rho =
/// 0 and every std of the octave times sqrt(1 - rho).
GlobalGroundMap::Layers fused_oracle(const GridGeometry& map,
                                     const std::vector<WindowSnapshot>& windows) {
  GlobalGroundMap::Layers out{Grid<float>(map, kNaN), Grid<float>(map, kNaN), Grid<float>(map, 0.F),
                              Grid<std::uint8_t>(map, std::uint8_t{0})};
  struct Value {
    float h, s, n;
    std::uint8_t st;
    bool closed;
  };
  std::vector<std::vector<Value>> visits(map.size());
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Position2 centre = map.cell_center(map.cell_at(i));
    std::optional<Value> open;
    bool covered_before = false;
    for (const WindowSnapshot& w : windows) {
      const std::optional<CellIndex> in = w.h.geometry.cell_of(centre);
      if (!in && covered_before && open) {  // the window left the cell: its visit ends
        open->closed = true;
        visits[i].push_back(*open);
        open.reset();
      }
      covered_before = in.has_value();
      if (in && std::isfinite(w.h.at(*in)) && (!open || w.n.at(*in) >= open->n)) {
        open = Value{w.h.at(*in), w.s.at(*in), w.n.at(*in), w.st.at(*in), false};
      }
    }
    if (open) visits[i].push_back(*open);
  }
  const auto weight = [](const Value& v) {
    return static_cast<double>(v.n) + 1e-3;
  };
  const auto octave = [](double sd) {
    const double o = std::floor(std::log2(sd / 1e-3));
    return !(o > 0.0) ? std::size_t{0} : std::min(static_cast<std::size_t>(o), std::size_t{10});
  };
  std::vector<double> d2(11, 0.0), v2(11, 0.0), pairs(11, 0.0);
  for (const std::vector<Value>& cell : visits) {
    double w = 0.0, wh = 0.0, ws = 0.0, w2var = 0.0;
    for (const Value& v : cell) {
      const double wt = weight(v);
      if (v.closed && std::isfinite(v.s) && ws > 0.0) {
        const std::size_t k = octave(v.s);
        const double d = v.h - wh / w;
        const double q = std::min(wt, w);
        d2[k] += q * d * d;
        v2[k] += q * (static_cast<double>(v.s) * v.s + w2var / (ws * ws));
        pairs[k] += 1.0;
      }
      if (!v.closed) break;  // the open visit is the last
      w += wt;
      wh += wt * v.h;
      if (std::isfinite(v.s)) {
        ws += wt;
        w2var += wt * wt * static_cast<double>(v.s) * v.s;
      }
    }
  }
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (visits[i].empty()) continue;
    double sw = 0.0, swh = 0.0, sws = 0.0, swsd = 0.0, w2var = 0.0, count = 0.0, best = -1.0;
    std::uint8_t st = 0;
    for (const Value& v : visits[i]) {
      const double wt = weight(v);
      sw += wt;
      swh += wt * v.h;
      if (std::isfinite(v.s)) {
        swsd += wt * v.s;
        sws += wt;
        w2var += wt * wt * static_cast<double>(v.s) * v.s;
      }
      count += v.n;
      if (v.n >= best) {
        best = v.n;
        st = v.st;
      }
    }
    out.height.data[i] = static_cast<float>(swh / sw);
    if (sws > 0.0) {
      const double shared = swsd / sws;
      const std::size_t k = octave(shared);
      const bool learned = pairs[k] >= 100.0 && v2[k] > 0.0;
      const double r = learned ? d2[k] / v2[k] : 0.0;
      const double rho = learned ? std::clamp(1.0 - r, 0.0, 1.0) : 1.0;
      const double scale = r > 1.0 ? std::sqrt(r) : 1.0;
      out.height_std.data[i] = static_cast<float>(
          scale * (visits[i].size() == 1
                       ? shared
                       : std::sqrt(rho * shared * shared + (1.0 - rho) * w2var / (sws * sws))));
    }
    out.observation_count.data[i] = static_cast<float>(count);
    out.state.data[i] = st;
  }
  return out;
}

std::size_t far_apart(const Grid<float>& a, const Grid<float>& b, double tol) {
  REQUIRE(a.data.size() == b.data.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    const bool both_nan = std::isnan(a.data[i]) && std::isnan(b.data[i]);
    if (!both_nan && !(std::abs(a.data[i] - b.data[i]) <= tol)) ++bad;
  }
  return bad;
}

}  // namespace

TEST_CASE("kFuseVisits: a drive that crosses the map three times equals the visit oracle",
          "[global_map]") {
  GridGeometry map = drive_map();
  GridGeometry window = drive_window();
  // Out along x, back, and out again on the map's lattice: most cells get three visits, and
  // some windows leave cells NaN while still covering them (open visits kept, not doubled).
  std::vector<WindowSnapshot> windows;
  GlobalGroundMap fused(map);  // kFuseVisits is the default
  int k = 0;
  for (const int dir : {1, -1, 1}) {
    for (int step = 0; step < 25; ++step, ++k) {
      const int col = dir > 0 ? step * 2 : 48 - step * 2;
      window.origin = map.origin + Position2(col * 0.1 - 0.2, (k % 3) * 0.1);
      windows.push_back(sample_window(window, k));
      fused.paint(windows.back());
    }
  }
  fused.settle();  // every cell with the shared error learned at the end, as the oracle has it
  const GlobalGroundMap::Layers expected = fused_oracle(map, windows);
  std::size_t multi = 0;  // cells whose count sums more than one visit's (checks are not vacuous)
  const GlobalGroundMap::Layers best = [&] {
    GlobalGroundMap b(map, MapMerge::kBestVisit);
    for (const WindowSnapshot& w : windows) b.paint(w);
    return std::move(b).release();
  }();
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (fused.observation_count().data[i] > best.observation_count.data[i]) ++multi;
  }
  INFO(multi << " cells fuse several visits");
  CHECK(multi > map.size() / 4);
  CHECK(far_apart(fused.height(), expected.height, 1e-6) == 0);
  CHECK(far_apart(fused.height_std(), expected.height_std, 1e-7) == 0);
  CHECK(far_apart(fused.observation_count(), expected.observation_count, 1e-3) == 0);
  CHECK(mismatches(fused.state(), expected.state) == 0);
}

TEST_CASE("kFuseVisits: visits are count-weighted, within one, the paint with the most data",
          "[global_map]") {
  GridGeometry map;
  map.cols = 1;
  map.rows = 1;
  GridGeometry away = map;
  away.origin = Position2(5.0, 5.0);  // a window that does not cover the cell
  GlobalGroundMap fused(map);
  const auto window = [](const GridGeometry& g, float h, float s, float n, std::uint8_t state) {
    return WindowSnapshot{Grid<float>(g, h), Grid<float>(g, s), Grid<float>(g, n),
                          Grid<std::uint8_t>(g, state)};
  };
  fused.paint(window(map, 0.5F, 0.01F, 8.F, 1));   // visit 1, superseded within the visit
  fused.paint(window(map, 1.0F, 0.02F, 10.F, 1));  // more data: visit 1's value
  fused.paint(window(map, 0.7F, 0.01F, 2.F, 3));   // its data expired (frozen): kept out
  CHECK(fused.height().data[0] == 1.0F);           // one visit: its value as painted
  CHECK(fused.height_std().data[0] == 0.02F);
  CHECK(fused.observation_count().data[0] == 10.F);
  fused.paint(window(away, 9.F, 9.F, 99.F, 2));    // the window leaves: visit 1 closes
  fused.paint(window(map, 2.0F, 0.04F, 30.F, 2));  // visit 2
  fused.paint(window(map, kNaN, kNaN, 0.F, 0));    // still covered, no estimate: visit 2 open
  const double w1 = 10.001;
  const double w2 = 30.001;
  CHECK(fused.height().data[0] == Approx((w1 * 1.0 + w2 * 2.0) / (w1 + w2)).epsilon(1e-6));
  CHECK(fused.height_std().data[0] == Approx((w1 * 0.02 + w2 * 0.04) / (w1 + w2)).epsilon(1e-5));
  CHECK(fused.observation_count().data[0] == 40.F);
  CHECK(fused.state().data[0] == 2);  // the visit with the most observations
  // A visit of a bridged cell (no observations) barely moves a measured value.
  fused.paint(window(away, 9.F, 9.F, 99.F, 2));
  fused.paint(window(map, 100.F, 1.F, 0.F, 2));
  CHECK(std::abs(fused.height().data[0] - 1.75F) < 0.01F);
}

TEST_CASE("kFuseVisits learns how much of the visits' error is shared, and the fused std holds",
          "[global_map]") {
  // 2000 cells, each visited twice with the same count and std s; each visit's error is a
  // shared part (variance rho s^2, the same in both visits) plus its own (variance
  // (1 - rho) s^2). The map must learn rho from how far the second visits land from the first,
  // and its fused std must then describe the fused errors.
  // rho < 0: the errors are independent and sqrt(1 - rho) times larger than the painted std
  // (the visits know nothing of, say, pose drift), which the map must widen.
  const double rho = GENERATE(0.2, 0.7, -3.0);
  constexpr double kStd = 0.02;
  const double error_std = rho < 0.0 ? kStd * std::sqrt(1.0 - rho) : kStd;
  GridGeometry map;
  map.cols = 200;
  map.rows = 10;
  GridGeometry away = map;
  away.origin = Position2(100.0, 100.0);  // a window that covers none of the map
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> shared(map.size());
  for (double& e : shared) e = rho < 0.0 ? 0.0 : std::sqrt(rho) * kStd * normal(rng);
  const auto visit = [&] {
    WindowSnapshot w{Grid<float>(map), Grid<float>(map, static_cast<float>(kStd)),
                     Grid<float>(map, 40.F), Grid<std::uint8_t>(map, std::uint8_t{1})};
    for (std::size_t i = 0; i < map.size(); ++i) {
      const double own = rho < 0.0 ? error_std : std::sqrt(1.0 - rho) * kStd;
      w.h.data[i] = static_cast<float>(shared[i] + own * normal(rng));
    }
    return w;
  };
  const WindowSnapshot nowhere{Grid<float>(away, 0.F), Grid<float>(away, 0.F),
                               Grid<float>(away, 0.F), Grid<std::uint8_t>(away)};
  GlobalGroundMap fused(map);
  CHECK(fused.shared_error_fraction(kStd) == 1.0);  // nothing learned yet: all shared
  for (int pass = 0; pass < 2; ++pass) {
    fused.paint(visit());
    fused.paint(nowhere);  // the window leaves: the visits close
  }
  // Each pair's d^2 has expectation 2 (1 - rho) s^2; over 2000 pairs rho is within ~0.04 (and
  // 1 - rho within ~0.2 at 4).
  CHECK(fused.shared_error_fraction(kStd) == Approx(std::max(rho, 0.0)).margin(0.06));
  CHECK(fused.visit_std_scale(kStd) ==
        Approx(rho < 0.0 ? std::sqrt(1.0 - rho) : 1.0).epsilon(0.05));
  const GlobalGroundMap::Layers layers = std::move(fused).release();
  // Two equal visits: the fused std is s sqrt(rho + (1 - rho) / 2) (independent and too
  // small: the true std over sqrt(2)) ...
  const double expected_std =
      rho < 0.0 ? error_std / std::sqrt(2.0) : kStd * std::sqrt(rho + 0.5 * (1.0 - rho));
  CHECK(layers.height_std.data[0] == Approx(expected_std).epsilon(0.05));
  // ... and about 95 % of the fused errors (the truth is 0) lie within +-2 std.
  std::size_t within = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (std::abs(layers.height.data[i]) <= 2.0F * layers.height_std.data[i]) ++within;
  }
  const double share = static_cast<double>(within) / static_cast<double>(map.size());
  CHECK(share > 0.93);
  CHECK(share < 0.97);
}

TEST_CASE("kFuseVisits: a cell painted once, before the map learned to widen, is widened too",
          "[global_map]") {
  // Rows 0-9 are visited twice, each visit's error independent and twice its std, so the map
  // learns to widen stds of 2 cm twofold; row 10 was painted once, before that, and its visit is
  // still open (the windows keep covering it, with no estimate there), so every paint updates
  // its std.
  constexpr float kStd = 0.02F;
  GridGeometry map;
  map.cols = 200;
  map.rows = 11;
  GridGeometry last_row = map;
  last_row.rows = 1;
  last_row.origin = Position2(0.0, 10 * map.resolution);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto window = [&](const GridGeometry& g, bool rows_0_9, bool row_10) {
    WindowSnapshot w{Grid<float>(g, kNaN), Grid<float>(g, kStd), Grid<float>(g, 40.F),
                     Grid<std::uint8_t>(g, std::uint8_t{1})};
    for (int r = 0; r < g.rows; ++r) {
      const bool last = g.rows == 1 || r == 10;
      for (int c = 0; c < g.cols; ++c) {
        if (last ? row_10 : rows_0_9) w.h(r, c) = static_cast<float>(2.0 * kStd * normal(rng));
      }
    }
    return w;
  };
  GlobalGroundMap fused(map);
  fused.paint(window(map, false, true));  // row 10's one visit
  for (int pass = 0; pass < 2; ++pass) {
    fused.paint(window(map, true, false));        // a visit of rows 0-9
    fused.paint(window(last_row, false, false));  // it closes; row 10 stays covered
  }
  const std::size_t last = map.linear_index({7, 10});
  REQUIRE(fused.visit_std_scale(kStd) == Approx(2.0).epsilon(0.1));
  const float widened = fused.height_std().data[last];
  CHECK(widened == Approx(kStd * fused.visit_std_scale(kStd)));
  CHECK(fused.observation_count().data[last] == 40.F);  // still its one visit
  fused.settle();                                       // nothing left to bring up to date
  CHECK(fused.height_std().data[last] == widened);
  // The same cell without anything learned keeps its std as painted.
  GlobalGroundMap once(map);
  once.paint(window(map, false, true));
  CHECK(once.height_std().data[last] == kStd);
}
