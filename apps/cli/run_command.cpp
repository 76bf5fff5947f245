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
#ifdef UNDERGROWTH_HAVE_ROS
#include "ros/bag_dataset.hpp"
#endif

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
  // ROS 1 bag input (docs/ros.md).
  std::string cloud_topic;
  std::string world_frame = "odom";
  std::string base_frame = "base_link";
  std::string odom_topic;
  std::string vehicle;
};

// The bag-only flags given with a dataset folder are mistakes: say so.
void check_no_bag_flags(const RunOptions& o, const CLI::App& cmd) {
  for (const char* flag :
       {"--cloud-topic", "--world-frame", "--base-frame", "--odom-topic", "--vehicle"}) {
    if (cmd.count(flag) > 0) {
      throw std::runtime_error(std::string(flag) +
                               ": only for ROS bag input (a .bag file), not "
                               "for the dataset folder " +
                               o.dataset);
    }
  }
}

void run(const RunOptions& o, const CLI::App& cmd) {
  const std::optional<int> crs =
      o.crs.empty() ? std::nullopt : std::optional<int>(apps::parse_epsg(o.crs, "--crs"));
  const RunConfig config = o.config.empty() ? RunConfig{} : read_run_config(o.config);
  EstimatorParams params = config.estimator;
  apply_overrides(params, o.seed, o.threads, o.budget_ms, o.sweeps);
  if (o.warm_start_weight) params.warm_start_weight = *o.warm_start_weight;
  // A dataset folder, or a ROS bag whose clouds the pipeline reads through `bag`.
  std::optional<apps::Dataset> folder;
#ifdef UNDERGROWTH_HAVE_ROS
  std::optional<ros1::BagDataset> bag;
#endif
  if (std::filesystem::is_directory(o.dataset)) {
    check_no_bag_flags(o, cmd);
    apps::DatasetOpenOptions open_options;
    open_options.require_poses = !o.visual_odometry;
    folder = apps::Dataset::open(o.dataset, open_options);
  } else {
#ifdef UNDERGROWTH_HAVE_ROS
    if (!ros1::is_bag_file(o.dataset)) {
      throw std::runtime_error(o.dataset + ": not a dataset folder, nor a ROS bag (.bag)");
    }
    if (o.cloud_topic.empty()) {
      throw std::runtime_error(o.dataset +
                               ": a ROS bag needs --cloud-topic (its PointCloud2 "
                               "topic)");
    }
    if (o.visual_odometry) throw std::runtime_error("--vo: not for ROS bags (point clouds)");
    ros1::BagInputOptions bag_options;
    bag_options.cloud_topic = o.cloud_topic;
    bag_options.world_frame = o.world_frame;
    bag_options.base_frame = o.base_frame;
    bag_options.odom_topic = o.odom_topic;
    if (!o.vehicle.empty()) bag_options.vehicle_file = o.vehicle;
    bag = ros1::BagDataset::open(o.dataset, bag_options);
#else
    throw std::runtime_error(o.dataset +
                             ": not a dataset folder (this build of undergrowth reads no ROS "
                             "bags: it was built without ROS 1, see docs/ros.md)");
#endif
  }
#ifdef UNDERGROWTH_HAVE_ROS
  const apps::Dataset& dataset = folder ? *folder : bag->dataset();
#else
  const apps::Dataset& dataset = *folder;
#endif
  // Before any work: --out must be usable, and it must not keep a previous run's files.
  const std::vector<std::string> removed = prepare_output_folder(o.out);

  PipelineOptions options;
  options.params = params;
  options.stereo = config.stereo;
  options.skip_bad_frames = o.skip_bad_frames;
  options.visual_odometry = o.visual_odometry;
  options.crs_epsg = crs;
  if (!o.warm_start.empty()) options.warm_start = o.warm_start;
#ifdef UNDERGROWTH_HAVE_ROS
  if (bag) {
    options.read_cloud = [&bag](const apps::Dataset&, std::size_t k) {
      return bag->load_cloud(k);
    };
  }
#endif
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
      "run",
      "Run the online ground estimator and the baselines over a dataset folder or a ROS bag");
  cmd->add_option("dataset", o->dataset,
                  "Dataset folder (format undergrowth-dataset/1), or a ROS 1 bag file (.bag, with "
                  "--cloud-topic; docs/ros.md)")
      ->required()
      ->check(CLI::ExistingPath);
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
  cmd->add_option("--cloud-topic", o->cloud_topic,
                  "ROS bag: the sensor_msgs/PointCloud2 topic whose clouds are the frames");
  cmd->add_option("--world-frame", o->world_frame, "ROS bag: the map's tf frame (default odom)");
  cmd->add_option("--base-frame", o->base_frame,
                  "ROS bag: the vehicle's base tf frame (default base_link)");
  cmd->add_option("--odom-topic", o->odom_topic,
                  "ROS bag: take world <- base from this nav_msgs/Odometry topic as well as /tf");
  cmd->add_option("--vehicle", o->vehicle,
                  "ROS bag: YAML file with a vehicle: block as in dataset.yaml (default: the "
                  "bag's /undergrowth/vehicle message)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--quiet,-q", o->quiet, "No progress and no summary");
  cmd->callback([o, cmd]() { run(*o, *cmd); });
}

}  // namespace undergrowth::cli
