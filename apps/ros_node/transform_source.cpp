// SPDX-License-Identifier: BSD-3-Clause
#include "ros_node/transform_source.hpp"

#include <optional>

#include <tf2/exceptions.h>

#include "ros/ros_pose.hpp"

namespace undergrowth::ros_node {

TransformSource::TransformSource(const ros::NodeHandle& nh,
                                 ros::Duration cache_time,
                                 std::uint32_t queue_size)
    : cache_time_(cache_time), buffer_(cache_time), nh_(nh) {
  buffer_.setUsingDedicatedThread(true);  // the spinner below fills it: lookups may wait
  nh_.setCallbackQueue(&queue_);
  tf_sub_ = nh_.subscribe<tf2_msgs::TFMessage>(
      "/tf", queue_size, [this](const tf2_msgs::TFMessage::ConstPtr& msg) { on_tf(msg, false); });
  static_sub_ = nh_.subscribe<tf2_msgs::TFMessage>(
      "/tf_static", 100, [this](const tf2_msgs::TFMessage::ConstPtr& msg) { on_tf(msg, true); });
  spinner_ = std::make_unique<ros::AsyncSpinner>(1, &queue_);
  spinner_->start();
}

TransformSource::~TransformSource() {
  spinner_->stop();
  tf_sub_.shutdown();
  static_sub_.shutdown();
}

void TransformSource::on_tf(const tf2_msgs::TFMessage::ConstPtr& msg, bool is_static) {
  for (const geometry_msgs::TransformStamped& t : msg->transforms) {
    {
      // First the copy, then tf2: whatever tf2 can answer, the copy already holds.
      const std::lock_guard<std::mutex> lock(mutex_);
      written_.add(t, is_static, cache_time_);
    }
    try {
      buffer_.setTransform(t, "undergrowth_node", is_static);
    } catch (const std::exception& e) {
      ROS_WARN_THROTTLE(1.0, "undergrowth_node: a transform '%s' <- '%s' rejected: %s",
                        t.header.frame_id.c_str(), t.child_frame_id.c_str(), e.what());
    }
  }
}

Eigen::Isometry3d TransformSource::lookup(const std::string& target,
                                          const std::string& source,
                                          const ros::Time& stamp,
                                          const ros::Duration& timeout) const {
  // tf2 first: it waits for the data, and once it has them the copy has them too.
  const geometry_msgs::TransformStamped t = buffer_.lookupTransform(target, source, stamp, timeout);
  const std::lock_guard<std::mutex> lock(mutex_);
  if (const std::optional<Eigen::Isometry3d> T = written_.find(target, source, stamp)) return *T;
  return ros1::to_isometry(t.transform);
}

}  // namespace undergrowth::ros_node
