// SPDX-License-Identifier: BSD-3-Clause
#include "bench_support/bench_suite.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "bench_support/reference_sampler.hpp"
#include "bench_support/scene_runner.hpp"
#include "bench_support/synthetic_terrain.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth::bench {
namespace {

using Clock = std::chrono::steady_clock;
using Points = std::vector<Eigen::Vector3d>;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Process CPU time since `c0` [ms] (all threads).
double cpu_ms_since(std::clock_t c0) {
  return 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
}

/// Mean of the last `k` values (steady state).
double tail_mean(const std::vector<double>& v, std::size_t k) {
  k = std::min(k, v.size());
  if (k == 0) return std::nan("");
  double s = 0.0;
  for (std::size_t i = v.size() - k; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(k);
}

/// Median of v[from..].
double median_from(const std::vector<double>& v, std::size_t from) {
  return median(std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(from), v.end()));
}

bool same_bits(const Grid<float>& a, const Grid<float>& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

/// Fills the steady-state medians of a row from `rr`, from update `from` on.
void fill_row(ScalingRow& row, const RunResult& rr, std::size_t from) {
  row.hist = median_from(rr.hist, from);
  row.cpu_hist = median_from(rr.cpu_hist, from);
  row.init = median_from(rr.init, from);
  row.resample = median_from(rr.resample, from);
  row.total = median_from(rr.total, from);
  row.bytes_per_cell = rr.bytes_per_cell;
}

/// Runs `row` at 1 and 2 threads (the 2-thread row compared with the 1-thread map).
void thread_pair(const SceneRunner& runner,
                 const Scene& scene,
                 GroundGridParams p,
                 int updates,
                 const std::function<std::size_t(const RunResult&)>& steady_from,
                 ScalingRow row,
                 BenchReport& report,
                 std::vector<ScalingRow>& rows) {
  RunResult one;
  double one_total = 0.0;
  for (const int threads : {1, 2}) {
    p.threads = threads;
    row.threads = threads;
    const RunResult rr = runner.run(scene, p, updates, report.options.seed);
    fill_row(row, rr, steady_from(rr));
    if (threads == 1) {
      one = rr;
      one_total = row.total;
    } else {
      row.speedup = one_total / row.total;
      row.identical = same_bits(one.height, rr.height);
      if (!row.identical) ++report.mismatches;
    }
    rows.push_back(row);
  }
}

}  // namespace

BenchReport run_bench(const BenchOptions& opt,
                      const std::function<void(const BenchReport&, BenchSection)>& on_section) {
  const Clock::time_point start = Clock::now();
  BenchReport report;
  report.options = opt;
  const auto done = [&](BenchSection s) {
    report.seconds = ms_since(start) / 1000.0;
    if (on_section) on_section(report, s);
  };
  const SyntheticTerrain terrain;
  std::mt19937_64 model_rng(opt.seed);
  const HeightModel<> model = terrain.model(200000, model_rng);
  (void)model.log_table();
  const SceneRunner runner(terrain, model);

  // ---- Table 2: the paper's configuration ------------------------------------------------
  const int updates = opt.quick ? 30 : 150;
  Scene paper;
  paper.learn_model = true;
  GroundGridParams gp;
  gp.horizon_frames = 10;
  const RunResult r = runner.run(paper, gp, updates, opt.seed);
  PaperTable& t = report.paper;
  t.params = gp;
  t.stages = {median(r.model),    median(r.hist),         median(r.init),      median(r.resample),
              median(r.other),    median(r.total),        median(r.cpu_model), median(r.cpu_hist),
              median(r.cpu_init), median(r.cpu_resample), median(r.cpu_total)};
  GroundGridParams conv = gp;
  conv.sweeps_per_update = 40;
  const RunResult c = runner.run(paper, conv, updates, opt.seed);
  t.steady_updates = static_cast<std::size_t>(updates / 2);
  t.rmse = tail_mean(r.rmse, t.steady_updates);
  t.rmse_converged = tail_mean(c.rmse, t.steady_updates);
  t.total_converged = median(c.total);
  t.bytes_per_cell = r.bytes_per_cell;
  done(BenchSection::kPaper);

  // ---- Data-term weightings ------------------------------------------------------------------
  // The default (the Table 2 run above), the paper's data term and the full likelihood, in the
  // same build: the default's update time over the paper form's is issue 11's cost limit.
  GroundGridParams paper_form = gp;
  paper_form.use_paper_data_term();
  GroundGridParams count_weighted = gp;
  count_weighted.weighting = DataWeighting::kCountWeighted;
  count_weighted.canopy_rise = 0.0;
  const std::pair<const char*, const GroundGridParams*> rows[] = {
      {"paper form", &paper_form}, {"default", &gp}, {"count weighted", &count_weighted}};
  for (const auto& [name, p] : rows) {
    const RunResult rw = p == &gp ? r : runner.run(paper, *p, updates, opt.seed);
    report.weighting.push_back({name, p->weighting, tail_mean(rw.me, t.steady_updates),
                                tail_mean(rw.rmse, t.steady_updates), median(rw.total)});
  }
  done(BenchSection::kWeighting);

  // ---- Reference vs fast, per sweep (the kernels alone, 1 thread) ------------------------
  for (const int frames : {1, 10}) {
    GroundGridParams p;
    p.sweeps_per_update = 10;
    GroundGrid<> grid(p);
    ReferenceSampler<HeightModel<>> ref(p, grid.geometry());
    std::mt19937_64 rng(opt.seed + 7);
    for (int f = 0; f < frames; ++f) {
      const Points pts = terrain.frame(grid.geometry(), 30000, rng);
      grid.add_frame(pts);
      ref.add(pts);
    }
    grid.initialise_new_cells(model);
    ref.initialise_midpoints();
    double bins = 0.0;
    for (std::size_t s = 0; s < grid.window().size(); ++s) {
      bins += static_cast<double>(grid.histogram(s).size());
    }
    const int ref_sweeps = opt.quick ? 2 : 5;
    const auto time_reference = [&](bool full_kl, std::vector<double>& wall,
                                    std::vector<double>& cpu) {
      ref.set_full_kl(full_kl);
      std::mt19937_64 ref_rng(1);
      for (int k = 0; k < ref_sweeps; ++k) {
        const Clock::time_point t0 = Clock::now();
        const std::clock_t c0 = std::clock();
        ref.sweep(model, ref_rng);
        wall.push_back(ms_since(t0));
        cpu.push_back(cpu_ms_since(c0));
      }
    };
    std::vector<double> t_ref, c_ref, t_ce, c_ce, t_fast, c_fast;
    time_reference(true, t_ref, c_ref);
    time_reference(false, t_ce, c_ce);
    for (int k = 0; k < (opt.quick ? 3 : 10); ++k) {
      const Clock::time_point t0 = Clock::now();
      const std::clock_t c0 = std::clock();
      grid.resample(model);
      t_fast.push_back(ms_since(t0) / p.sweeps_per_update);
      c_fast.push_back(cpu_ms_since(c0) / p.sweeps_per_update);
    }
    report.sweeps.push_back({frames, bins / static_cast<double>(grid.window().size()),
                             median(t_ref), median(t_ce), median(t_fast),
                             median(c_ref) / median(c_fast)});
  }
  done(BenchSection::kSweeps);

  // ---- Scaling: cells x threads ----------------------------------------------------------
  struct Size {
    int cells;
    std::size_t points;
    int warmup;  ///< Updates excluded (the first ones initialise most cells by brute force).
    int updates;
  };
  const Size sizes[] = {{100, 30000, 3, opt.quick ? 5 : 30},
                        {200, 120000, 3, opt.quick ? 3 : 15},
                        {400, 480000, 3, opt.quick ? 2 : 8},
                        {1000, 1000000, opt.quick ? 1 : 3, opt.quick ? 1 : 3}};
  for (const Size& sz : sizes) {
    Scene scene;
    scene.cells = sz.cells;
    scene.points = sz.points;
    scene.drive = false;
    GroundGridParams p;
    p.horizon_frames = 10;
    ScalingRow row;
    row.cells = sz.cells;
    row.points = sz.points;
    row.horizon = p.horizon_frames;
    const auto from = static_cast<std::size_t>(sz.warmup);
    thread_pair(
        runner, scene, p, sz.warmup + sz.updates, [from](const RunResult&) { return from; }, row,
        report, report.cells);
  }
  done(BenchSection::kCells);

  // ---- Large maps: a 100 m x 100 m window while driving -----------------------------------
  for (const int horizon : {10, 0}) {
    Scene scene;
    scene.cells = 1000;
    scene.footprint_width = 10.0;
    const int warmup = 10;
    const int n = opt.quick ? 20 : 150;  // 3 m or 22.5 m of driving after the warm-up
    GroundGridParams p;
    p.horizon_frames = horizon;
    ScalingRow row;
    row.cells = scene.cells;
    row.points = scene.points;
    row.horizon = horizon;
    // With horizon 0 every observed cell stays sampled: the cost grows with the driven
    // distance, so the last quarter of the updates is reported (the largest area).
    thread_pair(
        runner, scene, p, warmup + n,
        [&](const RunResult& rr) {
          return horizon == 0 ? rr.total.size() - rr.total.size() / 4
                              : static_cast<std::size_t>(warmup);
        },
        row, report, report.large_map);
  }
  done(BenchSection::kLargeMap);

  // ---- Scaling: points per frame ---------------------------------------------------------
  for (const std::size_t points : {std::size_t{10000}, std::size_t{30000}, std::size_t{100000},
                                   std::size_t{300000}, std::size_t{1000000}}) {
    Scene scene;
    scene.points = points;
    scene.drive = false;
    GroundGridParams p;
    p.horizon_frames = 10;
    ScalingRow row;
    row.cells = scene.cells;
    row.points = points;
    row.horizon = p.horizon_frames;
    // Steady state: medians over the updates after the horizon has filled, where every frame
    // also expires the oldest one (3 of them with --quick), from the second such update on: the
    // first expiry allocates the ring's one spare frame (a one-off, page faults included).
    const auto from = static_cast<std::size_t>(p.horizon_frames) + 1;
    const int n = p.horizon_frames + 1 + (opt.quick ? 3 : (points >= 300000 ? 5 : 10));
    thread_pair(
        runner, scene, p, n, [from](const RunResult&) { return from; }, row, report, report.points);
  }
  done(BenchSection::kPoints);

  // ---- Anytime: RMSE against the per-update budget ---------------------------------------
  for (const double budget : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0}) {
    GroundGridParams p = gp;
    p.budget_ms = budget;
    const RunResult rr = runner.run(paper, p, opt.quick ? 20 : 80, opt.seed);
    report.anytime.push_back(
        {budget, rr.sweeps_per_update, median(rr.total), tail_mean(rr.rmse, rr.rmse.size() / 2)});
  }
  done(BenchSection::kAnytime);
  return report;
}

}  // namespace undergrowth::bench
