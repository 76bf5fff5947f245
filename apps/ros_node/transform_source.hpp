// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The node's poses: /tf and /tf_static into a tf2 buffer (what tf2_ros::TransformListener does),
/// and the transforms as received kept beside it, so that a lookup one of them answers exactly
/// (the same parent and child, at its stamp, or static) returns it as received, as `run` reads a
/// bag (apps/ros/bag_dataset.cpp); tf2 itself rounds quaternions by an ulp or so on the way.
/// Other lookups go through tf2 (interpolation, chains). The subscriptions have their own
/// callback queue and thread, so transforms arrive however busy the node's queue is.

#include <memory>
#include <mutex>
#include <string>

#include <Eigen/Geometry>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>

#include "ros/written_transforms.hpp"

namespace undergrowth::ros_node {

class TransformSource {
 public:
  /// Subscribes to /tf and /tf_static (queue `queue_size`); keeps `cache_time` of history.
  TransformSource(const ros::NodeHandle& nh, ros::Duration cache_time, std::uint32_t queue_size);
  ~TransformSource();
  TransformSource(const TransformSource&) = delete;
  TransformSource& operator=(const TransformSource&) = delete;

  /// T_target_source at `stamp` (ros::Time(0): the latest), waiting up to `timeout` for it.
  /// @throws tf2::TransformException (no such transform in time).
  Eigen::Isometry3d lookup(const std::string& target,
                           const std::string& source,
                           const ros::Time& stamp,
                           const ros::Duration& timeout) const;

 private:
  void on_tf(const tf2_msgs::TFMessage::ConstPtr& msg, bool is_static);

  ros::Duration cache_time_;
  tf2_ros::Buffer buffer_;
  mutable std::mutex mutex_;
  ros1::WrittenTransforms written_;  ///< Guarded by mutex_.
  ros::NodeHandle nh_;
  ros::CallbackQueue queue_;
  ros::Subscriber tf_sub_, static_sub_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
};

}  // namespace undergrowth::ros_node
