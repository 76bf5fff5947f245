// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Semantic aliases shared by the whole library. Frames: world z is up (gravity); the vehicle base
/// frame has x forward, y left, z up, origin on the ground under the vehicle.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace undergrowth {

/// x, y [m]; world frame unless the name says otherwise (VehicleGeometry::wheels: base frame).
using Position2 = Eigen::Vector2d;
/// x, y, z [m]; world frame unless the name says otherwise.
using Position3 = Eigen::Vector3d;
using Pose3 = Eigen::Isometry3d;  ///< Rigid transform, named T_<to>_<from>.

}  // namespace undergrowth
