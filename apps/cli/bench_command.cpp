// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth bench [--quick] [--seed N]`: per-stage timing of the ground-height update beside
// the paper's Table 2, scaling with cells, points and threads, the anytime curve (RMSE against
// the per-update budget), the reference-vs-fast sweep ratio and the memory per cell. Scenes are
// synthetic (tests/support/synthetic_terrain.hpp): a smooth ground under canopy noise of a known
// distribution, which is also the height model, so RMSE is against the exact truth.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <fmt/core.h>

#include "../../tests/support/reference_sampler.hpp"
#include "../../tests/support/synthetic_terrain.hpp"
#include "commands.hpp"
#include "seed_flag.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_contact_model_builder.hpp"

namespace undergrowth::cli {
namespace {

using Clock = std::chrono::steady_clock;
using Points = std::vector<Eigen::Vector3d>;
using testing::SyntheticTerrain;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Process CPU time since `c0` [ms] (all threads; equals the work for 1-thread runs and is less
/// affected than wall time when other processes share the cores).
double cpu_ms_since(std::clock_t c0) {
  return 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
}

/// The 1-minute load average (Linux), or NaN.
double load_average() {
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  if (f == nullptr) return std::nan("");
  double load = std::nan("");
  if (std::fscanf(f, "%lf", &load) != 1) load = std::nan("");
  std::fclose(f);
  return load;
}

using undergrowth::median;

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x;
  return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}

struct BenchOptions {
  bool quick = false;
  std::uint64_t seed = 1;
};

/// How the frames are made.
struct Scene {
  int cells = 100;             ///< Window side [cells].
  double resolution = 0.1;     ///< [m]
  std::size_t points = 30000;  ///< Points per frame.
  /// true: the vehicle drives along +x at `speed` and a stereo-like sensor sees [2, 9] m ahead
  /// (density falling as 1 / distance); the window is centred 4 m ahead and scrolls. false: a
  /// static window observed uniformly (every cell gets data: the full-grid worst case).
  bool drive = true;
  double speed = 1.5;     ///< [m/s]
  double rate_hz = 10.0;  ///< Frame rate.
  /// Width of the sensor's footprint across the track [m]; 0: the window's width.
  double footprint_width = 0.0;
  /// Learn the height model from wheel contacts while driving, as OnlineGroundEstimator does
  /// (WheelContactModelBuilder with example_vehicle(), warm-started from the scene's model; the
  /// grid samples with the learned model, so the model changes every update). drive only.
  bool learn_model = false;
};

/// Timings of one run [ms per update] and its accuracy.
struct RunResult {
  std::vector<double> model, hist, init, resample, other, total;
  std::vector<double> cpu_model;
  std::vector<double> cpu_hist, cpu_init, cpu_resample, cpu_total;  ///< CPU time [ms]
  std::vector<double> rmse;  ///< Per update, over cells with observations and an estimate [m].
  std::vector<double> me;    ///< Mean error (bias) over the same cells [m].
  double sweeps_per_update = 0.0;
  double bytes_per_cell = 0.0;
  Grid<float> height;  ///< Final map.
};

class SceneRunner {
 public:
  SceneRunner(const SyntheticTerrain& terrain, const HeightModel<>& model)
      : terrain_(terrain), model_(model) {}

  /// Runs `updates` updates of `scene` with grid params `gp`; frames come from `seed`, so two
  /// runs with the same scene and seed see the same points.
  RunResult run(const Scene& scene, GroundGridParams gp, int updates, std::uint64_t seed) const {
    gp.cols = scene.cells;
    gp.rows = scene.cells;
    gp.resolution = scene.resolution;
    GroundGrid<> grid(gp);
    std::mt19937_64 rng(seed);
    RunResult out;
    const double half = 0.5 * scene.cells * scene.resolution;
    std::size_t sweeps = 0;
    HeightModel<> learned = model_;
    (void)learned.log_table();
    WheelContactModelBuilder<HeightModel<>> builder(example_vehicle(), ModelBuilderParams{});
    const HeightModel<>& grid_model = scene.learn_model ? learned : model_;
    for (int u = 0; u < updates; ++u) {
      const double xv = scene.drive ? scene.speed * u / scene.rate_hz : 0.0;
      const Position2 centre(scene.drive ? xv + 4.0 : half, scene.drive ? 0.0 : half);
      const double half_width = scene.footprint_width > 0.0 ? 0.5 * scene.footprint_width : half;
      const Points pts = scene.drive ? stereo_frame(xv, half_width, scene.points, rng)
                                     : uniform_frame(centre, half, scene.points, rng);
      const Clock::time_point t0 = Clock::now();
      const std::clock_t c0 = std::clock();
      if (scene.learn_model && scene.drive) {
        // Base (rear axle) on the plane through the ground under the four wheels, heading +x.
        const VehicleGeometry& vehicle = builder.vehicle();
        double z_mean = 0.0;
        double sxz = 0.0, syz = 0.0, sxx = 0.0, syy = 0.0, x_mean = 0.0, y_mean = 0.0;
        for (const Eigen::Vector2d& w : vehicle.wheels) {
          x_mean += w.x() / static_cast<double>(vehicle.wheels.size());
          y_mean += w.y() / static_cast<double>(vehicle.wheels.size());
        }
        for (const Eigen::Vector2d& w : vehicle.wheels) {
          const double z = terrain_.ground(xv + w.x(), w.y());
          z_mean += z / static_cast<double>(vehicle.wheels.size());
          sxz += (w.x() - x_mean) * z;
          syz += (w.y() - y_mean) * z;
          sxx += (w.x() - x_mean) * (w.x() - x_mean);
          syy += (w.y() - y_mean) * (w.y() - y_mean);
        }
        const double gx = sxz / sxx;  // least-squares slopes (the wheels form a rectangle)
        const double gy = syz / syy;
        Pose3 T_world_base = Pose3::Identity();
        T_world_base.linear() =
            Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(),
                                               Eigen::Vector3d(-gx, -gy, 1.0).normalized())
                .toRotationMatrix();
        T_world_base.translation() = Eigen::Vector3d(xv, 0.0, z_mean - gx * x_mean - gy * y_mean);
        builder.track(pts, T_world_base);
        builder.update(T_world_base, u / scene.rate_hz, learned);
        (void)learned.log_table();  // the table rebuild belongs to model construction
        out.model.push_back(ms_since(t0));
        out.cpu_model.push_back(cpu_ms_since(c0));
      }
      const Clock::time_point t_scroll0 = Clock::now();
      grid.center_on(centre);
      const double t_scroll = ms_since(t_scroll0);
      Clock::time_point t = Clock::now();
      std::clock_t c = std::clock();
      grid.add_frame(pts);
      out.hist.push_back(ms_since(t));
      out.cpu_hist.push_back(cpu_ms_since(c));
      t = Clock::now();
      c = std::clock();
      grid.initialise_new_cells(grid_model);
      out.init.push_back(ms_since(t));
      out.cpu_init.push_back(cpu_ms_since(c));
      t = Clock::now();
      c = std::clock();
      sweeps += grid.resample(grid_model);
      out.resample.push_back(ms_since(t));
      out.cpu_resample.push_back(cpu_ms_since(c));
      t = Clock::now();
      const Grid<float> h = grid.height();
      const Grid<float> sd = grid.height_std();
      out.other.push_back(t_scroll + ms_since(t));
      out.total.push_back(ms_since(t0));
      out.cpu_total.push_back(cpu_ms_since(c0));
      const std::pair<double, double> err = errors(grid, h);
      out.me.push_back(err.first);
      out.rmse.push_back(err.second);
      (void)sd;
      if (u + 1 == updates) out.height = h;
    }
    out.sweeps_per_update = static_cast<double>(sweeps) / updates;
    out.bytes_per_cell =
        static_cast<double>(grid.memory_bytes()) / static_cast<double>(grid.window().size());
    return out;
  }

 private:
  /// Points [2, 9] m ahead of the vehicle at x = xv, |y| <= half_width [m].
  Points stereo_frame(double xv, double half_width, std::size_t n, std::mt19937_64& rng) const {
    Points pts(n);
    constexpr double kNear = 2.0;
    constexpr double kFar = 9.0;
    for (Eigen::Vector3d& p : pts) {
      const double d = kNear * std::pow(kFar / kNear, SyntheticTerrain::uniform(rng));
      const double x = xv + d;
      const double y = -half_width + 2.0 * half_width * SyntheticTerrain::uniform(rng);
      p = Eigen::Vector3d(x, y, terrain_.ground(x, y) + terrain_.draw_offset(rng));
    }
    return pts;
  }
  Points uniform_frame(const Position2& c, double half, std::size_t n, std::mt19937_64& rng) const {
    Points pts(n);
    for (Eigen::Vector3d& p : pts) {
      const double x = c.x() - half + 2.0 * half * SyntheticTerrain::uniform(rng);
      const double y = c.y() - half + 2.0 * half * SyntheticTerrain::uniform(rng);
      p = Eigen::Vector3d(x, y, terrain_.ground(x, y) + terrain_.draw_offset(rng));
    }
    return pts;
  }
  /// (mean error, RMSE) [m] over the cells with observations and an estimate.
  std::pair<double, double> errors(const GroundGrid<>& grid, const Grid<float>& h) const {
    const Grid<float> count = grid.observation_count();
    double se = 0.0;
    double sum = 0.0;
    std::size_t n = 0;
    for (int r = 0; r < h.rows(); ++r) {
      for (int c = 0; c < h.cols(); ++c) {
        if (!(count(r, c) > 0.0F) || !std::isfinite(h(r, c))) continue;
        const Position2 p = h.geometry.cell_center({c, r});
        const double e = static_cast<double>(h(r, c)) - terrain_.ground(p.x(), p.y());
        se += e * e;
        sum += e;
        ++n;
      }
    }
    if (n == 0) return {std::nan(""), std::nan("")};
    return {sum / static_cast<double>(n), std::sqrt(se / static_cast<double>(n))};
  }

  const SyntheticTerrain& terrain_;
  const HeightModel<>& model_;
};

/// Mean of the last `k` values (steady state).
double tail_mean(const std::vector<double>& v, std::size_t k) {
  k = std::min(k, v.size());
  std::vector<double> t(v.end() - static_cast<std::ptrdiff_t>(k), v.end());
  return mean(t);
}

bool same_bits(const Grid<float>& a, const Grid<float>& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

void print_header(const char* title) {
  fmt::print("\n== {} ==\n", title);
}

void run_bench(const BenchOptions& opt) {
  const Clock::time_point start = Clock::now();
  // Maps must be bit-identical for any thread count (a contract of GroundGrid): the bench fails
  // when one is not.
  std::size_t mismatches = 0;
  const auto identical = [&mismatches](const Grid<float>& a, const Grid<float>& b) {
    if (same_bits(a, b)) return std::string("yes");
    ++mismatches;
    return std::string("NO");
  };
  const SyntheticTerrain terrain;
  std::mt19937_64 model_rng(opt.seed);
  const HeightModel<> model = terrain.model(200000, model_rng);
  const SceneRunner runner(terrain, model);
  const GroundGridParams defaults;
  fmt::print("undergrowth bench{}: synthetic field (canopy noise = the height model), seed {}\n",
             opt.quick ? " --quick" : "", opt.seed);
  fmt::print(
      "hardware threads: {}; load average at start {:.1f}; timings are medians [ms] of "
      "wall-clock time (and of process CPU time where marked cpu)\n",
      std::thread::hardware_concurrency(), load_average());

  // ---- Table 2: the paper's configuration ------------------------------------------------
  const int updates = opt.quick ? 30 : 150;
  Scene paper;
  paper.learn_model = true;
  GroundGridParams gp;
  gp.horizon_frames = 10;
  const RunResult r = runner.run(paper, gp, updates, opt.seed);
  print_header("Table 2 analogue: 100 x 100 cells at 0.1 m, 30k points/frame, driving at 1.5 m/s");
  fmt::print("params: sweeps_per_update {}, horizon_frames {}, threads {}, weighting normalised\n",
             gp.sweeps_per_update, gp.horizon_frames, gp.threads);
  fmt::print("{:<28}{:>12}{:>12}{:>12}\n", "stage", "wall [ms]", "cpu [ms]", "paper [ms]");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "model construction", median(r.model),
             median(r.cpu_model), "37.4");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "histogram construction", median(r.hist),
             median(r.cpu_hist), "16.2");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "new sample initialisation", median(r.init),
             median(r.cpu_init), "9.8");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "resampling", median(r.resample),
             median(r.cpu_resample), "86.7");
  fmt::print("{:<28}{:>12.2f}{:>12}{:>12}\n", "other (scroll, map output)", median(r.other), "",
             "76.8");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "total", median(r.total), median(r.cpu_total),
             "226.9");
  fmt::print(
      "(model construction: WheelContactModelBuilder track + update from the vehicle's wheels "
      "(example_vehicle), and the model's table; the grid samples with the learned model)\n");

  // Accuracy against a converged run on the same frames.
  GroundGridParams conv = gp;
  conv.sweeps_per_update = 40;
  const RunResult c = runner.run(paper, conv, updates, opt.seed);
  const std::size_t steady = static_cast<std::size_t>(updates / 2);
  const double rmse_default = tail_mean(r.rmse, steady);
  const double rmse_conv = tail_mean(c.rmse, steady);
  fmt::print(
      "steady-state RMSE (last {} updates): {:.1f} mm with {} sweeps/update vs {:.1f} mm "
      "with 40 (converged): {:+.1f} %; update {:.2f} ms vs {:.2f} ms\n",
      steady, 1000 * rmse_default, gp.sweeps_per_update, 1000 * rmse_conv,
      100.0 * (rmse_default / rmse_conv - 1.0), median(r.total), median(c.total));

  // ---- Data-term weightings ------------------------------------------------------------------
  print_header("Data-term weighting (paper config, default sweeps; steady state)");
  fmt::print("{:<34}{:>10}{:>11}{:>12}\n", "weighting", "ME [mm]", "RMSE [mm]", "update [ms]");
  struct Weighting {
    DataWeighting w;
    const char* name;
  };
  for (const Weighting& w :
       {Weighting{DataWeighting::kNormalised, "normalised (paper, default)"},
        Weighting{DataWeighting::kCountWeighted, "count-weighted (likelihood)"},
        Weighting{DataWeighting::kTempered, "tempered (n0 = 10)"}}) {
    GroundGridParams p = gp;
    p.weighting = w.w;
    const RunResult rw =
        w.w == DataWeighting::kNormalised ? r : runner.run(paper, p, updates, opt.seed);
    fmt::print("{:<34}{:>10.1f}{:>11.1f}{:>12.2f}\n", w.name, 1000 * tail_mean(rw.me, steady),
               1000 * tail_mean(rw.rmse, steady), median(rw.total));
  }

  // ---- Reference vs fast, per sweep ------------------------------------------------------
  print_header("Per-sweep time: straightforward reference vs fast path (1 thread)");
  fmt::print(
      "reference: dense histograms, -KL of Eq. 3 recomputed in full (entropy + cross-entropy) "
      "at the current and the proposed height of every step;\n"
      "reference (CE only): the same without the h-independent entropy term\n");
  fmt::print("{:<20}{:>10}{:>12}{:>12}{:>11}{:>9}{:>11}{:>11}\n", "histogram", "bins/cell",
             "reference", "ref (CE)", "fast", "ratio", "cpu ratio", "ratio (CE)");
  for (const int frames : {1, 10}) {
    GroundGridParams p;
    p.sweeps_per_update = 10;
    GroundGrid<> grid(p);
    testing::ReferenceSampler<HeightModel<>> ref(p, grid.geometry());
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
    bins /= static_cast<double>(grid.window().size());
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
    std::vector<double> t_ref, c_ref, t_ce, c_ce;
    time_reference(true, t_ref, c_ref);
    time_reference(false, t_ce, c_ce);
    std::vector<double> t_fast;
    std::vector<double> c_fast;
    for (int k = 0; k < (opt.quick ? 3 : 10); ++k) {
      const Clock::time_point t0 = Clock::now();
      const std::clock_t c0 = std::clock();
      grid.resample(model);
      t_fast.push_back(ms_since(t0) / p.sweeps_per_update);
      c_fast.push_back(cpu_ms_since(c0) / p.sweeps_per_update);
    }
    fmt::print("{:<20}{:>10.1f}{:>9.2f} ms{:>9.2f} ms{:>8.3f} ms{:>8.1f}x{:>10.1f}x{:>10.1f}x\n",
               fmt::format("{} frame(s) of 30k", frames), bins, median(t_ref), median(t_ce),
               median(t_fast), median(t_ref) / median(t_fast), median(c_ref) / median(c_fast),
               median(t_ce) / median(t_fast));
  }
  fmt::print(
      "(fast: sparse incremental histograms, shift tables, exact early rejection; its time "
      "includes "
      "the per-update work of resample())\n");

  // ---- Scaling: cells x threads ----------------------------------------------------------
  print_header("Scaling with cells (static window, every cell observed, horizon 10 frames)");
  fmt::print("{:<10}{:>9}{:>8}{:>10}{:>10}{:>10}{:>11}{:>10}{:>9}{:>10}{:>11}\n", "cells", "points",
             "threads", "hist", "init", "resample", "total", "upd/s", "speedup", "B/cell",
             "identical");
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
    RunResult one;
    for (const int threads : {1, 2}) {
      GroundGridParams p;
      p.horizon_frames = 10;
      p.threads = threads;
      const RunResult rr = runner.run(scene, p, sz.warmup + sz.updates, opt.seed);
      const auto steady_median = [&](const std::vector<double>& v) {
        return median(std::vector<double>(v.begin() + sz.warmup, v.end()));
      };
      const double total = steady_median(rr.total);
      if (threads == 1) one = rr;
      fmt::print(
          "{:<10}{:>9}{:>8}{:>10.2f}{:>10.2f}{:>10.2f}{:>11.2f}{:>10.1f}{:>9}{:>10.0f}{:>11}\n",
          fmt::format("{}^2", sz.cells), sz.points, threads, steady_median(rr.hist),
          steady_median(rr.init), steady_median(rr.resample), total, 1000.0 / total,
          threads == 1 ? std::string("-")
                       : fmt::format("{:.2f}x", steady_median(one.total) / total),
          rr.bytes_per_cell, threads == 1 ? std::string("-") : identical(one.height, rr.height));
    }
  }
  fmt::print(
      "(each update: histograms of the new frame and expiry of the oldest, init, {} sweeps;\n"
      " medians after 3 warm-up updates (1 for 1000^2 with --quick), which initialise most "
      "cells)\n",
      defaults.sweeps_per_update);

  // ---- Large maps: a 100 m x 100 m window while driving -----------------------------------
  print_header(
      "Large map: 1000 x 1000 cells at 0.1 m, driving at 1.5 m/s, 30k points/frame in a 7 m x 10 m "
      "stereo footprint");
  fmt::print("{:<24}{:>8}{:>10}{:>10}{:>10}{:>11}{:>10}{:>9}{:>10}{:>11}\n", "horizon", "threads",
             "hist", "init", "resample", "total", "upd/s", "speedup", "B/cell", "identical");
  for (const int horizon : {10, 0}) {
    Scene scene;
    scene.cells = 1000;
    scene.footprint_width = 10.0;
    const int warmup = 10;
    const int n = opt.quick ? 20 : 150;  // 3 m or 22.5 m of driving after the warm-up
    RunResult one;
    for (const int threads : {1, 2}) {
      GroundGridParams p;
      p.horizon_frames = horizon;
      p.threads = threads;
      const RunResult rr = runner.run(scene, p, warmup + n, opt.seed);
      // With horizon 0 every observed cell stays sampled: the cost grows with the driven
      // distance, so the last quarter of the updates is reported (the largest area).
      const std::size_t from =
          horizon == 0 ? rr.total.size() - rr.total.size() / 4 : static_cast<std::size_t>(warmup);
      const auto sm = [&](const std::vector<double>& v) {
        return median(std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(from), v.end()));
      };
      const double total = sm(rr.total);
      if (threads == 1) one = rr;
      fmt::print(
          "{:<24}{:>8}{:>10.2f}{:>10.2f}{:>10.2f}{:>11.2f}{:>10.1f}{:>9}{:>10.0f}{:>11}\n",
          horizon == 0 ? std::string("0 (keep all), last 1/4") : fmt::format("{} frames", horizon),
          threads, sm(rr.hist), sm(rr.init), sm(rr.resample), total, 1000.0 / total,
          threads == 1 ? std::string("-") : fmt::format("{:.2f}x", sm(one.total) / total),
          rr.bytes_per_cell, threads == 1 ? std::string("-") : identical(one.height, rr.height));
    }
  }
  fmt::print(
      "(only the cells with data in the horizon are sampled and only bounds around changed cells "
      "are recomputed: the update costs in proportion to the observed area, plus O(cells) map "
      "output and a 1-byte-per-cell scan)\n");

  // ---- Scaling: points per frame ---------------------------------------------------------
  print_header("Scaling with points per frame (100 x 100 cells, horizon 10 frames)");
  fmt::print(
      "(hist: add_frame, i.e. binning, counting sort, expiry, histogram update and the "
      "bounds/states refresh; ns/pt: hist per point)\n");
  fmt::print("{:<10}{:>8}{:>10}{:>10}{:>10}{:>10}{:>11}\n", "points", "threads", "hist", "ns/pt",
             "init", "resample", "total");
  for (const std::size_t points : {std::size_t{10000}, std::size_t{30000}, std::size_t{100000},
                                   std::size_t{300000}, std::size_t{1000000}}) {
    for (const int threads : {1, 2}) {
      Scene scene;
      scene.points = points;
      scene.drive = false;
      GroundGridParams p;
      p.horizon_frames = 10;
      p.threads = threads;
      const int n = opt.quick ? 3 : (points >= 300000 ? 6 : 15);
      const RunResult rr = runner.run(scene, p, n, opt.seed);
      const auto sm = [&](const std::vector<double>& v) {
        return median(std::vector<double>(v.begin() + 1, v.end()));
      };
      fmt::print("{:<10}{:>8}{:>10.2f}{:>10.1f}{:>10.2f}{:>10.2f}{:>11.2f}\n", points, threads,
                 sm(rr.hist), 1e6 * sm(rr.hist) / static_cast<double>(points), sm(rr.init),
                 sm(rr.resample), sm(rr.total));
    }
  }

  // ---- Anytime: RMSE against the per-update budget ---------------------------------------
  print_header("Anytime mode: steady-state RMSE against the per-update budget (paper config)");
  fmt::print("{:<12}{:>12}{:>12}{:>12}\n", "budget [ms]", "sweeps/upd", "update [ms]", "RMSE [mm]");
  for (const double budget : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0}) {
    GroundGridParams p = gp;
    p.budget_ms = budget;
    const RunResult rr = runner.run(paper, p, opt.quick ? 20 : 80, opt.seed);
    fmt::print("{:<12.0f}{:>12.1f}{:>12.2f}{:>12.1f}\n", budget, rr.sweeps_per_update,
               median(rr.total), 1000 * tail_mean(rr.rmse, rr.rmse.size() / 2));
  }

  print_header("Memory");
  fmt::print(
      "paper config: {:.0f} bytes per cell (state arrays, histograms, frame ring of {} "
      "frames)\n",
      r.bytes_per_cell, gp.horizon_frames);
  fmt::print("\nbench took {:.1f} s\n", ms_since(start) / 1000.0);
  if (mismatches > 0) {
    throw std::runtime_error("bench: " + std::to_string(mismatches) +
                             " map(s) differ between 1 and 2 threads");
  }
  fmt::print("maps bit-identical for 1 and 2 threads in every configuration\n");
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Per-stage timing and scaling of the ground-height update (paper Table 2)");
  cmd->add_flag("--quick", opt->quick, "Few updates per configuration (CI smoke run, ~15 s)");
  cmd->add_option("--seed", opt->seed, "Seed of the synthetic scenes")
      ->transform(seed_flag())
      ->capture_default_str();
  cmd->callback([opt] { run_bench(*opt); });
}

}  // namespace undergrowth::cli
