// SPDX-License-Identifier: BSD-3-Clause
// Micro-benchmarks of the sampler's kernels: the cross-entropy term of Eq. (3) (fast shift
// tables against HeightModel::cross_entropy), histogram insertion (GroundGrid::add_frame), grid
// scrolling (GroundGrid::center_on), one Metropolis-within-Gibbs sweep of the fast path and of
// the straightforward reference (apps/bench_support/reference_sampler.hpp), and the grid's memory
// per cell (a counter) at several sizes.

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <benchmark/benchmark.h>

#include "bench_support/reference_sampler.hpp"
#include "bench_support/synthetic_terrain.hpp"
#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground/cell_histograms.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace {

using undergrowth::CellHistograms;
using undergrowth::GlobalRect;
using undergrowth::GroundGrid;
using undergrowth::GroundGridParams;
using undergrowth::HeightModel;
using undergrowth::Position2;
using undergrowth::RollingWindow;
using undergrowth::bench::SyntheticTerrain;
using Points = std::vector<Eigen::Vector3d>;

HeightModel<> bench_model() {
  const SyntheticTerrain terrain;
  std::mt19937_64 rng(1);
  return terrain.model(100000, rng);
}

/// A histogram of `n` distinct bins around 0.3 m, as a cell would hold.
std::vector<undergrowth::detail::HistogramEntry> bench_histogram(int n) {
  std::vector<undergrowth::detail::HistogramEntry> e;
  for (int i = 0; i < n; ++i) e.push_back({25 + 2 * i, 1U, 1.0 + 0.1 * i});
  return e;
}

void BM_CrossEntropyFast(benchmark::State& state) {
  const HeightModel<> model = bench_model();
  undergrowth::detail::ShiftTables tables;
  tables.assign(model);
  const auto e = bench_histogram(static_cast<int>(state.range(0)));
  const std::int64_t kmin = e.front().bin;
  const std::int64_t kmax = e.back().bin;
  double h = 0.21;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tables.cross_sum(e.data(), e.size(), h, kmin, kmax));
    h += 1e-4;
    if (h > 0.4) h = 0.21;
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_CrossEntropyFast)->Arg(4)->Arg(16)->Arg(64);

void BM_CrossEntropyModel(benchmark::State& state) {
  const HeightModel<> model = bench_model();
  const auto e = bench_histogram(static_cast<int>(state.range(0)));
  std::vector<double> z;
  std::vector<double> w;
  for (const auto& x : e) {  // dense over the span, as the reference keeps it
    while (static_cast<int>(z.size()) < x.bin - e.front().bin) {
      z.push_back((e.front().bin + static_cast<int>(z.size()) + 0.5) * 0.01);
      w.push_back(0.0);
    }
    z.push_back((x.bin + 0.5) * 0.01);
    w.push_back(x.weight);
  }
  double h = 0.21;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.cross_entropy(z, w, h));
    h += 1e-4;
    if (h > 0.4) h = 0.21;
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_CrossEntropyModel)->Arg(4)->Arg(16)->Arg(64);

/// add_frame of a frame of range(1) points (30k or 1M) on 100 x 100 cells (horizon range(0):
/// includes the expiry of the oldest frame once the ring is full). 12 distinct frames in turn,
/// more than the horizon holds, so entries are created and emptied as with fresh data.
void BM_HistogramInsertion(benchmark::State& state) {
  const SyntheticTerrain terrain;
  GroundGridParams p;
  p.horizon_frames = static_cast<int>(state.range(0));
  const auto points = static_cast<std::size_t>(state.range(1));
  GroundGrid<> grid(p);
  std::mt19937_64 rng(2);
  std::vector<Points> frames;
  for (int i = 0; i < 12; ++i) frames.push_back(terrain.frame(grid.geometry(), points, rng));
  // Steady state: the ring full and every buffer grown before timing (the first frames
  // allocate the ring's frames and the cells' entries).
  std::size_t f = 0;
  for (int i = 0; i < 2 * static_cast<int>(frames.size()); ++i) {
    grid.add_frame(frames[f++ % frames.size()]);
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(grid.add_frame(frames[f++ % frames.size()]));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(points));
}
BENCHMARK(BM_HistogramInsertion)
    ->Args({0, 30000})
    ->Args({10, 30000})
    ->Args({10, 1000000})
    ->Unit(benchmark::kMillisecond);

/// CellHistograms::add_frame alone, on BM_HistogramInsertion's frames (its bounds and states
/// refresh left out: the difference between the two is that refresh).
void BM_CellHistogramsAddFrame(benchmark::State& state) {
  const SyntheticTerrain terrain;
  GroundGridParams p;
  p.horizon_frames = static_cast<int>(state.range(0));
  const auto points = static_cast<std::size_t>(state.range(1));
  RollingWindow window(p.resolution, p.cols, p.rows);
  window.move_to({0, 0});  // where GroundGrid's window starts
  CellHistograms hist(p, window.size());
  undergrowth::detail::Workers workers(p.threads);
  std::mt19937_64 rng(2);
  std::vector<Points> frames;
  for (int i = 0; i < 12; ++i) frames.push_back(terrain.frame(window.geometry(), points, rng));
  GlobalRect changed;
  std::size_t f = 0;
  const auto add = [&] {
    const std::size_t binned = hist.add_frame(frames[f++ % frames.size()], window, workers);
    (void)hist.update_dirty(window, workers, changed);
    return binned;
  };
  for (int i = 0; i < 2 * static_cast<int>(frames.size()); ++i) add();  // steady state
  for (auto _ : state) benchmark::DoNotOptimize(add());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(points));
}
BENCHMARK(BM_CellHistogramsAddFrame)
    ->Args({10, 30000})
    ->Args({10, 1000000})
    ->Unit(benchmark::kMillisecond);

/// center_on moving the window by one column and back (each move resets a column of cells).
void BM_GridScroll(benchmark::State& state) {
  GroundGridParams p;
  p.cols = static_cast<int>(state.range(0));
  p.rows = p.cols;
  GroundGrid<> grid(p);
  const double res = p.resolution;
  int step = 0;
  for (auto _ : state) {
    // The centre of cell (cols / 2 + step % 2, rows / 2), integer division meant.
    const int col = p.cols / 2 + step++ % 2;
    const int row = p.rows / 2;
    grid.center_on(Position2((col + 0.5) * res, (row + 0.5) * res));
  }
}
BENCHMARK(BM_GridScroll)->Arg(100)->Arg(400)->Arg(1000)->Unit(benchmark::kMicrosecond);

/// One sweep over 100 x 100 observed cells (10 frames of 30k points), 1 or 2 threads.
void BM_Sweep(benchmark::State& state) {
  const SyntheticTerrain terrain;
  const HeightModel<> model = bench_model();
  GroundGridParams p;
  p.sweeps_per_update = 1;
  p.threads = static_cast<int>(state.range(0));
  GroundGrid<> grid(p);
  std::mt19937_64 rng(3);
  for (int i = 0; i < 10; ++i) grid.add_frame(terrain.frame(grid.geometry(), 30000, rng));
  grid.initialise_new_cells(model);
  for (auto _ : state) benchmark::DoNotOptimize(grid.resample(model));
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(BM_Sweep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

/// One sweep of the reference sampler on the BM_Sweep scene (1 thread): the ratio of the two
/// is the fast path's speed-up per sweep.
void BM_ReferenceSweep(benchmark::State& state) {
  const SyntheticTerrain terrain;
  const HeightModel<> model = bench_model();
  GroundGridParams p;
  GroundGrid<> shape(p);
  undergrowth::bench::ReferenceSampler<HeightModel<>> ref(p, shape.geometry());
  std::mt19937_64 rng(3);
  for (int i = 0; i < 10; ++i) ref.add(terrain.frame(shape.geometry(), 30000, rng));
  ref.initialise_midpoints();
  std::mt19937_64 sweep_rng(1);
  for (auto _ : state) ref.sweep(model, sweep_rng);
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(BM_ReferenceSweep)->Unit(benchmark::kMillisecond);

/// Memory of an N x N grid holding 10 frames (horizon 10) of 3 points per cell, every cell
/// observed: counter bytes_per_cell (GroundGrid::memory_bytes(), capacities included). The timed
/// part is one update (add_frame + resample).
void BM_MemoryPerCell(benchmark::State& state) {
  const SyntheticTerrain terrain;
  const HeightModel<> model = bench_model();
  GroundGridParams p;
  p.cols = static_cast<int>(state.range(0));
  p.rows = p.cols;
  p.horizon_frames = 10;
  GroundGrid<> grid(p);
  grid.center_on(Position2(0.5 * p.cols * p.resolution, 0.5 * p.rows * p.resolution));
  std::mt19937_64 rng(4);
  const std::size_t points =
      3 * static_cast<std::size_t>(p.cols) * static_cast<std::size_t>(p.rows);
  std::vector<Points> frames;
  for (int i = 0; i < 3; ++i) frames.push_back(terrain.frame(grid.geometry(), points, rng));
  for (int i = 0; i < 10; ++i) grid.add_frame(frames[static_cast<std::size_t>(i) % frames.size()]);
  grid.initialise_new_cells(model);
  std::size_t f = 0;
  for (auto _ : state) {
    grid.add_frame(frames[f++ % frames.size()]);
    benchmark::DoNotOptimize(grid.resample(model));
  }
  state.counters["bytes_per_cell"] =
      static_cast<double>(grid.memory_bytes()) / static_cast<double>(grid.window().size());
}
BENCHMARK(BM_MemoryPerCell)->Arg(100)->Arg(400)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
