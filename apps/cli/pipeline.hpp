// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The online pipeline over a dataset folder, shared by `undergrowth run` and `undergrowth demo`:
/// every frame goes to the OnlineGroundEstimator and, restricted to the same cells the estimator
/// sees at that moment, to the baselines. Results are painted onto one output raster (the ground
/// truth's geometry when there is one, else the union of the estimator's windows).
///
/// Frames: poses may be georeferenced (UTM northings of 5e6 m), which float cannot hold to the
/// millimetre. The run therefore works in a local frame, local = world - origin (a translation
/// only, computed in double before anything is cast to float): origin x, y = the output raster's
/// origin (so the estimator's lattice is that raster's), origin z = the first pose's z rounded to
/// the height bin. Every output is in world coordinates again (rasters' origins and heights).
/// A cloud's point is (cloud origin + point) in double, then the sensor's pose, then the local
/// frame's subtraction, and only then float (cloud_to_local()).
///
/// World-frame datasets (sensor.frame world: a survey or a SLAM map, no trajectory): a first pass
/// over the clouds (one in memory at a time) finds the box of their finite points and the median
/// of their z (to 1 cm). The output raster is the ground truth's, else that box snapped outwards
/// to the resolution lattice; the local frame's x, y are the raster's origin, its z the median on
/// the bin lattice. The estimator's window is the raster (grid rows and cols set to cover it,
/// centred on it, no horizon, so no cloud expires), every cloud is one update with a fixed base
/// pose at the raster's centre cell on the median z, at times k * 0.1 s. Nothing drives over the
/// ground, so the model does not learn (learn_model off): the map rests on the prior model (or
/// the --warm-start model), and the run says so in its warnings.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "config.hpp"
#include "dataset/dataset.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/io/point_file.hpp"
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
  /// Reads frame k's cloud of a points dataset; empty: apps::Dataset::load_cloud (tests hand in
  /// clouds with an origin, as a LAS reader returns them).
  std::function<io::PointCloudData(const apps::Dataset&, std::size_t)> read_cloud;
  /// Bytes of memory the run may use (memory_estimate.hpp checks the window and the output
  /// rasters against it before they are allocated); empty: MemAvailable from /proc/meminfo, and no
  /// check when that cannot be read. Tests set it to force the check.
  std::optional<std::uint64_t> memory_available;
};

/// `out` = T_local_sensor * (cloud.origin + p) for every point p of `cloud`, in double, then cast
/// to float: a georeferenced origin never passes through float.
void cloud_to_local(const io::PointCloudData& cloud,
                    const Eigen::Isometry3d& T_local_sensor,
                    std::vector<Eigen::Vector3f>& out);

/// The warning of every world-frame run (the map rests on `model`: "prior" or "warm-start").
std::string world_frame_warning(const std::string& model);

/// Thresholds of the run's warnings (PipelineResult::warnings; docs/outputs.md).
inline constexpr double kWarnTruthCoverage = 0.5;      ///< Truth cells with an estimate, below.
inline constexpr double kWarnContactSamples = 1000.0;  ///< Wheel-contact samples, below.
inline constexpr double kWarnOutsideWindow = 0.5;      ///< Fraction of points read, above.
inline constexpr double kWarnNonFinite = 0.05;         ///< Fraction of points read, above.
/// |mode of the learned model| [m], above: the base frame is not on the ground (checked only when
/// the model learned from at least kWarnContactSamples).
inline constexpr double kWarnModelMode = 0.03;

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

  explicit PipelineResult(HeightModel<double> final_model) : model(std::move(final_model)) {}
  std::filesystem::path dataset;  ///< The dataset folder.
  bool world_frame = false;       ///< The dataset's clouds were in the world frame (no trajectory).
  std::chrono::steady_clock::time_point started;     ///< When run_pipeline() began.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< World position of the local frame [m].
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
  /// cells with ground truth, at least one observation, and every method finite.
  std::map<std::string, ErrorMetrics> metrics;
  std::size_t cells_observed_without_estimate = 0;  ///< Observed truth cells the sampler left NaN.
  std::vector<apps::TimedPose> vo_poses;  ///< The poses visual odometry estimated (--vo runs).
  std::size_t vo_fallback_frames = 0;     ///< Frames VO could not track (constant velocity).
};

/// Runs the estimator and the baselines over every frame of `dataset`.
/// @throws std::runtime_error naming the file on a bad frame (unless skipping), on bad data (a
/// pose the estimator rejects: the poses file, the frame and the problem), and when no point
/// fell inside the output raster (nothing could be estimated).
PipelineResult run_pipeline(const apps::Dataset& dataset, const PipelineOptions& options);

/// Writes ground.tif, ground_std.tif, ground_state.tif, baseline_{mean,median,min}.tif,
/// ground.yaml, ground.png, timing.json, height_model.txt, (with ground truth) metrics.json and
/// (with visual odometry) poses_vo.txt into `out`, each atomically, then summary.json (the
/// manifest: every file above with its size and SHA-256, and the run's statistics and warnings) as
/// the last file. Returns the names written, summary.json last.
std::vector<std::string> write_run_outputs(const std::filesystem::path& out,
                                           const PipelineResult& result);

/// The per-stage timing summary as JSON (medians, means, p95 in ms, and every update).
std::string timing_json(const std::vector<UpdateTiming>& timings);

/// The metrics as JSON (mm).
std::string metrics_json(const PipelineResult& result);

}  // namespace undergrowth::cli
