// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GroundMapper: the node's estimator logic, free of ROS (docs/ros.md), so a ROS 2 wrapper is one
/// more thin file. It takes frames (sensor-frame points, base and sensor poses, time) and
/// produces the map layers and speed limits along a path.
///
/// Frames, as `undergrowth run` (apps/cli/pipeline.hpp): the estimator works in a local frame,
/// local = world - origin (a translation). The origin is chosen at the first frame: x, y = the
/// first base pose's x, y; z = the wheels' contact plane under the first base pose
/// (VehicleGeometry::contact_pose) rounded to model.bin_size. Poses are translated in double;
/// each point is cast to float as in the message, then transformed to local in double
/// (T_local_sensor * p), then cast to float; non-finite points are dropped first. Outputs are
/// shifted back to the world in double, then cast to float. params.grid_anchor is a WORLD x, y
/// (cell edges at anchor + k * resolution; the estimator gets anchor - origin): with the anchor of
/// a `run` output raster (ground.yaml's origin) and the same parameters the maps agree cell for
/// cell.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/strided.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace undergrowth::ros_node {

/// What one frame did.
struct FrameResult {
  std::size_t frame = 0;             ///< Index of the frame (0 = the first).
  double time = 0.0;                 ///< Its time [s].
  std::size_t points_read = 0;       ///< Points in the message, non-finite ones included.
  UpdateStats stats;                 ///< The estimator's counts (of the finite points).
  double update_ms = 0.0;            ///< OnlineGroundEstimator::update_world, wall time [ms].
  double total_ms = 0.0;             ///< The whole add_frame (transform included) [ms].
  double model_sample_weight = 0.0;  ///< HeightModel::sample_weight() after the update.
};

/// The estimator's window at one moment, in the world frame.
struct MapLayers {
  Grid<float> height;             ///< World z [m]; NaN = unknown.
  Grid<float> height_std;         ///< Per-cell std [m]; NaN = unknown.
  Grid<float> observation_count;  ///< Point weight behind each cell.
  Grid<std::uint8_t> state;       ///< GroundState (undergrowth/ground_state.hpp).
};

/// A copy of the window after a frame: safe to read on another thread while the mapper goes on.
struct MapSnapshot {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< The local frame's origin in the world.
  std::size_t frames = 0;                            ///< Frames behind it.
  double time = 0.0;                                 ///< The last frame's time [s].
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();  ///< The last base pose.
  MapLayers local;  ///< The layers in the LOCAL frame (heights relative to origin.z).

  /// The layers in the world frame (geometry origin + origin.xy, heights + origin.z, in double
  /// then float, as `run` writes its rasters).
  [[nodiscard]] MapLayers world() const;

  /// Speed limits along `path_world` (world x, y, yaw; its first pose is the vehicle's) over the
  /// local height map (std used when the limiter's params ask for it). The result's x, y,
  /// wheel_x, wheel_y and wheel_height are world coordinates again.
  /// @throws std::invalid_argument as CurvatureSpeedLimiter::limit().
  [[nodiscard]] SpeedLimitResult speed_limit(const CurvatureSpeedLimiter& limiter,
                                             const std::vector<PathPose>& path_world,
                                             double planner_speed) const;
};

class GroundMapper {
 public:
  /// @throws std::invalid_argument for an invalid vehicle or params (grid.bin_size is set to
  /// model.bin_size first, as `run` does).
  GroundMapper(const VehicleGeometry& vehicle, const EstimatorParams& params);

  /// One frame: `points_sensor` in the sensor frame (any FLOAT32/FLOAT64 view, NaN allowed),
  /// T_world_base and T_base_sensor [m], time [s] (not earlier than the last frame's).
  /// @throws std::invalid_argument from the estimator (nothing changes then): a bad pose, time
  /// going backwards, a malformed view.
  FrameResult add_frame(const StridedPointView& points_sensor,
                        const Eigen::Isometry3d& T_world_base,
                        const Eigen::Isometry3d& T_base_sensor,
                        double time);

  /// True once a frame was added (the local frame is chosen).
  [[nodiscard]] bool started() const noexcept { return estimator_.has_value(); }
  /// Frames added.
  [[nodiscard]] std::size_t frames() const noexcept { return frames_; }
  /// The local frame's origin in the world (zero before the first frame).
  [[nodiscard]] const Eigen::Vector3d& origin() const noexcept { return origin_; }
  [[nodiscard]] const EstimatorParams& params() const noexcept { return params_; }
  [[nodiscard]] const VehicleGeometry& vehicle() const noexcept { return vehicle_; }
  /// The estimator (in the local frame). @throws std::logic_error before the first frame.
  [[nodiscard]] const OnlineGroundEstimator<>& estimator() const;
  /// The window now. @throws std::logic_error before the first frame.
  [[nodiscard]] MapSnapshot snapshot() const;

 private:
  VehicleGeometry vehicle_;
  EstimatorParams params_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::optional<OnlineGroundEstimator<>> estimator_;
  std::vector<Eigen::Vector3f> local_points_;  // reused per frame
  std::size_t frames_ = 0;
  double last_time_ = 0.0;
  Eigen::Isometry3d last_base_ = Eigen::Isometry3d::Identity();
};

/// Yaw [rad] of a base orientation (heading of its x axis projected on the horizontal).
[[nodiscard]] double yaw_of(const Eigen::Quaterniond& q);

}  // namespace undergrowth::ros_node
