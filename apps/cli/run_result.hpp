// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// PipelineResult: everything one `run` (run_pipeline(), pipeline.hpp) produced: the output
/// rasters (world frame), the baselines, the truth and the metrics, timings, the final model, and
/// the statistics and warnings that summary.json reports.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dataset/dataset.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/wheel_checked_error.hpp"

namespace undergrowth::cli {

struct PipelineResult {
  Grid<float> ground;      ///< The proposed estimate; NaN where never estimated.
  Grid<float> ground_std;  ///< Std of the sampler's periodic samples [m].
  /// Per cell, the GroundState (undergrowth/ground_state.hpp) of the estimator cell that painted
  /// `ground`'s value; 0 (unknown) exactly where `ground` is NaN. Same geometry as `ground`.
  Grid<std::uint8_t> ground_state;
  BaselineMaps baselines;  ///< Mean / median / minimum of the same observations.
  std::optional<Grid<float>> truth;
  std::vector<UpdateTiming> timings;  ///< One per processed frame.
  HeightModel<double> model;          ///< The model at the end of the run.
  WheelCheckedError wheel_checks;     ///< The wheels' checks of the map at the end of the run.

  explicit PipelineResult(HeightModel<double> final_model) : model(std::move(final_model)) {}
  std::filesystem::path dataset;  ///< The dataset folder.
  bool world_frame = false;       ///< The dataset's clouds were in the world frame (no trajectory).
  std::chrono::steady_clock::time_point started;     ///< When run_pipeline() began.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< World position of the local frame [m].
  std::optional<int> crs_epsg;  ///< The world frame's projected CRS (EPSG code), if known.
  std::size_t frames = 0;
  std::size_t frames_skipped = 0;
  std::size_t frames_total = 0;
  std::vector<std::string> skipped_messages;
  std::size_t points = 0;  ///< Finite points the frames delivered.
  std::size_t points_non_finite =
      0;                        ///< Non-finite points (dropped by the reader or the estimator).
  std::size_t points_read = 0;  ///< points + the reader's non-finite drops.
  std::size_t points_used = 0;  ///< Binned into the estimator's window.
  std::size_t points_outside_window = 0;  ///< Finite, but outside the window when their frame came.
  std::size_t points_in_output = 0;       ///< Used points that also fell inside the output raster.
  std::size_t contact_samples = 0;        ///< Wheel-contact samples the model learned in this run.
  /// Sample weight the --warm-start model entered the run with, after the warm_start_weight cap
  /// (0 without a warm start).
  double warm_start_weight = 0.0;
  double warm_start_loaded_weight = 0.0;  ///< ... and as loaded from its file, before the cap.
  /// Centre of the final model's fullest bin [m]: where the bulk of the points sits relative to
  /// the wheels' contact plane (within a few cm of 0 when the base frame is on the ground).
  double model_mode = 0.0;
  /// Output cells with an estimate, by the state of the estimator's cell that painted it
  /// ("observed", "bridged", "frozen").
  std::map<std::string, std::size_t> cells_by_state;
  std::size_t cells_estimated = 0;        ///< Output cells with an estimate.
  std::size_t truth_cells = 0;            ///< Finite ground-truth cells.
  std::size_t truth_cells_estimated = 0;  ///< ... of which have an estimate.
  /// Everything the user should know about the run's quality (also printed on stderr by `run`).
  std::vector<std::string> warnings;
  /// Metrics per method ("mean", "median", "minimum", "proposed") over one common cell set:
  /// cells with ground truth, at least one observation, and every method finite (evaluate() in
  /// undergrowth/metrics.hpp).
  std::map<std::string, ErrorMetrics> metrics;
  /// That common cell set, per cell of `truth` (empty without ground truth): figures that show
  /// errors show these cells.
  std::vector<bool> evaluated_cells;
  /// With ground truth: the calibration of ground_std over the truth cells whose ground_state is
  /// "measured" (key "measured") and those "bridged" ("bridged").
  std::map<std::string, Calibration> calibration;
  std::size_t cells_observed_without_estimate = 0;  ///< Observed truth cells the sampler left NaN.
  std::vector<apps::TimedPose> vo_poses;  ///< The poses visual odometry estimated (--vo runs).
  std::size_t vo_fallback_frames = 0;     ///< Frames VO could not track (constant velocity).
};

}  // namespace undergrowth::cli
