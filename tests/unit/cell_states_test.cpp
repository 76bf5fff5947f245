// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground/cell_states.hpp"

#include <cstdint>
#include <limits>

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

TEST_CASE("A fully obscured patch is bridged from the surrounding ground, no data is NaN",
          "[ground_grid]") {
  std::mt19937_64 rng(6);
  const HeightModel<> model = ground_model(0.01, 6);
  GroundGridParams p = small_params(30, 5);
  p.bridge_radius = 5;
  p.sigma_g = 0.02;
  GroundGrid<> grid(p);
  Points pts;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 30; ++c) {
      if ((c >= 5 && c < 14) || c >= 20) continue;  // obscured patch 5..13; nothing beyond 19
      add_cell_points(pts, c, r, p.resolution, 0.2, 10, [&] { return 0.01 * normal(rng); });
    }
  }
  grid.add_frame(pts);
  grid.initialise_new_cells(model);
  run(grid, model, 300);
  const undergrowth::Grid<float> h = grid.height();
  const undergrowth::Grid<float> sd = grid.height_std();
  for (int r = 0; r < 5; ++r) {
    for (int c = 5; c < 14; ++c) {  // data within 5 cells on both sides (columns 4 and 14)
      const std::size_t s = slot(grid, c, r);
      CHECK(grid.cell_state(s) == CellState::kBridged);
      CHECK(h(r, c) == Approx(0.2).margin(0.05));  // bridged (the prior sags it a little) ...
      CHECK(grid.bounds(s).lo < 0.2 - 0.25);       // ... not dropped to its bound
      CHECK(std::isfinite(sd(r, c)));
    }
    // Beyond the data's edge (column 19) there is data on one side only: not bridged (no
    // extrapolation), although it is within bridge_radius.
    for (int c = 20; c < 30; ++c) {
      CHECK(grid.cell_state(slot(grid, c, r)) == CellState::kUnknown);
      CHECK(std::isnan(h(r, c)));
      CHECK(std::isnan(sd(r, c)));
    }
  }
}

TEST_CASE("Bounds and states equal brute force while scrolling, adding and expiring data",
          "[ground_grid][oracle]") {
  // The grid recomputes bounds and states only around the cells whose data changed (and the
  // window's entering and leaving edges). After every update, every cell is checked against a
  // brute-force scan of the histograms around it: own data <=> observed with bounds from the
  // bound_radius neighbourhood; otherwise data within bridge_radius (on two opposite sides with
  // bridge_between_data) => bridged (those bounds) or frozen; none => unknown or frozen. The low
  // bound is the minimum (bound_quantile 0) or the robust low, recomputed here from its definition
  // (quadratic scans).
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(23);
  const HeightModel<> model = terrain.model(20000, rng);
  struct Case {
    int threads;
    double quantile;
    bool between;
    double canopy_rise;
    int bound_radius;            // 1: the 3 x 3 neighbourhoods sorted side by side; else one by one
    double canopy_weight = 1.0;  // < 1: canopy cells bounded below by their reference low
  };
  for (const Case k :
       {Case{1, 0.0, true, 0.0, 1}, Case{2, 0.0, false, 0.04, 1}, Case{1, 0.05, true, 0.06, 1},
        Case{2, 0.3, true, 0.02, 1}, Case{1, 0.05, false, 0.0, 1}, Case{2, 0.05, true, 0.06, 2},
        Case{1, 0.05, true, 0.06, 0}, Case{2, 0.05, true, 0.04, 1, 0.0},
        Case{1, 0.0, false, 0.04, 2, 0.5}}) {
    const int threads = k.threads;
    GroundGridParams p = small_params(40, 31);
    p.horizon_frames = 3;
    p.bridge_radius = 3;
    p.bound_radius = k.bound_radius;
    p.threads = threads;
    p.bound_quantile = k.quantile;
    p.bridge_between_data = k.between;
    p.canopy_rise = k.canopy_rise;
    p.canopy_weight = k.canopy_weight;
    int canopy_cells = 0;
    int relaxed_cells = 0;  // canopy cells whose reference low set the lower bound
    GroundGrid<> grid(p, Position2(0.13, -0.21));
    Position2 centre(2.0, 1.5);
    int checked_cells = 0;
    for (int u = 0; u < 40; ++u) {
      // Small steps in any direction, now and then a jump of more than the window.
      const double jump = uniform(rng, 0.0, 1.0) < 0.05 ? 6.0 : 0.35;
      centre += Position2(uniform(rng, -jump, jump), uniform(rng, -jump, jump));
      grid.center_on(centre);
      // Points over a random sub-rectangle of the window (some frames empty).
      const undergrowth::GridGeometry g = grid.geometry();
      const double x0 = g.origin.x() + uniform(rng, 0.0, 0.8) * g.cols * g.resolution;
      const double y0 = g.origin.y() + uniform(rng, 0.0, 0.8) * g.rows * g.resolution;
      const double wx = uniform(rng, 0.2, 1.5);
      const double wy = uniform(rng, 0.2, 1.5);
      Points pts;
      const int n = uniform(rng, 0.0, 1.0) < 0.1 ? 0 : 300;
      for (int i = 0; i < n; ++i) {
        const double x = x0 + wx * uniform(rng, 0.0, 1.0);
        const double y = y0 + wy * uniform(rng, 0.0, 1.0);
        // 2 % outliers 0.5-5 m below the ground, which the robust bounds must ignore.
        const double below = uniform(rng, 0.0, 1.0) < 0.02 ? uniform(rng, 0.5, 5.0) : 0.0;
        pts.emplace_back(x, y, terrain.ground(x, y) + terrain.draw_offset(rng) - below);
      }
      grid.add_frame(pts);
      grid.resample(model);
      const auto range_of = [&](int c, int r, int radius, std::int64_t& lo, std::int64_t& hi) {
        lo = std::numeric_limits<std::int64_t>::max();
        hi = std::numeric_limits<std::int64_t>::min();
        for (int rr = std::max(r - radius, 0); rr <= std::min(r + radius, p.rows - 1); ++rr) {
          for (int cc = std::max(c - radius, 0); cc <= std::min(c + radius, p.cols - 1); ++cc) {
            for (const undergrowth::ObservationBin& b : grid.histogram(slot(grid, cc, rr))) {
              lo = std::min(lo, b.bin);
              hi = std::max(hi, b.bin);
            }
          }
        }
        return lo <= hi;
      };
      // A cell's own low (detail::cell_low_bin): the lowest b with more than
      // max(q n, 1) of its n points at or below it, else its highest bin (points of weight 1).
      const auto own_low = [&](const std::vector<undergrowth::ObservationBin>& own) {
        double points = 0.0;
        std::int64_t top = std::numeric_limits<std::int64_t>::min();
        for (const undergrowth::ObservationBin& b : own) {
          points += b.weight;
          top = std::max(top, b.bin);
        }
        std::int64_t best = top;
        for (const undergrowth::ObservationBin& b : own) {
          double below = 0.0;
          for (const undergrowth::ObservationBin& o : own) below += o.bin <= b.bin ? o.weight : 0.0;
          if (below > std::max(p.bound_quantile * points, 1.0)) best = std::min(best, b.bin);
        }
        return best;
      };
      // A neighbourhood's low: the (1 + ceil(m / 4))-th lowest own low of its m > 1 cells with
      // data, the one low of a single cell.
      const auto robust_low = [&](int c, int r, int radius) {
        std::vector<std::int64_t> lows;
        for (int rr = std::max(r - radius, 0); rr <= std::min(r + radius, p.rows - 1); ++rr) {
          for (int cc = std::max(c - radius, 0); cc <= std::min(c + radius, p.cols - 1); ++cc) {
            const auto own = grid.histogram(slot(grid, cc, rr));
            if (!own.empty()) lows.push_back(own_low(own));
          }
        }
        std::sort(lows.begin(), lows.end());
        const std::size_t m = lows.size();
        return lows.at(m == 1 ? 0 : (m + 3) / 4);
      };
      // Cells with data in local columns [c0, c1] x rows [r0, r1] (inclusive, clipped).
      const auto any_data = [&](int c0, int c1, int r0, int r1) {
        for (int rr = std::max(r0, 0); rr <= std::min(r1, p.rows - 1); ++rr) {
          for (int cc = std::max(c0, 0); cc <= std::min(c1, p.cols - 1); ++cc) {
            if (!grid.histogram(slot(grid, cc, rr)).empty()) return true;
          }
        }
        return false;
      };
      // bridge_between_data: along the cell's row, column or a diagonal, the nearest cells with
      // data on the two sides are at most 2 bridge_radius steps apart.
      const auto two_sided = [&](int c, int r) {
        const int span = 2 * p.bridge_radius;
        const auto steps = [&](int dc, int dr) {  // to the nearest data along (dc, dr)
          for (int step = 1; step <= span; ++step) {
            if (any_data(c + step * dc, c + step * dc, r + step * dr, r + step * dr)) return step;
          }
          return span + 100;
        };
        for (const auto& d :
             {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{1, -1}}) {
          if (steps(d.first, d.second) + steps(-d.first, -d.second) <= span) return true;
        }
        return false;
      };
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) {
          const std::size_t sl = slot(grid, c, r);
          const CellState st = grid.cell_state(sl);
          std::int64_t lo = 0;
          std::int64_t hi = 0;
          std::int64_t reference = std::numeric_limits<std::int64_t>::max();
          INFO("update " << u << " threads " << threads << " quantile " << p.bound_quantile
                         << " bound_radius " << p.bound_radius << " cell " << c << "," << r);
          if (!grid.histogram(sl).empty()) {
            REQUIRE(st == CellState::kObserved);
            REQUIRE(range_of(c, r, p.bound_radius, lo, hi));
            if (p.canopy_rise > 0.0) {
              // Canopy: own low more than canopy_rise above the median (element m / 2 of the m
              // sorted) own low of the cells with data at row and column offsets -b, 0, b
              // (b = bridge_radius); none: the cell's own. A cell's own low is its robust
              // low, or its lowest bin with bound_quantile 0.
              const auto low_of = [&](const std::vector<undergrowth::ObservationBin>& own) {
                return p.bound_quantile > 0.0 ? own_low(own) : own.front().bin;
              };
              std::vector<std::int64_t> lows;
              const int b = p.bridge_radius;
              for (int rr = r - b; rr <= r + b; rr += std::max(b, 1)) {
                for (int cc = c - b; cc <= c + b; cc += std::max(b, 1)) {
                  if (rr < 0 || rr >= p.rows || cc < 0 || cc >= p.cols) continue;
                  const auto own = grid.histogram(slot(grid, cc, rr));
                  if (!own.empty()) lows.push_back(low_of(own));
                }
              }
              const std::int64_t self = low_of(grid.histogram(sl));
              if (lows.empty()) lows.push_back(self);
              std::sort(lows.begin(), lows.end());
              const double rise = static_cast<double>(self - lows[lows.size() / 2]) * p.bin_size;
              REQUIRE(grid.canopy_cell(sl) == (rise > p.canopy_rise));
              if (grid.canopy_cell(sl) && p.canopy_weight < 1.0) reference = lows[lows.size() / 2];
              canopy_cells += grid.canopy_cell(sl) ? 1 : 0;
            } else {
              REQUIRE_FALSE(grid.canopy_cell(sl));
            }
            if (p.bound_quantile > 0.0) lo = robust_low(c, r, p.bound_radius);
            if (reference < lo) {
              lo = reference;
              ++relaxed_cells;
            }
          } else if (range_of(c, r, p.bridge_radius, lo, hi) &&
                     (!p.bridge_between_data || two_sided(c, r))) {
            REQUIRE((st == CellState::kBridged || st == CellState::kFrozen));
            if (st == CellState::kFrozen) continue;
            if (p.bound_quantile > 0.0) lo = robust_low(c, r, p.bridge_radius);
          } else {
            REQUIRE((st == CellState::kUnknown || st == CellState::kFrozen));
            continue;
          }
          const undergrowth::HeightBounds b = grid.bounds(sl);
          REQUIRE(b.lo ==
                  Approx(static_cast<double>(lo) * p.bin_size - p.bound_below).margin(1e-12));
          REQUIRE(b.hi ==
                  Approx(static_cast<double>(hi + 1) * p.bin_size + p.bound_above).margin(1e-12));
          ++checked_cells;
        }
      }
    }
    CHECK(checked_cells > 5000);
    if (p.canopy_rise > 0.0) CHECK(canopy_cells > 0);
    if (p.canopy_weight < 1.0) CHECK(relaxed_cells > 0);
  }
}

TEST_CASE("Scrolling keeps each world cell's state and resets entered cells", "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(9);
  const HeightModel<> model = terrain.model(20000, rng);
  GroundGridParams p = small_params(12, 10);
  p.sweeps_per_update = 5;
  GroundGrid<> grid(p);
  grid.center_on(Position2(1.0, 1.0));
  grid.add_frame(terrain.frame(grid.geometry(), 3000, rng));
  grid.initialise_new_cells(model);
  grid.resample(model);
  const undergrowth::GridGeometry g0 = grid.geometry();
  const undergrowth::Grid<float> h0 = grid.height();
  const undergrowth::Grid<float> s0 = grid.height_std();
  grid.center_on(Position2(1.33, 0.85));  // +3 columns, -2 rows
  const undergrowth::GridGeometry g1 = grid.geometry();
  CHECK(g1.origin.x() == Approx(g0.origin.x() + 0.3));
  CHECK(g1.origin.y() == Approx(g0.origin.y() - 0.2));
  const undergrowth::Grid<float> h1 = grid.height();
  const undergrowth::Grid<float> s1 = grid.height_std();
  int kept = 0;
  for (int r = 0; r < g1.rows; ++r) {
    for (int c = 0; c < g1.cols; ++c) {
      const std::optional<undergrowth::CellIndex> old = g0.cell_of(g1.cell_center({c, r}));
      if (old) {
        CHECK(std::memcmp(&h1(r, c), &h0.at(*old), sizeof(float)) == 0);
        CHECK(std::memcmp(&s1(r, c), &s0.at(*old), sizeof(float)) == 0);
        ++kept;
      } else {
        CHECK(std::isnan(h1(r, c)));
        CHECK(grid.observation_count()(r, c) == 0.0F);
      }
    }
  }
  CHECK(kept == (12 - 3) * (10 - 2));
  // Sampling goes on after the scroll.
  grid.add_frame(terrain.frame(grid.geometry(), 3000, rng));
  CHECK(grid.initialise_new_cells(model) == static_cast<std::size_t>(12 * 10 - kept));
  CHECK(grid.resample(model) == 5);
}

TEST_CASE("Cells bridged from data that scrolls out of the window freeze", "[ground_grid]") {
  // A band of data in the window's first three columns bridges the four columns beside it
  // (one-sided: bridge_between_data off). The window then moves three columns on, so that the
  // band leaves it whole: the bridged cells lose their data and must freeze, keeping their
  // estimate. The first, empty frame makes the band's refresh a regional one, so only the band
  // and what it reached mark where anything can change (CellStates' live box).
  std::mt19937_64 rng(12);
  const HeightModel<> model = ground_model(0.01, 6);
  GroundGridParams p = small_params(20, 5);
  p.bridge_radius = 4;
  p.bridge_between_data = false;
  GroundGrid<> grid(p);
  grid.add_frame(Points{});
  Points band;
  for (int r = 0; r < p.rows; ++r) {
    for (int c = 0; c < 3; ++c) {
      add_cell_points(band, c, r, p.resolution, 0.2, 10, [&] { return 0.01 * normal(rng); });
    }
  }
  grid.add_frame(band);
  run(grid, model, 5);
  for (int r = 0; r < p.rows; ++r) {
    for (int c = 3; c < 7; ++c) REQUIRE(grid.cell_state(slot(grid, c, r)) == CellState::kBridged);
  }
  const undergrowth::Grid<float> before = grid.height();
  const undergrowth::GridGeometry g = grid.geometry();
  grid.center_on(g.cell_center({p.cols / 2 + 3, p.rows / 2}));
  REQUIRE(grid.geometry().origin.x() == Approx(g.origin.x() + 3 * p.resolution));
  grid.add_frame(Points{});
  const undergrowth::Grid<float> after = grid.height();
  for (int r = 0; r < p.rows; ++r) {
    for (int c = 0; c < p.cols; ++c) {
      INFO("cell " << c << "," << r);
      const CellState st = grid.cell_state(slot(grid, c, r));
      if (c < 4) {  // formerly bridged: frozen, the estimate kept
        CHECK(st == CellState::kFrozen);
        CHECK(std::isfinite(after(r, c)));
        CHECK(after(r, c) == Approx(before(r, c + 3)).margin(1e-6));
      } else {
        CHECK(st == CellState::kUnknown);
      }
    }
  }
}

TEST_CASE("Robust bounds ignore outliers far below the ground, the minimum does not",
          "[ground_grid][outliers]") {
  // A flat 10 x 10 patch at 0.2 m, 40 points per cell; one cell also holds a point 10 m down,
  // and a corner cell holds nothing but a point 3 m down (a sparse outlier cell).
  std::mt19937_64 rng(41);
  const HeightModel<> model = ground_model(0.01, 6);
  for (const double quantile : {0.0, 0.05}) {
    GroundGridParams p = small_params(10, 10);
    p.bound_quantile = quantile;
    GroundGrid<> grid(p);
    Points pts;
    for (int r = 0; r < 10; ++r) {
      for (int c = 0; c < 10; ++c) {
        if (c == 9 && r == 9) continue;
        add_cell_points(pts, c, r, p.resolution, 0.2, 40, [&] { return 0.01 * normal(rng); });
      }
    }
    pts.emplace_back(4.5 * p.resolution, 4.5 * p.resolution, 0.2 - 10.0);  // in cell (4, 4)
    pts.emplace_back(9.5 * p.resolution, 9.5 * p.resolution, 0.2 - 3.0);   // alone in (9, 9)
    grid.add_frame(pts);
    grid.initialise_new_cells(model);
    run(grid, model, 200);  // the running average of the samples forgets the initial ones
    const undergrowth::Grid<float> h = grid.height();
    double lowest_bound = 0.0;
    double lowest_height = 1.0;
    for (int r = 0; r < 10; ++r) {
      for (int c = 0; c < 10; ++c) {
        lowest_bound = std::min(lowest_bound, grid.bounds(slot(grid, c, r)).lo);
        lowest_height = std::min(lowest_height, static_cast<double>(h(r, c)));
      }
    }
    INFO("bound_quantile " << quantile << ": lowest bound " << lowest_bound << ", lowest height "
                           << lowest_height);
    if (quantile == 0.0) {
      CHECK(lowest_bound < -9.0);  // the paper's bounds follow the outlier down
    } else {
      // Every cell, the outliers' own included, keeps bounds and heights near the ground.
      CHECK(lowest_bound > 0.2 - p.bound_below - 0.05);
      CHECK(lowest_height > 0.2 - 0.05);
    }
  }
}
