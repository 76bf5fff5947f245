// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The local frame a run works in (pipeline.hpp, "Frames"), shared with the ROS node so that it
/// computes what `run` computes. Header-only, core types only.

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::cli {

/// The run's local frame: local = world - origin, a translation applied in double to every pose
/// before anything is cast to float (see pipeline.hpp).
struct LocalFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();

  /// The local z of a drive: the first base pose's wheel-contact plane (the ground under the
  /// wheels), on the height-bin lattice.
  [[nodiscard]] static double contact_z(const VehicleGeometry& vehicle,
                                        const Eigen::Isometry3d& T_world_base,
                                        double bin) {
    return bin * std::round(vehicle.contact_pose(T_world_base).translation().z() / bin);
  }

  [[nodiscard]] Eigen::Isometry3d to_local(const Eigen::Isometry3d& T_world_x) const {
    Eigen::Isometry3d T = T_world_x;
    T.translation() -= origin;
    return T;
  }
  /// A local-frame grid in the world: origin shifted back; with `heights`, values too (in
  /// double, then float, which holds a world height to ~1e-4 m below 1000 m).
  [[nodiscard]] Grid<float> to_world(Grid<float> grid, bool heights) const {
    grid.geometry.origin += origin.head<2>();
    if (heights) {
      for (float& v : grid.data) {
        if (std::isfinite(v)) v = static_cast<float>(static_cast<double>(v) + origin.z());
      }
    }
    return grid;
  }
};

}  // namespace undergrowth::cli
