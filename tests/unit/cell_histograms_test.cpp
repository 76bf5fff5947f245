// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground/cell_histograms.hpp"

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

TEST_CASE("Points are binned per cell on the absolute height lattice", "[ground_grid]") {
  GroundGridParams p = small_params(4, 3);
  GroundGrid<> g(p);
  const Points pts = {{0.05, 0.05, 0.123},
                      {0.06, 0.04, 0.1299},
                      {0.05, 0.05, -0.001},
                      {0.35, 0.25, 1.0},
                      {0.45, 0.05, 0.0},
                      {-0.01, 0.05, 0.0},
                      {0.05, 0.05, std::numeric_limits<double>::quiet_NaN()}};
  CHECK(g.add_frame(pts) == 4);  // one beyond x, one beyond -x, one NaN
  const std::vector<undergrowth::ObservationBin> h = g.histogram(slot(g, 0, 0));
  REQUIRE(h.size() == 2);
  CHECK(h[0].bin == -1);
  CHECK(h[0].weight == 1.0);
  CHECK(h[1].bin == 12);
  CHECK(h[1].weight == 2.0);
  const undergrowth::Grid<float> count = g.observation_count();
  CHECK(count(0, 0) == 3.0F);
  CHECK(count(2, 3) == 1.0F);
  CHECK(count(1, 1) == 0.0F);
  CHECK(g.cell_state(slot(g, 0, 0)) == CellState::kPending);
}

TEST_CASE("Observations expire after horizon_frames, cells without data freeze", "[ground_grid]") {
  std::mt19937_64 rng(12);
  const HeightModel<> model = random_model(rng);
  GroundGridParams p = small_params(6, 1);
  p.horizon_frames = 2;
  p.bridge_radius = 1;
  p.bridge_between_data = false;  // cell 1 is bridged from cell 0 alone (one-sided)
  GroundGrid<> grid(p);
  const auto frame = [&](int col, int n) {
    Points pts;
    add_cell_points(pts, col, 0, p.resolution, 0.3, n, [&] { return uniform(rng, 0.0, 0.2); });
    return pts;
  };
  grid.add_frame(frame(0, 5));
  grid.resample(model);
  grid.add_frame(frame(3, 4));
  grid.resample(model);
  CHECK(grid.observation_count()(0, 0) == 5.0F);
  const std::size_t s0 = slot(grid, 0, 0);
  CHECK(grid.cell_state(s0) == CellState::kObserved);
  CHECK(grid.cell_state(slot(grid, 1, 0)) == CellState::kBridged);
  grid.add_frame(frame(3, 6));  // frame 1 expires: cell 0 has no data left
  CHECK(grid.observation_count()(0, 0) == 0.0F);
  CHECK(grid.observation_count()(0, 3) == 10.0F);
  CHECK(grid.cell_state(s0) == CellState::kFrozen);
  CHECK(grid.cell_state(slot(grid, 1, 0)) == CellState::kFrozen);  // its support expired too
  const float before = grid.height()(0, 0);
  CHECK(std::isfinite(before));
  run(grid, model, 5);
  CHECK(grid.height()(0, 0) == before);  // frozen: kept, not resampled
  grid.add_frame(frame(0, 3));           // data again: sampled again, no re-initialisation
  CHECK(grid.cell_state(s0) == CellState::kObserved);
  CHECK(grid.initialise_new_cells(model) == 0);
}

TEST_CASE("With horizon_frames = 1 a cell holds exactly the latest frame", "[ground_grid]") {
  GroundGridParams p = small_params(3, 3);
  p.horizon_frames = 1;
  for (const int threads : {1, 2}) {
    p.threads = threads;
    GroundGrid<> grid(p);
    grid.add_frame(Points{{0.05, 0.05, 0.11}, {0.05, 0.05, 0.12}, {0.15, 0.15, 0.3}});
    CHECK(grid.observation_count()(0, 0) == 2.0F);
    grid.add_frame(Points{{0.05, 0.05, 0.5}});
    CHECK(grid.observation_count()(0, 0) == 1.0F);
    CHECK(grid.observation_count()(1, 1) == 0.0F);
    const std::vector<undergrowth::ObservationBin> h = grid.histogram(slot(grid, 0, 0));
    REQUIRE(h.size() == 1);
    CHECK(h[0].bin == 50);
  }
}

/// Points with weights: x, y, z, weight.
struct WeightedPoints {
  std::vector<Eigen::Vector4d> p;
};
template <>
struct undergrowth::traits::PointSource<WeightedPoints> {
  static std::size_t size(const WeightedPoints& s) { return s.p.size(); }
  static Eigen::Vector3d point(const WeightedPoints& s, std::size_t i) { return s.p[i].head<3>(); }
  static double weight(const WeightedPoints& s, std::size_t i) { return s.p[i].w(); }
};

namespace {

/// The straightforward histograms: per cell a list of entries found by linear search, a removed
/// entry replaced by the last one, summaries recomputed by summing the entries in order.
struct ReferenceHistograms {
  struct Record {
    std::size_t slot;
    std::uint64_t generation;
    std::int32_t bin;
    float weight;
  };
  explicit ReferenceHistograms(std::size_t cells, int horizon)
      : cells_(cells), generation_(cells, 0), horizon_(horizon) {}
  void reset(std::size_t s) {
    cells_[s].clear();
    ++generation_[s];
  }
  void add_frame(const std::vector<Record>& frame) {
    if (horizon_ > 0 && static_cast<int>(ring_.size()) == horizon_) {
      for (const Record& r : ring_.front()) {
        if (generation_[r.slot] == r.generation) remove(r.slot, r.bin, r.weight);
      }
      ring_.erase(ring_.begin());
    }
    std::vector<Record> kept;
    for (Record r : frame) {
      r.generation = generation_[r.slot];
      add(r.slot, r.bin, r.weight);
      kept.push_back(r);
    }
    if (horizon_ > 0) ring_.push_back(kept);
  }
  void add(std::size_t s, std::int32_t bin, float w) {
    for (undergrowth::detail::HistogramEntry& e : cells_[s]) {
      if (e.bin == bin) {
        ++e.count;
        e.weight += static_cast<double>(w);
        return;
      }
    }
    cells_[s].push_back({bin, 1U, static_cast<double>(w)});
  }
  void remove(std::size_t s, std::int32_t bin, float w) {
    std::vector<undergrowth::detail::HistogramEntry>& v = cells_[s];
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i].bin != bin) continue;
      if (--v[i].count == 0U) {
        v[i] = v.back();
        v.pop_back();
      } else {
        v[i].weight -= static_cast<double>(w);
      }
      return;
    }
  }
  std::vector<std::vector<undergrowth::detail::HistogramEntry>> cells_;
  std::vector<std::uint64_t> generation_;
  std::vector<std::vector<Record>> ring_;
  int horizon_;
};

bool same_double(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

TEST_CASE("CellHistograms equal a linear-search oracle bit for bit", "[ground_grid][oracle]") {
  // Dense frames (the per-cell bin index), sparse ones (linear search), few and many points
  // per cell and frame (the update's two forms), outliers far from a cell's other heights
  // (outside the index span), integer and fractional weights (running vs summed totals),
  // scrolling (resets), horizons and thread counts.
  using undergrowth::CellHistograms;
  using undergrowth::RollingWindow;
  for (const int threads : {1, 2}) {
    for (const int horizon : {0, 1, 4}) {
      for (const bool fractional : {false, true}) {
        GroundGridParams p = small_params(12, 9);
        p.threads = threads;
        p.horizon_frames = horizon;
        p.weighting = DataWeighting::kTempered;
        RollingWindow window(p.resolution, p.cols, p.rows, Position2(0.03, -0.07));
        window.move_to({0, 0});
        CellHistograms hist(p, window.size());
        ReferenceHistograms ref(window.size(), horizon);
        undergrowth::detail::Workers workers(threads);
        std::mt19937_64 rng(static_cast<std::uint64_t>(97 + 10 * horizon + threads));
        Position2 centre(0.6, 0.45);
        for (int f = 0; f < 30; ++f) {
          INFO("threads " << threads << " horizon " << horizon << " fractional " << fractional
                          << " frame " << f);
          centre += Position2(uniform(rng, -0.25, 0.25), uniform(rng, -0.2, 0.2));
          for (const std::size_t s : window.center_on(centre)) {
            hist.reset(s);
            ref.reset(s);
          }
          const undergrowth::GridGeometry g = window.geometry();
          // ~28 points per cell (the branching update) or ~3 (the branch-free one, in and
          // out: frames 0-9 and 20-29), and sparse frames between.
          const int n = f % 3 == 0 ? 40 : (f / 10) % 2 == 0 ? 300 : 3000;
          WeightedPoints pts;
          std::vector<ReferenceHistograms::Record> frame;
          for (int i = 0; i < n; ++i) {
            const double x = g.origin.x() + uniform(rng, -0.1, 1.1) * g.cols * g.resolution;
            const double y = g.origin.y() + uniform(rng, -0.1, 1.1) * g.rows * g.resolution;
            double z = 0.3 * std::sin(x) + uniform(rng, 0.0, 0.2);
            if (uniform(rng, 0.0, 1.0) < 0.02) z -= uniform(rng, 5.0, 30.0);  // far outliers
            const double w =
                fractional ? static_cast<float>(uniform(rng, 0.1, 3.0)) : 1.0 + (i % 3);
            pts.p.emplace_back(x, y, z, w);
            if (const auto s = window.slot_at(Position2(x, y))) {
              frame.push_back({*s, 0, static_cast<std::int32_t>(std::floor(z / p.bin_size)),
                               static_cast<float>(w)});
            }
          }
          // The oracle adds in slot order (the grid's counting sort is stable by slot).
          std::stable_sort(frame.begin(), frame.end(),
                           [](const auto& a, const auto& b) { return a.slot < b.slot; });
          REQUIRE(hist.add_frame(pts, window, workers) == frame.size());
          ref.add_frame(frame);
          undergrowth::GlobalRect box;
          (void)hist.update_dirty(window, workers, box);
          for (std::size_t s = 0; s < window.size(); ++s) {
            const auto& want = ref.cells_[s];
            const auto& got = hist.entries(s);
            REQUIRE(got.size() == want.size());
            double sum = 0.0;
            std::int32_t lo = std::numeric_limits<std::int32_t>::max();
            std::int32_t hi = std::numeric_limits<std::int32_t>::min();
            for (std::size_t i = 0; i < want.size(); ++i) {
              REQUIRE(got[i].bin == want[i].bin);
              REQUIRE(got[i].count == want[i].count);
              REQUIRE(same_double(got[i].weight, want[i].weight));
              sum += want[i].weight;
              lo = std::min(lo, want[i].bin);
              hi = std::max(hi, want[i].bin);
            }
            const undergrowth::CellData d = hist.data(s);
            REQUIRE(same_double(d.weight, sum));
            REQUIRE(same_double(d.factor, want.empty() ? 0.0
                                                       : undergrowth::data_weight(
                                                             p.weighting, sum, p.tempering_count)));
            if (!want.empty()) {
              REQUIRE(d.min_bin == lo);
              REQUIRE(d.max_bin == hi);
            } else {
              REQUIRE(hist.min_bins()[s] == std::numeric_limits<std::int32_t>::max());
            }
          }
        }
      }
    }
  }
}

TEST_CASE("Summaries and low bins are current right after add_frame", "[ground_grid]") {
  // add_frame() computes each changed cell's summaries while it updates the cell (not in a
  // second pass in update_dirty()): weight, bin range and the robust low bin must equal those
  // of the entries before update_dirty() runs, which then lists the changed slots.
  using undergrowth::CellHistograms;
  using undergrowth::RollingWindow;
  for (const int threads : {1, 2}) {
    GroundGridParams p = small_params(10, 7);
    p.threads = threads;
    p.horizon_frames = 3;
    p.bound_quantile = 0.1;
    RollingWindow window(p.resolution, p.cols, p.rows, Position2::Zero());
    window.move_to({0, 0});
    CellHistograms hist(p, window.size());
    undergrowth::detail::Workers workers(threads);
    std::mt19937_64 rng(static_cast<std::uint64_t>(41 + threads));
    std::vector<std::vector<undergrowth::detail::HistogramEntry>> before(window.size());
    for (int f = 0; f < 12; ++f) {
      INFO("threads " << threads << " frame " << f);
      Points pts;
      const int n = f % 4 == 3 ? 0 : 400;  // an empty frame: only expiry changes cells
      for (int i = 0; i < n; ++i) {
        const double x = uniform(rng, 0.0, 0.7);  // the cells of columns 0-6
        const double y = uniform(rng, 0.0, 0.7);
        const double z = uniform(rng, 0.0, 0.3) - (uniform(rng, 0.0, 1.0) < 0.05 ? 2.0 : 0.0);
        pts.emplace_back(x, y, z);
      }
      REQUIRE(hist.add_frame(pts, window, workers) == static_cast<std::size_t>(n));
      std::vector<std::uint32_t> changed_want;
      for (std::size_t s = 0; s < window.size(); ++s) {
        const auto& e = hist.entries(s);
        const bool changed =
            e.size() != before[s].size() ||
            !std::equal(e.begin(), e.end(), before[s].begin(), [](const auto& a, const auto& b) {
              return a.bin == b.bin && a.count == b.count;
            });
        if (changed) changed_want.push_back(static_cast<std::uint32_t>(s));
        before[s].assign(e.begin(), e.end());
        double sum = 0.0;
        std::vector<undergrowth::detail::BinCount> bins;
        for (const auto& entry : e) {
          sum += entry.weight;
          bins.push_back({entry.bin, entry.count});
        }
        const undergrowth::CellData d = hist.data(s);  // before update_dirty()
        REQUIRE(same_double(d.weight, sum));
        REQUIRE(hist.low_bins()[s] == undergrowth::detail::cell_low_bin(bins.data(),
                                                                        bins.data() + bins.size(),
                                                                        p.bound_quantile));
        if (!e.empty()) {
          REQUIRE(d.min_bin == std::min_element(bins.begin(), bins.end(), [](auto a, auto b) {
                                 return a.bin < b.bin;
                               })->bin);
        }
      }
      undergrowth::GlobalRect box;
      std::vector<std::uint32_t> listed = hist.update_dirty(window, workers, box);
      std::sort(listed.begin(), listed.end());
      // Every slot whose entries changed is listed (a listed slot may have had points added
      // and expired that cancel out).
      CHECK(std::includes(listed.begin(), listed.end(), changed_want.begin(), changed_want.end()));
      CHECK(listed.size() <= 49U);  // only the 7 x 7 cells that get points
    }
  }
}
