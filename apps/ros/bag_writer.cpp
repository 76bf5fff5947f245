// SPDX-License-Identifier: BSD-3-Clause
#include "ros/bag_writer.hpp"

#include <stdexcept>

#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include "dataset/atomic_file.hpp"
#include "ros/bag_dataset.hpp"
#include "ros/point_cloud2.hpp"
#include "ros/ros_pose.hpp"

namespace undergrowth::ros1 {
namespace fs = std::filesystem;

namespace {
const ros::Time kBagEpoch(kBagEpochSeconds, 0);
}  // namespace

void write_bag(const apps::Dataset& dataset, const fs::path& bag, const BagWriteOptions& options) {
  if (dataset.is_stereo() || dataset.is_world_frame()) {
    throw std::runtime_error(
        dataset.root().string() +
        ": only datasets of sensor-frame point clouds can be written as a bag");
  }
  // The quaternions as poses.txt holds them: the bag's poses read back to the same matrices.
  const std::vector<apps::TumRecord> records = apps::read_tum_records(dataset.root() / "poses.txt");
  if (records.size() != dataset.num_frames()) {
    throw std::runtime_error((dataset.root() / "poses.txt").string() + ": " +
                             std::to_string(records.size()) + " poses for " +
                             std::to_string(dataset.num_frames()) + " frames");
  }
  apps::write_file_atomically(bag, [&](const fs::path& tmp) {
    rosbag::Bag out;
    try {
      out.open(tmp.string(), rosbag::bagmode::Write);
      // Stamps: a fixed epoch plus the poses' times (ROS reserves stamp 0 for "latest").
      const auto stamp_of = [](double t) {
        return kBagEpoch + ros::Duration(t);
      };
      const ros::Time start = stamp_of(records.front().timestamp);

      std_msgs::String vehicle;
      vehicle.data = apps::vehicle_yaml(dataset.description().vehicle);
      out.write(kVehicleTopic, start, vehicle);

      tf2_msgs::TFMessage statics;
      geometry_msgs::TransformStamped base_sensor;
      base_sensor.header.stamp = start;
      base_sensor.header.frame_id = options.base_frame;
      base_sensor.child_frame_id = options.sensor_frame;
      base_sensor.transform = to_transform(dataset.description().sensor.T_base_sensor);
      statics.transforms.push_back(base_sensor);
      out.write("/tf_static", start, statics);

      for (std::size_t k = 0; k < records.size(); ++k) {
        const apps::TumRecord& r = records[k];
        const ros::Time stamp = stamp_of(r.timestamp);
        tf2_msgs::TFMessage tf;
        geometry_msgs::TransformStamped world_base;
        world_base.header.stamp = stamp;
        world_base.header.frame_id = options.world_frame;
        world_base.child_frame_id = options.base_frame;
        world_base.transform = to_transform(r.translation, r.rotation);
        tf.transforms.push_back(world_base);
        out.write("/tf", stamp, tf);

        const io::PointCloudData points = dataset.load_cloud(k);
        if (points.origin != Eigen::Vector3d::Zero()) {
          throw std::runtime_error(dataset.cloud_path(k).string() +
                                   ": a cloud with an offset origin cannot be written as float "
                                   "PointCloud2 points");
        }
        sensor_msgs::PointCloud2 cloud = make_xyz_cloud(points.points);
        cloud.header.stamp = stamp;
        cloud.header.seq = static_cast<std::uint32_t>(k);
        cloud.header.frame_id = options.sensor_frame;
        out.write(options.cloud_topic, stamp, cloud);
      }
      out.close();
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error(bag.string() + ": cannot write the bag: " + e.what());
    }
  });
}

}  // namespace undergrowth::ros1
