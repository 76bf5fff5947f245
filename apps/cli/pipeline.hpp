// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The online pipeline over a dataset folder, shared by `undergrowth run` and `undergrowth demo`:
/// every frame goes to the OnlineGroundEstimator and, restricted to the same cells the estimator
/// sees at that moment, to the baselines. After each frame the window's estimate is painted into
/// one output raster, a GlobalGroundMap (undergrowth/global_ground_map.hpp): the ground truth's
/// geometry when there is one, else the union of the estimator's windows (run_frame.hpp).
/// The run's result (run_result.hpp), its warnings (run_warnings.hpp), its JSON reports
/// (run_reports.hpp) and its output folder (run_outputs.hpp) are declared in their own headers,
/// included here.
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
#include "run_outputs.hpp"
#include "run_reports.hpp"
#include "run_result.hpp"
#include "run_warnings.hpp"
#include "undergrowth/io/point_file.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

struct PipelineOptions {
  EstimatorParams params;
  StereoRunSettings stereo;      ///< Front-end settings for `sensor: stereo` datasets.
  bool skip_bad_frames = false;  ///< Skip unreadable frames instead of failing.
  /// EPSG code of the world frame's projected CRS (--crs); unset: dataset.yaml's crs, if any.
  std::optional<int> crs_epsg;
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

/// Runs the estimator and the baselines over every frame of `dataset`.
/// @throws std::runtime_error naming the file on a bad frame (unless skipping), on bad data (a
/// pose the estimator rejects: the poses file, the frame and the problem), and when no point
/// fell inside the output raster (nothing could be estimated).
PipelineResult run_pipeline(const apps::Dataset& dataset, const PipelineOptions& options);

}  // namespace undergrowth::cli
