// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Transforms as they were written (in a bag, or received on /tf and /tf_static), kept beside a
/// tf2 buffer: tf2 rounds quaternions by an ulp or so on the way, so a lookup that one of these
/// answers exactly (the same parent and child, a static one or one at exactly that stamp) uses it
/// as written, and a pose passed through a bag or a topic comes back bit for bit. Used by `run`
/// on a bag (bag_dataset.hpp) and by the node (apps/ros_node/transform_source.hpp). Not
/// thread-safe.

#include <map>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Geometry>
#include <geometry_msgs/TransformStamped.h>
#include <ros/duration.h>
#include <ros/time.h>

#include "ros/ros_pose.hpp"

namespace undergrowth::ros1 {

class WrittenTransforms {
 public:
  /// Keeps `t` (parent header.frame_id <- child_frame_id). With `history` > 0, a dynamic edge
  /// keeps only the stamps within `history` of its newest.
  void add(const geometry_msgs::TransformStamped& t,
           bool is_static,
           const ros::Duration& history = ros::Duration(0)) {
    const Edge edge{t.header.frame_id, t.child_frame_id};
    if (is_static) {
      static_[edge] = t.transform;
      return;
    }
    auto& stamps = dynamic_[edge];
    stamps[t.header.stamp] = t.transform;
    if (history.isZero()) return;
    const ros::Time newest = stamps.rbegin()->first;
    while (!stamps.empty() && stamps.begin()->first + history < newest)
      stamps.erase(stamps.begin());
  }

  /// T_target_source as written: a static transform between them, else one at exactly `stamp`
  /// (never for stamp 0, tf2's "latest"); nullopt when none.
  [[nodiscard]] std::optional<Eigen::Isometry3d> find(const std::string& target,
                                                      const std::string& source,
                                                      const ros::Time& stamp) const {
    const Edge edge{target, source};
    if (const auto s = static_.find(edge); s != static_.end()) return to_isometry(s->second);
    if (stamp.isZero()) return std::nullopt;
    if (const auto d = dynamic_.find(edge); d != dynamic_.end()) {
      if (const auto at = d->second.find(stamp); at != d->second.end()) {
        return to_isometry(at->second);
      }
    }
    return std::nullopt;
  }

 private:
  using Edge = std::pair<std::string, std::string>;  // (parent, child)
  std::map<Edge, std::map<ros::Time, geometry_msgs::Transform>> dynamic_;
  std::map<Edge, geometry_msgs::Transform> static_;
};

}  // namespace undergrowth::ros1
