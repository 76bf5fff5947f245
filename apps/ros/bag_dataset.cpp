// SPDX-License-Identifier: BSD-3-Clause
#include "ros/bag_dataset.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

#include <fmt/core.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "ros/point_cloud2.hpp"
#include "ros/ros_pose.hpp"
#include "ros/written_transforms.hpp"

namespace undergrowth::ros1 {
namespace fs = std::filesystem;

namespace {

constexpr const char* kPointCloud2 = "sensor_msgs/PointCloud2";

// One cloud: where it is in the bag and what its header says.
struct CloudRecord {
  std::size_t message = 0;  // into Impl::messages
  ros::Time stamp;
  std::string frame_id;
  Eigen::Isometry3d T_base_sensor;
};

}  // namespace

struct BagDataset::Impl {
  fs::path path;
  std::string cloud_topic;
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;             // keeps the MessageInstances valid
  std::vector<rosbag::MessageInstance> messages;  // bag order (not assignable, so not sorted)
  std::vector<CloudRecord> clouds;                // frame order
  Eigen::Isometry3d T_base_sensor0 = Eigen::Isometry3d::Identity();
};

bool is_bag_file(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".bag";
}

BagDataset::BagDataset(std::unique_ptr<Impl> impl, apps::Dataset dataset)
    : impl_(std::move(impl)), dataset_(std::move(dataset)) {}
BagDataset::~BagDataset() = default;
BagDataset::BagDataset(BagDataset&&) noexcept = default;
BagDataset& BagDataset::operator=(BagDataset&&) noexcept = default;

BagDataset BagDataset::open(const fs::path& path, const BagInputOptions& options) {
  const std::string name = path.string();
  const auto fail = [&name](const std::string& problem) {
    throw std::runtime_error(name + ": " + problem);
  };
  if (options.cloud_topic.empty()) fail("no cloud topic given (--cloud-topic)");
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail("cannot open: no such file");

  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->cloud_topic = options.cloud_topic;
  try {
    impl->bag.open(name, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    fail(std::string("cannot read as a ROS 1 bag: ") + e.what());
  }

  // The bag's topics and their types, for the checks and the messages.
  std::map<std::string, std::string> topics;
  {
    rosbag::View all(impl->bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) topics[c->topic] = c->datatype;
  }
  const auto require_topic = [&](const std::string& topic, const std::string& type,
                                 const char* flag) {
    const auto it = topics.find(topic);
    if (it == topics.end()) {
      std::string list;
      for (const auto& [t, ty] : topics) list += (list.empty() ? "" : ", ") + t + " (" + ty + ")";
      fail(fmt::format("no topic '{}' ({}) in the bag; its topics: {}", topic, flag,
                       list.empty() ? "none" : list));
    }
    if (it->second != type) {
      fail(fmt::format("topic '{}' ({}) holds {}, expected {}", topic, flag, it->second, type));
    }
  };
  require_topic(options.cloud_topic, kPointCloud2, "--cloud-topic");
  if (!options.odom_topic.empty()) {
    require_topic(options.odom_topic, "nav_msgs/Odometry", "--odom-topic");
  }

  // Every transform of the bag into one buffer that holds the whole bag.
  rosbag::View everything(impl->bag);
  const double length = (everything.getEndTime() - everything.getBeginTime()).toSec();
  tf2::BufferCore buffer(ros::Duration(std::max(10.0, 2.0 * length + 10.0)));
  WrittenTransforms written;  // answers exact lookups as written (written_transforms.hpp)
  std::string vehicle_text;
  for (const rosbag::MessageInstance& m : everything) {
    try {
      if (m.getTopic() == "/tf" || m.getTopic() == "/tf_static") {
        const auto tf = m.instantiate<tf2_msgs::TFMessage>();
        if (!tf) continue;
        for (const geometry_msgs::TransformStamped& t : tf->transforms) {
          const bool is_static = m.getTopic() == "/tf_static";
          written.add(t, is_static);
          if (!buffer.setTransform(t, "bag", is_static)) {
            fail(fmt::format(
                "invalid transform '{}' <- '{}' on {} at {:.9f} s (a NaN, a "
                "non-unit quaternion or an empty frame)",
                t.header.frame_id, t.child_frame_id, m.getTopic(), t.header.stamp.toSec()));
          }
        }
      } else if (!options.odom_topic.empty() && m.getTopic() == options.odom_topic) {
        const auto odom = m.instantiate<nav_msgs::Odometry>();
        geometry_msgs::TransformStamped t;
        t.header = odom->header;
        t.child_frame_id = odom->child_frame_id;
        t.transform.translation.x = odom->pose.pose.position.x;
        t.transform.translation.y = odom->pose.pose.position.y;
        t.transform.translation.z = odom->pose.pose.position.z;
        t.transform.rotation = odom->pose.pose.orientation;
        written.add(t, false);
        if (!buffer.setTransform(t, "odometry", false)) {
          fail(fmt::format("invalid odometry pose on '{}' at {:.9f} s", options.odom_topic,
                           t.header.stamp.toSec()));
        }
      } else if (m.getTopic() == kVehicleTopic) {
        const auto text = m.instantiate<std_msgs::String>();
        if (text) vehicle_text = text->data;
      }
    } catch (const ros::Exception& e) {
      fail(fmt::format("message on '{}' at {:.9f} s cannot be read: {}", m.getTopic(),
                       m.getTime().toSec(), e.what()));
    }
  }

  // The clouds' headers, in stamp order (stable: bag order for equal stamps).
  impl->view = std::make_unique<rosbag::View>(impl->bag, rosbag::TopicQuery(options.cloud_topic));
  for (const rosbag::MessageInstance& m : *impl->view) {
    sensor_msgs::PointCloud2::ConstPtr cloud;
    try {
      cloud = m.instantiate<sensor_msgs::PointCloud2>();
    } catch (const ros::Exception& e) {
      fail(fmt::format("cloud on '{}' at {:.9f} s cannot be read: {}", options.cloud_topic,
                       m.getTime().toSec(), e.what()));
    }
    impl->messages.push_back(m);
    CloudRecord record{impl->messages.size() - 1,
                       cloud->header.stamp.isZero() ? m.getTime() : cloud->header.stamp,
                       cloud->header.frame_id, Eigen::Isometry3d::Identity()};
    impl->clouds.push_back(std::move(record));
  }
  if (impl->clouds.empty()) fail(fmt::format("no message on '{}'", options.cloud_topic));
  std::stable_sort(impl->clouds.begin(), impl->clouds.end(),
                   [](const CloudRecord& a, const CloudRecord& b) { return a.stamp < b.stamp; });

  std::vector<apps::TimedPose> poses;
  std::vector<std::string> names;
  const auto lookup = [&](const std::string& target, const std::string& source,
                          const CloudRecord& c, std::size_t k) {
    if (const std::optional<Eigen::Isometry3d> T = written.find(target, source, c.stamp)) return *T;
    try {
      return to_isometry(buffer.lookupTransform(target, source, c.stamp).transform);
    } catch (const tf2::TransformException& e) {
      fail(
          fmt::format("cloud {} on '{}' (stamp {:.9f} s): no transform from '{}' to '{}' at that "
                      "time: {}",
                      k, options.cloud_topic, c.stamp.toSec(), source, target, e.what()));
    }
    return Eigen::Isometry3d::Identity();  // not reached
  };
  for (std::size_t k = 0; k < impl->clouds.size(); ++k) {
    CloudRecord& c = impl->clouds[k];
    if (c.frame_id.empty()) {
      fail(fmt::format("cloud {} on '{}' (stamp {:.9f} s) has no header.frame_id", k,
                       options.cloud_topic, c.stamp.toSec()));
    }
    apps::TimedPose pose;
    pose.timestamp = (c.stamp - impl->clouds.front().stamp).toSec();
    pose.T_world_base = lookup(options.world_frame, options.base_frame, c, k);
    c.T_base_sensor = lookup(options.base_frame, c.frame_id, c, k);
    poses.push_back(pose);
    names.push_back(fmt::format("{}#{} ({:.9f} s)", options.cloud_topic, k, c.stamp.toSec()));
  }
  impl->T_base_sensor0 = impl->clouds.front().T_base_sensor;

  apps::DatasetDescription description;
  if (options.vehicle_file) {
    description.vehicle = apps::read_vehicle_yaml(*options.vehicle_file);
  } else if (!vehicle_text.empty()) {
    description.vehicle = apps::parse_vehicle_yaml(vehicle_text, name + ":" + kVehicleTopic);
  } else {
    fail(std::string("no vehicle description: the bag has no message on ") + kVehicleTopic +
         " (simulate --bag writes one); give one with --vehicle FILE (YAML with a vehicle: "
         "block as in dataset.yaml)");
  }
  description.sensor.T_base_sensor = impl->T_base_sensor0;
  apps::Dataset dataset = [&] {
    try {
      return apps::Dataset::from_frames(path, description, std::move(names), std::move(poses));
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
    return apps::Dataset::from_frames(path, description, {}, {});  // not reached
  }();
  return BagDataset(std::move(impl), std::move(dataset));
}

io::PointCloudData BagDataset::load_cloud(std::size_t k) const {
  const CloudRecord& c = impl_->clouds.at(k);
  const std::string what =
      fmt::format("{}: cloud {} on '{}' (stamp {:.9f} s)", impl_->path.string(), k,
                  impl_->cloud_topic, c.stamp.toSec());
  sensor_msgs::PointCloud2::ConstPtr cloud;
  try {
    cloud = impl_->messages.at(c.message).instantiate<sensor_msgs::PointCloud2>();
  } catch (const ros::Exception& e) {
    throw std::runtime_error(what + ": cannot be read: " + e.what());
  }
  io::PointCloudData data = to_point_cloud_data(view_of(*cloud, what));
  // Into the first cloud's sensor frame, which the dataset's T_base_sensor describes.
  if (!c.T_base_sensor.isApprox(impl_->T_base_sensor0, 0.0)) {
    const Eigen::Isometry3d T = impl_->T_base_sensor0.inverse() * c.T_base_sensor;
    for (Eigen::Vector3f& p : data.points) p = (T * p.cast<double>()).cast<float>();
  }
  return data;
}

}  // namespace undergrowth::ros1
