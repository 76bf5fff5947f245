// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Drift of an estimated trajectory (visual odometry) against the true one, KITTI-style: the
/// relative motion between two frames, estimated vs true, over the distance the true trajectory
/// drove between them. Poses are T_world_base of the same frames, in order.

#include <cstddef>
#include <vector>

#include <Eigen/Geometry>

namespace undergrowth::apps {

struct OdometryDrift {
  double distance = 0.0;                ///< Length of the true trajectory [m].
  double end_translation = 0.0;         ///< First-to-last motion error / distance [fraction].
  double end_rotation_deg_per_m = 0.0;  ///< First-to-last rotation error / distance [deg/m].
  std::size_t segments = 0;             ///< Stretches of segment_length scored (one per start).
  double segment_translation = 0.0;     ///< Mean over the stretches of error / length [fraction].
  double segment_rotation_deg_per_m = 0.0;  ///< Mean over the stretches [deg/m]; 0 if none.
};

/// Compares `estimate` with `truth` frame by frame. Stretches start at every frame and end at the
/// first frame at least `segment_length` [m] of true driving later (none when the drive is
/// shorter).
/// @throws std::invalid_argument unless both have the same size >= 2, the true trajectory moves
/// (distance > 0) and segment_length > 0.
OdometryDrift odometry_drift(const std::vector<Eigen::Isometry3d>& truth,
                             const std::vector<Eigen::Isometry3d>& estimate,
                             double segment_length = 10.0);

}  // namespace undergrowth::apps
