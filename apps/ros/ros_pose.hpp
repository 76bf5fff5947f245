// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// geometry_msgs/Transform <-> Eigen::Isometry3d. The quaternion is normalised the way
/// dataset folders' poses.txt is read (apps::TumRecord::pose()), so a pose passed through a bag
/// with the file's quaternion gives the same matrix, bit for bit.

#include <Eigen/Geometry>
#include <geometry_msgs/Transform.h>

namespace undergrowth::ros1 {

[[nodiscard]] inline Eigen::Isometry3d to_isometry(const geometry_msgs::Transform& t) {
  const Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return T;
}

/// `translation` and `rotation` as given (not normalised).
[[nodiscard]] inline geometry_msgs::Transform to_transform(const Eigen::Vector3d& translation,
                                                           const Eigen::Quaterniond& rotation) {
  geometry_msgs::Transform t;
  t.translation.x = translation.x();
  t.translation.y = translation.y();
  t.translation.z = translation.z();
  t.rotation.x = rotation.x();
  t.rotation.y = rotation.y();
  t.rotation.z = rotation.z();
  t.rotation.w = rotation.w();
  return t;
}

/// From an isometry (quaternion with w >= 0).
[[nodiscard]] inline geometry_msgs::Transform to_transform(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.rotation());
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return to_transform(T.translation(), q);
}

}  // namespace undergrowth::ros1
