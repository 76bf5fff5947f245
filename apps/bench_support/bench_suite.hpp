// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The measurements behind `undergrowth bench`: per-stage timing beside the paper's Table 2 (the
/// estimator's own stage loop, UpdateResult), data-term weightings, the reference-vs-fast sweep,
/// scaling with cells, points and threads, a large driving map, the anytime curve and the memory
/// per cell. Scenes are synthetic (synthetic_terrain.hpp), so RMSE is against the exact truth.
/// Times are medians [ms] of wall-clock time, and of process CPU time where named cpu.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "undergrowth/ground_grid_params.hpp"

namespace undergrowth::bench {

struct BenchOptions {
  bool quick = false;  ///< Few updates per configuration (CI smoke run).
  std::uint64_t seed = 1;
};

/// Medians of one run's stages [ms].
struct StageMedians {
  double model = 0.0, hist = 0.0, init = 0.0, resample = 0.0, other = 0.0, total = 0.0;
  double cpu_model = 0.0, cpu_hist = 0.0, cpu_init = 0.0, cpu_resample = 0.0, cpu_total = 0.0;
};

/// Table 2 analogue: 100 x 100 cells at 0.1 m, 30k points/frame, driving, learning the model.
struct PaperTable {
  GroundGridParams params;
  StageMedians stages;
  std::size_t steady_updates = 0;  ///< The last updates the RMSE figures average.
  double rmse = 0.0;               ///< Steady-state RMSE with the default sweeps [m].
  double rmse_converged = 0.0;     ///< With 40 sweeps per update [m].
  double total_converged = 0.0;    ///< Median update with 40 sweeps [ms].
  double bytes_per_cell = 0.0;
};

struct WeightingRow {
  std::string name;  ///< "paper form", "default", "count weighted".
  DataWeighting weighting = DataWeighting::kNormalised;
  double me = 0.0, rmse = 0.0;  ///< Steady state [m].
  double update_ms = 0.0;
};

/// One sweep of the reference sampler against the fast path (1 thread).
struct SweepRow {
  int frames = 0;  ///< Frames of 30k points in the histograms.
  double bins_per_cell = 0.0;
  double reference_ms = 0.0, reference_ce_ms = 0.0, fast_ms = 0.0;
  double cpu_ratio = 0.0;  ///< reference / fast, process CPU time.
};

/// One configuration at 1 or 2 threads; steady-state medians [ms].
struct ScalingRow {
  int cells = 0;  ///< Window side.
  std::size_t points = 0;
  int threads = 1;
  int horizon = 0;  ///< horizon_frames (large map).
  double hist = 0.0, init = 0.0, resample = 0.0, total = 0.0;
  double cpu_hist = 0.0;  ///< Histogram stage, process CPU time [ms].
  double bytes_per_cell = 0.0;
  double speedup = 0.0;    ///< 1-thread total / this total (threads > 1).
  bool identical = false;  ///< Map bit-identical to the 1-thread run's (threads > 1).
};

struct AnytimeRow {
  double budget_ms = 0.0, sweeps_per_update = 0.0, update_ms = 0.0, rmse = 0.0;
};

/// Everything `bench` measured; sections fill in the order below.
struct BenchReport {
  BenchOptions options;
  PaperTable paper;
  std::vector<WeightingRow> weighting;
  std::vector<SweepRow> sweeps;
  std::vector<ScalingRow> cells;      ///< Static window, every cell observed, horizon 10.
  std::vector<ScalingRow> large_map;  ///< 1000^2 cells driving, horizon 10 and 0 (keep all).
  /// 100^2 cells, 10k-1M points per frame, horizon 10; medians over the updates after the
  /// horizon filled (each adds a frame and expires one).
  std::vector<ScalingRow> points;
  std::vector<AnytimeRow> anytime;
  double seconds = 0.0;
  std::size_t mismatches = 0;  ///< Maps that differ between 1 and 2 threads (must be 0).
};

enum class BenchSection { kPaper, kWeighting, kSweeps, kCells, kLargeMap, kPoints, kAnytime };

/// Runs every section; `on_section` (if set) is called after each with the report so far. A map
/// that differs between 1 and 2 threads is counted in mismatches (GroundGrid's contract says 0).
BenchReport run_bench(const BenchOptions& options,
                      const std::function<void(const BenchReport&, BenchSection)>& on_section = {});

}  // namespace undergrowth::bench
