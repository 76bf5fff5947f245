// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Semantic aliases shared by the whole library. Frames: world z is up (gravity); the vehicle base
/// frame has x forward, y left, z up, origin on the ground under the vehicle.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace undergrowth {

using Position2 = Eigen::Vector2d;  ///< World-frame x, y [m].
using Position3 = Eigen::Vector3d;  ///< World-frame x, y, z [m].
using Pose3 = Eigen::Isometry3d;    ///< Rigid transform, named T_<to>_<from>.

}  // namespace undergrowth
