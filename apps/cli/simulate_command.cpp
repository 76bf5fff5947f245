// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth simulate OUT`: write a simulated dataset folder (format v1) with ground truth:
// point clouds, or with --images rendered stereo pairs and their true disparity.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <fmt/core.h>

#include "commands.hpp"
#include "progress.hpp"
#include "seed_flag.hpp"
#include "sim/field_simulator.hpp"
#ifdef UNDERGROWTH_HAVE_ROS
#include "dataset/atomic_file.hpp"
#include "dataset/dataset.hpp"
#include "ros/bag_writer.hpp"
#endif

namespace undergrowth::cli {
namespace {

struct SimulateOptions {
  std::string out;
  std::string scenario = "stubble";
  std::uint64_t seed = 1;
  std::optional<long> frames;
  long start_frame = 0;
  std::string route = "survey";
  std::optional<int> ray_step;
  bool no_noise = false;
  bool vo_drift = false;
  bool record_turns = false;
  int threads = 2;
  bool images = false;
  int image_downscale = 1;
  int supersample = 2;
  bool quiet = false;
  bool bag = false;
};

// Removes a folder when it goes out of scope (the dataset a bag is converted from).
struct RemoveOnExit {
  std::filesystem::path dir;
  ~RemoveOnExit() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};

void simulate(const SimulateOptions& o) {
  sim::ScenarioParams params;
  try {
    params = sim::scenario(o.scenario);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("--scenario: ") + e.what());
  }
  if (o.ray_step) params.camera.ray_step = *o.ray_step;
  if (o.record_turns) params.survey.record_turns = true;
  if (o.vo_drift) {
    // LIBVISO2-like stereo VO: after a 16 m pass about 12 cm (0.75 %) horizontally, 4 cm in
    // height and 0.5 deg in heading (random walks per sqrt(metre)), 0.1 deg attitude jitter.
    params.pose_noise.translation_drift = 0.03;
    params.pose_noise.height_drift = 0.01;
    params.pose_noise.yaw_drift = 0.002;
    params.pose_noise.attitude_jitter = 0.0017;
  }
  if (o.no_noise) {
    params.stereo.enabled = false;
    params.pose_noise = sim::PoseNoiseParams{};
  }
  sim::SimulationOptions options;
  options.route = o.route;
  options.start_frame = o.start_frame;
  options.max_frames = o.frames ? *o.frames : -1;
  options.threads = o.threads;
  options.images.enabled = o.images;
  options.images.downscale = o.image_downscale;
  options.images.supersample = o.supersample;
  ProgressReporter progress("simulate", o.quiet);
  options.progress = [&progress](std::size_t done, std::size_t total) {
    progress.update(done, total);
  };
  // --bag: simulate a dataset folder beside OUT, write it as the bag, remove the folder.
  RemoveOnExit scratch;
  std::filesystem::path folder = o.out;
  if (o.bag) {
#ifdef UNDERGROWTH_HAVE_ROS
    if (o.images) throw std::runtime_error("--bag: writes point clouds; not with --images");
    scratch.dir = folder = apps::temporary_path_for(o.out);
#else
    throw std::runtime_error(
        "--bag: this build of undergrowth writes no ROS bags (built without "
        "ROS 1, see docs/ros.md)");
#endif
  }
  sim::SimulationSummary summary;
  try {
    summary = sim::simulate_dataset(folder, params, o.seed, options);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
#ifdef UNDERGROWTH_HAVE_ROS
  if (o.bag) ros1::write_bag(apps::Dataset::open(folder), o.out);
#endif
  progress.finish();
  if (o.quiet) return;
  if (o.images) {
    fmt::print(
        "simulate: {} '{}' seed {}: {} frames, {} x {} stereo pairs (fx {} px, {} rays per "
        "pixel), {:.1f} % of pixels with true disparity, ground truth {} x {} cells at {} m; "
        "{:.1f} s ({:.2f} s per frame)\n",
        o.route, o.scenario, o.seed, summary.frames, summary.camera.width, summary.camera.height,
        summary.camera.fx, o.supersample * o.supersample, 100.0 * summary.truth_density,
        summary.ground_truth.cols, summary.ground_truth.rows, summary.ground_truth.resolution,
        summary.seconds, summary.seconds / static_cast<double>(summary.frames));
  } else {
    fmt::print(
        "simulate: {} '{}' seed {}: {} frames, {} points ({:.0f} per frame), ground truth "
        "{} x {} cells at {} m; {:.1f} s\n",
        o.route, o.scenario, o.seed, summary.frames, summary.points,
        static_cast<double>(summary.points) / static_cast<double>(summary.frames),
        summary.ground_truth.cols, summary.ground_truth.rows, summary.ground_truth.resolution,
        summary.seconds);
  }
  fmt::print("simulate: wrote {}\n", std::filesystem::path(o.out).string());
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate a field (terrain, vegetation, Gator-like vehicle, stereo rig) and write a "
      "dataset folder with exact ground truth");
  cmd->add_option("out", o->out, "Output folder (absent or empty); with --bag, the bag file")
      ->required();
  cmd->add_option("--scenario", o->scenario,
                  "One of " + sim::scenario_list() + " (default stubble; docs/evaluate.md)");
  cmd->add_option("--seed", o->seed, "Random seed: the same seed writes identical files")
      ->transform(seed_flag());
  cmd->add_option("--route", o->route, "survey (default: passes over the 10 m region) or traverse")
      ->check(CLI::IsMember({"survey", "traverse"}));
  cmd->add_option("--frames", o->frames, "Write at most N frames of the route")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--start-frame", o->start_frame, "Skip the route's first K frames")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--ray-step", o->ray_step, "Cast one ray every N pixels (default 4)")
      ->check(CLI::Range(1, 64));
  cmd->add_flag("--no-noise", o->no_noise, "Exact geometry: no stereo error, no pose error");
  cmd->add_flag("--vo-drift", o->vo_drift, "Add visual-odometry drift to the written poses");
  cmd->add_flag("--record-turns", o->record_turns,
                "Also record the turns between the survey passes (about twice the frames)");
  CLI::Option* images =
      cmd->add_flag("--images", o->images,
                    "Render rectified stereo pairs (left/, right/, sensor type stereo) with their "
                    "true disparity (disparity_true/) instead of point clouds");
  cmd->add_option("--image-downscale", o->image_downscale,
                  "--images: render at 1/N of the rig's 960x600 (1, 2 or 4; default 1)")
      ->check(CLI::IsMember({1, 2, 4}))
      ->needs(images);
  cmd->add_option("--supersample", o->supersample,
                  "--images: N x N rays per pixel (1 or 2; default 2, anti-aliases thin stalks)")
      ->check(CLI::IsMember({1, 2}))
      ->needs(images);
  cmd->add_option("--threads", o->threads, "Worker threads (output does not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->add_flag("--bag", o->bag,
                "Write a ROS 1 bag (OUT.bag: /points, /tf, /tf_static, /undergrowth/vehicle; no "
                "ground truth) instead of a dataset folder (docs/ros.md)");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress or summary output");
  cmd->callback([o] { simulate(*o); });
}

}  // namespace undergrowth::cli
