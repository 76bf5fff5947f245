// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The online pipeline over a dataset folder, shared by `undergrowth run` and `undergrowth demo`:
/// every frame goes to the OnlineGroundEstimator and, restricted to the same cells the estimator
/// sees at that moment, to the baselines. Results are painted onto one output raster (the ground
/// truth's geometry when there is one, else the union of the estimator's windows).

#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "config.hpp"
#include "dataset/dataset.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

struct PipelineOptions {
  EstimatorParams params;
  StereoRunSettings stereo;      ///< Front-end settings for `sensor: stereo` datasets.
  bool skip_bad_frames = false;  ///< Skip unreadable frames instead of failing.
  std::optional<std::filesystem::path> warm_start;  ///< Height model file to start from.
  /// Stereo datasets: estimate the base poses by visual odometry instead of reading poses.txt.
  bool visual_odometry = false;
  /// Called after each frame with (frames done, total); may print progress.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct PipelineResult {
  Grid<float> ground;      ///< The proposed estimate; NaN where never estimated.
  Grid<float> ground_std;  ///< Std of the sampler's periodic samples [m].
  BaselineMaps baselines;  ///< Mean / median / minimum of the same observations.
  std::optional<Grid<float>> truth;
  std::vector<UpdateTiming> timings;  ///< One per processed frame.
  HeightModel<double> model;          ///< The model at the end of the run.

  explicit PipelineResult(HeightModel<double> final_model) : model(std::move(final_model)) {}
  std::size_t frames = 0;
  std::size_t frames_skipped = 0;
  std::vector<std::string> skipped_messages;
  std::size_t points = 0;
  std::size_t points_non_finite = 0;
  /// Metrics per method ("mean", "median", "minimum", "proposed") over one common cell set:
  /// cells with ground truth, at least one observation, and every method finite.
  std::map<std::string, ErrorMetrics> metrics;
  std::size_t cells_observed_without_estimate = 0;  ///< Observed truth cells the sampler left NaN.
  std::vector<apps::TimedPose> vo_poses;  ///< The poses visual odometry estimated (--vo runs).
  std::size_t vo_fallback_frames = 0;     ///< Frames VO could not track (constant velocity).
};

/// Runs the estimator and the baselines over every frame of `dataset`.
/// @throws std::runtime_error naming the file on a bad frame (unless skipping) and on bad data.
PipelineResult run_pipeline(const apps::Dataset& dataset, const PipelineOptions& options);

/// Writes ground.tif, ground_std.tif, baseline_{mean,median,min}.tif, ground.yaml, ground.png,
/// timing.json, height_model.txt, (with ground truth) metrics.json and (with visual odometry)
/// poses_vo.txt into `out`, each atomically.
void write_run_outputs(const std::filesystem::path& out, const PipelineResult& result);

/// The per-stage timing summary as JSON (medians, means, p95 in ms, and every update).
std::string timing_json(const std::vector<UpdateTiming>& timings);

/// The metrics as JSON (mm).
std::string metrics_json(const PipelineResult& result);

}  // namespace undergrowth::cli
