// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// VehicleGeometry: where the wheels touch the ground, in the base frame (dataset.yaml's
/// `vehicle:` block, docs/dataset-format.md). The one vehicle type: the estimator's model
/// builder, the speed limiter, the dataset reader and the simulator all take it.
///
/// Base frame: x forward, y left, z up. The wheels touch the ground on the base frame's plane
/// z = contact_height (0 by default: the base origin on the ground under the vehicle; a ROS
/// base_link 0.3 m above the ground has contact_height = -0.3). A wheel's contact patch is the
/// rectangle [x - contact_length / 2, x + contact_length / 2] x [y - wheel_width / 2,
/// y + wheel_width / 2] of that plane.

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/types.hpp"

namespace undergrowth {

struct VehicleGeometry {
  std::vector<Position2> wheels;  ///< Contact point of each wheel, base frame x, y [m]. Non-empty.
  double wheel_width = 0.25;      ///< Contact patch width across the wheel (along y) [m].
  double contact_length = 0.15;   ///< Contact patch length along the travel (x) [m].
  /// Base-frame z of the wheels' contact plane [m]: where the ground is under the vehicle, seen
  /// from the base origin (negative when the base origin is above the ground). In [-5, 5].
  double contact_height = 0.0;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    if (wheels.empty()) throw std::invalid_argument("VehicleGeometry: wheels must not be empty");
    for (const Position2& w : wheels) {
      if (!w.allFinite()) throw std::invalid_argument("VehicleGeometry: wheels must be finite");
    }
    if (!(wheel_width > 0.0) || !std::isfinite(wheel_width)) {
      throw std::invalid_argument("VehicleGeometry: wheel_width must be finite and > 0, got " +
                                  std::to_string(wheel_width));
    }
    if (!(contact_length > 0.0) || !std::isfinite(contact_length)) {
      throw std::invalid_argument("VehicleGeometry: contact_length must be finite and > 0, got " +
                                  std::to_string(contact_length));
    }
    if (!(std::abs(contact_height) <= kMaxContactHeight)) {
      throw std::invalid_argument(
          "VehicleGeometry: contact_height must be finite and within +-5 m, got " +
          std::to_string(contact_height));
    }
  }

  /// The largest |contact_height| validate() accepts [m].
  static constexpr double kMaxContactHeight = 5.0;

  /// The contact frame: the base frame moved along its own z axis onto the contact plane, so
  /// the wheels touch the ground at its z = 0. T_world_contact = T_world_base * (0, 0,
  /// contact_height); exactly T_world_base when contact_height is 0.
  [[nodiscard]] Pose3 contact_pose(const Pose3& T_world_base) const {
    if (contact_height == 0.0) return T_world_base;
    Pose3 T = T_world_base;
    T.translation() += contact_height * T_world_base.linear().col(2);
    return T;
  }

  /// Base-frame x of the rearmost contact point [m] (wheels must be non-empty).
  [[nodiscard]] double rear_x() const {
    double x = wheels.front().x();
    for (const Position2& w : wheels) x = std::min(x, w.x());
    return x;
  }
  /// Base-frame x of the frontmost contact point [m] (wheels must be non-empty).
  [[nodiscard]] double front_x() const {
    double x = wheels.front().x();
    for (const Position2& w : wheels) x = std::max(x, w.x());
    return x;
  }
};

/// The four-wheel vehicle of the dataset format's example (docs/dataset-format.md) and of the
/// simulator (a John Deere TE Gator-like vehicle, paper section 4): base origin on the rear axle,
/// 1.9 m wheelbase, 1.24 m track, 0.25 m x 0.15 m contact patches, contact plane at base z = 0.
/// The one vehicle factory.
inline VehicleGeometry example_vehicle() {
  VehicleGeometry v;
  v.wheels = {Position2(1.9, 0.62), Position2(1.9, -0.62), Position2(0.0, 0.62),
              Position2(0.0, -0.62)};
  return v;
}

}  // namespace undergrowth
