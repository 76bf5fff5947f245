// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth bench [--quick] [--seed N]`: prints what bench::run_bench (apps/bench_support)
// measures, section by section: per-stage timing beside the paper's Table 2 (from
// OnlineGroundEstimator's own stage loop), data-term weightings, the reference-vs-fast sweep,
// scaling with cells, points and threads, the anytime curve and the memory per cell.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include <fmt/core.h>

#include "bench_support/bench_suite.hpp"
#include "commands.hpp"
#include "seed_flag.hpp"
#include "undergrowth/params_fields.hpp"

namespace undergrowth::cli {
namespace {

using bench::BenchReport;
using bench::BenchSection;
using bench::ScalingRow;

/// The 1-minute load average (Linux), or NaN.
double load_average() {
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  if (f == nullptr) return std::nan("");
  double load = std::nan("");
  if (std::fscanf(f, "%lf", &load) != 1) load = std::nan("");
  std::fclose(f);
  return load;
}

void print_header(const char* title) {
  fmt::print("\n== {} ==\n", title);
}

std::string speedup(const ScalingRow& row) {
  return row.threads == 1 ? std::string("-") : fmt::format("{:.2f}x", row.speedup);
}
std::string identical(const ScalingRow& row) {
  return row.threads == 1 ? std::string("-") : std::string(row.identical ? "yes" : "NO");
}

void print_paper(const BenchReport& r) {
  const bench::PaperTable& t = r.paper;
  const bench::StageMedians& s = t.stages;
  print_header("Table 2 analogue: 100 x 100 cells at 0.1 m, 30k points/frame, driving at 1.5 m/s");
  std::string weighting = "?";
  for (const auto& [name, value] : kDataWeightingNames) {
    if (value == t.params.weighting) weighting = name;
  }
  fmt::print(
      "params: sweeps_per_update {}, horizon_frames {}, threads {}, weighting {} (n0 {:g}), "
      "canopy_rise {:g} m\n",
      t.params.sweeps_per_update, t.params.horizon_frames, t.params.threads, weighting,
      t.params.tempering_count, t.params.canopy_rise);
  fmt::print("{:<28}{:>12}{:>12}{:>12}\n", "stage", "wall [ms]", "cpu [ms]", "paper [ms]");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "model construction", s.model, s.cpu_model,
             "37.4");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "histogram construction", s.hist, s.cpu_hist,
             "16.2");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "new sample initialisation", s.init, s.cpu_init,
             "9.8");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "resampling", s.resample, s.cpu_resample, "86.7");
  fmt::print("{:<28}{:>12.2f}{:>12}{:>12}\n", "other (checks, scroll, maps)", s.other, "", "76.8");
  fmt::print("{:<28}{:>12.2f}{:>12.2f}{:>12}\n", "total", s.total, s.cpu_total, "226.9");
  fmt::print(
      "(OnlineGroundEstimator::update_world's stage timings (UpdateResult) on world-frame "
      "points; model construction: WheelContactModelBuilder track + update from the vehicle's "
      "wheels (example_vehicle), the grid samples with the learned model; histogram: "
      "GroundGrid::add_frame, {:.0f} ns per point; other: pose checks, the non-finite count, "
      "recentring, and the map output (height, height_std))\n",
      1e6 * s.hist / 30000.0);
  fmt::print(
      "steady-state RMSE (last {} updates): {:.1f} mm with {} sweeps/update vs {:.1f} mm "
      "with 40 (converged): {:+.1f} %; update {:.2f} ms vs {:.2f} ms\n",
      t.steady_updates, 1000 * t.rmse, t.params.sweeps_per_update, 1000 * t.rmse_converged,
      100.0 * (t.rmse / t.rmse_converged - 1.0), s.total, t.total_converged);
}

void print_weighting(const BenchReport& r) {
  print_header("Data-term weighting (paper config, default sweeps; steady state)");
  fmt::print("{:<34}{:>10}{:>11}{:>12}\n", "weighting", "ME [mm]", "RMSE [mm]", "update [ms]");
  double paper_ms = 0.0;
  for (const bench::WeightingRow& w : r.weighting) {
    const std::string name = w.name == "paper form" ? "paper form (normalised)"
                             : w.name == "default"  ? "default (tempered, canopy rule)"
                                                    : w.name;
    if (w.name == "paper form") paper_ms = w.update_ms;
    fmt::print("{:<34}{:>10.1f}{:>11.1f}{:>12.2f}\n", name, 1000 * w.me, 1000 * w.rmse,
               w.update_ms);
  }
  for (const bench::WeightingRow& w : r.weighting) {
    if (w.name == "default" && paper_ms > 0.0) {
      fmt::print("default / paper form update time: {:.2f}\n", w.update_ms / paper_ms);
    }
  }
}

void print_sweeps(const BenchReport& r) {
  print_header("Per-sweep time: straightforward reference vs fast path (1 thread)");
  fmt::print(
      "reference: dense histograms, -KL of Eq. 3 recomputed in full (entropy + cross-entropy) "
      "at the current and the proposed height of every step;\n"
      "reference (CE only): the same without the h-independent entropy term\n");
  fmt::print("{:<20}{:>10}{:>12}{:>12}{:>11}{:>9}{:>11}{:>11}\n", "histogram", "bins/cell",
             "reference", "ref (CE)", "fast", "ratio", "cpu ratio", "ratio (CE)");
  for (const bench::SweepRow& s : r.sweeps) {
    fmt::print("{:<20}{:>10.1f}{:>9.2f} ms{:>9.2f} ms{:>8.3f} ms{:>8.1f}x{:>10.1f}x{:>10.1f}x\n",
               fmt::format("{} frame(s) of 30k", s.frames), s.bins_per_cell, s.reference_ms,
               s.reference_ce_ms, s.fast_ms, s.reference_ms / s.fast_ms, s.cpu_ratio,
               s.reference_ce_ms / s.fast_ms);
  }
  fmt::print(
      "(fast: sparse incremental histograms, shift tables, exact early rejection; its time "
      "includes the per-update work of resample())\n");
}

void print_cells(const BenchReport& r) {
  print_header("Scaling with cells (static window, every cell observed, horizon 10 frames)");
  fmt::print("{:<10}{:>9}{:>8}{:>10}{:>10}{:>10}{:>11}{:>10}{:>9}{:>10}{:>11}\n", "cells", "points",
             "threads", "hist", "init", "resample", "total", "upd/s", "speedup", "B/cell",
             "identical");
  for (const ScalingRow& row : r.cells) {
    fmt::print(
        "{:<10}{:>9}{:>8}{:>10.2f}{:>10.2f}{:>10.2f}{:>11.2f}{:>10.1f}{:>9}{:>10.0f}{:>11}\n",
        fmt::format("{}^2", row.cells), row.points, row.threads, row.hist, row.init, row.resample,
        row.total, 1000.0 / row.total, speedup(row), row.bytes_per_cell, identical(row));
  }
  fmt::print(
      "(each update: histograms of the new frame and expiry of the oldest, init, sweeps;\n"
      " medians after 3 warm-up updates (1 for 1000^2 with --quick), which initialise most "
      "cells)\n");
}

void print_large_map(const BenchReport& r) {
  print_header(
      "Large map: 1000 x 1000 cells at 0.1 m, driving at 1.5 m/s, 30k points/frame in a 7 m x 10 m "
      "stereo footprint");
  fmt::print("{:<24}{:>8}{:>10}{:>10}{:>10}{:>10}{:>11}{:>10}{:>9}{:>10}{:>11}\n", "horizon",
             "threads", "hist", "ns/pt", "init", "resample", "total", "upd/s", "speedup", "B/cell",
             "identical");
  for (const ScalingRow& row : r.large_map) {
    fmt::print(
        "{:<24}{:>8}{:>10.2f}{:>10.1f}{:>10.2f}{:>10.2f}{:>11.2f}{:>10.1f}{:>9}{:>10.0f}{:>11}\n",
        row.horizon == 0 ? std::string("0 (keep all), last 1/4")
                         : fmt::format("{} frames", row.horizon),
        row.threads, row.hist, 1e6 * row.hist / static_cast<double>(row.points), row.init,
        row.resample, row.total, 1000.0 / row.total, speedup(row), row.bytes_per_cell,
        identical(row));
  }
  fmt::print(
      "(only the cells with data in the horizon are sampled and only bounds around changed cells "
      "are recomputed: the update costs in proportion to the observed area, plus O(cells) map "
      "output and a 1-byte-per-cell scan; ns/pt: the histogram stage per point of the frame)\n");
}

void print_points(const BenchReport& r) {
  print_header("Scaling with points per frame (100 x 100 cells, horizon 10 frames)");
  fmt::print(
      "(hist: the estimator's histogram stage, GroundGrid::add_frame: binning, counting sort, "
      "expiry of the oldest frame, histogram update and the bounds/states refresh with the "
      "robust low bins; ns/pt: hist per point, wall and process CPU time; steady-state "
      "medians: the horizon full, every update adding a frame and expiring one, from the "
      "second such update on, as the first allocates the ring's spare frame)\n");
  fmt::print("{:<10}{:>8}{:>10}{:>10}{:>11}{:>10}{:>10}{:>11}{:>11}\n", "points", "threads", "hist",
             "ns/pt", "cpu ns/pt", "init", "resample", "total", "identical");
  for (const ScalingRow& row : r.points) {
    const double n = static_cast<double>(row.points);
    fmt::print("{:<10}{:>8}{:>10.2f}{:>10.1f}{:>11.1f}{:>10.2f}{:>10.2f}{:>11.2f}{:>11}\n",
               row.points, row.threads, row.hist, 1e6 * row.hist / n, 1e6 * row.cpu_hist / n,
               row.init, row.resample, row.total, identical(row));
  }
}

void print_anytime(const BenchReport& r) {
  print_header("Anytime mode: steady-state RMSE against the per-update budget (paper config)");
  fmt::print("{:<12}{:>12}{:>12}{:>12}\n", "budget [ms]", "sweeps/upd", "update [ms]", "RMSE [mm]");
  for (const bench::AnytimeRow& a : r.anytime) {
    fmt::print("{:<12.0f}{:>12.1f}{:>12.2f}{:>12.1f}\n", a.budget_ms, a.sweeps_per_update,
               a.update_ms, 1000 * a.rmse);
  }
  print_header("Memory");
  fmt::print(
      "paper config: {:.0f} bytes per cell (state arrays, histograms, frame ring of {} "
      "frames)\n",
      r.paper.bytes_per_cell, r.paper.params.horizon_frames);
}

void print_section(const BenchReport& r, BenchSection s) {
  switch (s) {
    case BenchSection::kPaper:
      print_paper(r);
      break;
    case BenchSection::kWeighting:
      print_weighting(r);
      break;
    case BenchSection::kSweeps:
      print_sweeps(r);
      break;
    case BenchSection::kCells:
      print_cells(r);
      break;
    case BenchSection::kLargeMap:
      print_large_map(r);
      break;
    case BenchSection::kPoints:
      print_points(r);
      break;
    case BenchSection::kAnytime:
      print_anytime(r);
      break;
  }
  std::fflush(stdout);
}

void run_bench_command(const bench::BenchOptions& opt) {
  fmt::print("undergrowth bench{}: synthetic field (canopy noise = the height model), seed {}\n",
             opt.quick ? " --quick" : "", opt.seed);
  fmt::print(
      "hardware threads: {}; load average at start {:.1f}; timings are medians [ms] of "
      "wall-clock time (and of process CPU time where marked cpu)\n",
      std::thread::hardware_concurrency(), load_average());
  const BenchReport report = bench::run_bench(opt, print_section);
  fmt::print("\nbench took {:.1f} s; load average at the end {:.1f}\n", report.seconds,
             load_average());
  if (report.mismatches > 0) {
    throw std::runtime_error("bench: " + std::to_string(report.mismatches) +
                             " map(s) differ between 1 and 2 threads");
  }
  fmt::print("maps bit-identical for 1 and 2 threads in every configuration\n");
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto opt = std::make_shared<bench::BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Per-stage timing and scaling of the ground-height update (paper Table 2)");
  cmd->add_flag("--quick", opt->quick, "Few updates per configuration (CI smoke run, ~15 s)");
  cmd->add_option("--seed", opt->seed, "Seed of the synthetic scenes")
      ->transform(seed_flag())
      ->capture_default_str();
  cmd->callback([opt] { run_bench_command(*opt); });
}

}  // namespace undergrowth::cli
