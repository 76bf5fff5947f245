// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth run DATASET --out DIR`: the online pipeline over a dataset folder; its outputs
// are described in docs/outputs.md.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "commands.hpp"
#include "config.hpp"
#include "dataset/dataset.hpp"
#include "dataset/geotiff.hpp"
#include "output_folder.hpp"
#include "pipeline.hpp"
#include "progress.hpp"
#include "seed_flag.hpp"

namespace undergrowth::cli {
namespace {

struct RunOptions {
  std::string dataset;
  std::string out;
  std::string config;
  std::optional<std::uint64_t> seed;
  std::optional<int> threads;
  std::optional<double> budget_ms;
  std::optional<int> sweeps;
  std::string warm_start;
  std::optional<double> warm_start_weight;
  bool skip_bad_frames = false;
  bool visual_odometry = false;
  bool quiet = false;
  std::string crs;
};

void run(const RunOptions& o) {
  const std::optional<int> crs =
      o.crs.empty() ? std::nullopt : std::optional<int>(apps::parse_epsg(o.crs, "--crs"));
  const RunConfig config = o.config.empty() ? RunConfig{} : read_run_config(o.config);
  EstimatorParams params = config.estimator;
  apply_overrides(params, o.seed, o.threads, o.budget_ms, o.sweeps);
  if (o.warm_start_weight) params.warm_start_weight = *o.warm_start_weight;
  apps::DatasetOpenOptions open_options;
  open_options.require_poses = !o.visual_odometry;
  const apps::Dataset dataset = apps::Dataset::open(o.dataset, open_options);
  // Before any work: --out must be usable, and it must not keep a previous run's files.
  const std::vector<std::string> removed = prepare_output_folder(o.out);

  PipelineOptions options;
  options.params = params;
  options.stereo = config.stereo;
  options.skip_bad_frames = o.skip_bad_frames;
  options.visual_odometry = o.visual_odometry;
  options.crs_epsg = crs;
  if (!o.warm_start.empty()) options.warm_start = o.warm_start;
  ProgressReporter progress("run", o.quiet);
  options.progress = [&progress](std::size_t done, std::size_t total) {
    progress.update(done, total);
  };
  const PipelineResult result = run_pipeline(dataset, options);
  write_run_outputs(o.out, result);
  progress.finish();
  for (const std::string& w : result.warnings) fmt::print(stderr, "undergrowth: warning: {}\n", w);

  if (o.quiet) return;
  if (!removed.empty()) {
    fmt::print("run: removed {} files of an earlier run from {}\n", removed.size(), o.out);
  }
  fmt::print("run: {} frames ({} skipped), {} points ({} non-finite dropped)\n", result.frames,
             result.frames_skipped, result.points, result.points_non_finite);
  for (const std::string& m : result.skipped_messages) fmt::print("  skipped: {}\n", m);
  if (!result.vo_poses.empty()) {
    fmt::print("run: visual odometry over {} frames ({} untracked, constant velocity)\n",
               result.vo_poses.size(), result.vo_fallback_frames);
  }
  if (!result.metrics.empty()) {
    fmt::print("{:<10} {:>9} {:>9} {:>9}   (mm, over {} cells)\n", "method", "ME", "RMSE", "P95",
               result.metrics.begin()->second.cells);
    for (const char* name : {"mean", "median", "minimum", "proposed"}) {
      const ErrorMetrics& m = result.metrics.at(name);
      fmt::print("{:<10} {:>9.1f} {:>9.1f} {:>9.1f}\n", name, 1000.0 * m.mean_error,
                 1000.0 * m.rmse, 1000.0 * m.p95_abs_error);
    }
  }
  fmt::print("run: wrote {}\n", std::filesystem::path(o.out).string());
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run", "Run the online ground estimator and the baselines over a dataset folder");
  cmd->add_option("dataset", o->dataset, "Dataset folder (format undergrowth-dataset/1)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out,-o", o->out,
                  "Output folder (created if absent; a previous run's outputs in it are removed "
                  "first)")
      ->required();
  cmd->add_option("--config", o->config, "Estimator parameters (YAML; see docs/config.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", o->seed, "Sampler seed (same seed, same maps)")->transform(seed_flag());
  cmd->add_option("--threads", o->threads, "Sampler threads (results do not depend on it)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--budget-ms", o->budget_ms,
                  "Resampling time budget per update [ms]; 0 = a fixed number of sweeps "
                  "(reproducible)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--sweeps", o->sweeps, "Sweeps per update when no budget is set")
      ->check(CLI::Range(0, 100000));
  CLI::Option* warm_start =
      cmd->add_option("--warm-start", o->warm_start,
                      "Height model to start from (height_model.txt of an earlier run)")
          ->check(CLI::ExistingFile);
  cmd->add_option(
         "--warm-start-weight", o->warm_start_weight,
         "Cap on the warm-start model's sample weight (its counts are scaled down to "
         "it; default: the config's warm_start_weight, 2000, what 1-4 m of driving teaches)")
      ->check(CLI::PositiveNumber)
      ->needs(warm_start);
  cmd->add_flag("--skip-bad-frames", o->skip_bad_frames,
                "Skip frames whose file cannot be read (listed at the end) instead of failing");
  cmd->add_flag("--vo", o->visual_odometry,
                "Stereo datasets: estimate the poses by visual odometry instead of reading "
                "poses.txt (written to OUT/poses_vo.txt)");
  cmd->add_option("--crs", o->crs,
                  "Projected CRS of the world frame, EPSG:<code> (overrides dataset.yaml's crs): "
                  "written into the GeoTIFF rasters");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress and no summary");
  cmd->callback([o]() { run(*o); });
}

}  // namespace undergrowth::cli
