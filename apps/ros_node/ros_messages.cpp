// SPDX-License-Identifier: BSD-3-Clause
#include "ros_node/ros_messages.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <sensor_msgs/image_encodings.h>
#include <std_msgs/MultiArrayDimension.h>

namespace undergrowth::ros_node {
namespace {

void put_float(std::uint8_t* at, float v) {
  std::memcpy(at, &v, sizeof v);
}

}  // namespace

sensor_msgs::PointCloud2 map_cloud(const MapLayers& world, const std_msgs::Header& header) {
  static const char* const kFields[] = {"x", "y", "z", "std", "state", "count"};
  constexpr std::uint32_t kStep = 24;
  sensor_msgs::PointCloud2 cloud;
  cloud.header = header;
  for (std::uint32_t f = 0; f < 6; ++f) {
    sensor_msgs::PointField field;
    field.name = kFields[f];
    field.offset = 4 * f;
    field.datatype = sensor_msgs::PointField::FLOAT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  const Grid<float>& h = world.height;
  std::size_t n = 0;
  for (const float v : h.data) n += std::isfinite(v) ? 1 : 0;
  cloud.data.resize(n * kStep);
  std::uint8_t* at = cloud.data.data();
  for (int r = 0; r < h.rows(); ++r) {
    for (int c = 0; c < h.cols(); ++c) {
      const float z = h(r, c);
      if (!std::isfinite(z)) continue;
      const Position2 centre = h.geometry.cell_center({c, r});
      put_float(at + 0, static_cast<float>(centre.x()));
      put_float(at + 4, static_cast<float>(centre.y()));
      put_float(at + 8, z);
      put_float(at + 12, world.height_std(r, c));
      put_float(at + 16, static_cast<float>(world.state(r, c)));
      put_float(at + 20, world.observation_count(r, c));
      at += kStep;
    }
  }
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.is_bigendian = false;
  cloud.point_step = kStep;
  cloud.row_step = static_cast<std::uint32_t>(n * kStep);
  cloud.is_dense = true;
  return cloud;
}

sensor_msgs::Image layer_image(const Grid<float>& layer, const std_msgs::Header& header) {
  sensor_msgs::Image image;
  image.header = header;
  image.height = static_cast<std::uint32_t>(layer.rows());
  image.width = static_cast<std::uint32_t>(layer.cols());
  image.encoding = sensor_msgs::image_encodings::TYPE_32FC1;
  image.is_bigendian = 0;
  image.step = image.width * 4;
  image.data.resize(layer.data.size() * sizeof(float));
  if (!layer.data.empty()) std::memcpy(image.data.data(), layer.data.data(), image.data.size());
  return image;
}

nav_msgs::MapMetaData image_geometry(const GridGeometry& geometry, const ros::Time& stamp) {
  nav_msgs::MapMetaData meta;
  meta.map_load_time = stamp;
  meta.resolution = static_cast<float>(geometry.resolution);
  meta.width = static_cast<std::uint32_t>(geometry.cols);
  meta.height = static_cast<std::uint32_t>(geometry.rows);
  meta.origin.position.x = geometry.origin.x();
  meta.origin.position.y = geometry.origin.y();
  meta.origin.position.z = 0.0;
  meta.origin.orientation.w = 1.0;
  return meta;
}

std::vector<PathPose> path_poses(const nav_msgs::Path& path,
                                 const Eigen::Isometry3d& T_world_path) {
  const std::size_t n = path.poses.size();
  std::vector<PathPose> out(n);
  std::vector<bool> oriented(n, false);
  const Eigen::Quaterniond q_world_path(T_world_path.rotation());
  for (std::size_t i = 0; i < n; ++i) {
    const geometry_msgs::Pose& p = path.poses[i].pose;
    const Eigen::Vector3d position =
        T_world_path * Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
    out[i].position = position.head<2>();
    const Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
    if (std::abs(q.norm() - 1.0) < 0.1) {
      out[i].yaw = yaw_of(q_world_path * q);
      oriented[i] = true;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (oriented[i] || n < 2) continue;
    const std::size_t a = i + 1 < n ? i : i - 1;
    const Position2 d = out[a + 1].position - out[a].position;
    out[i].yaw = std::atan2(d.y(), d.x());
  }
  return out;
}

std_msgs::Float32MultiArray speed_profile(const SpeedLimitResult& result) {
  std_msgs::Float32MultiArray msg;
  const std::size_t n = result.s.size();
  std_msgs::MultiArrayDimension point;
  point.label = "point";
  point.size = static_cast<std::uint32_t>(n);
  point.stride = static_cast<std::uint32_t>(4 * n);
  std_msgs::MultiArrayDimension field;
  field.label = "field";
  field.size = 4;
  field.stride = 4;
  msg.layout.dim = {point, field};
  msg.layout.data_offset = 0;
  msg.data.resize(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    msg.data[4 * i + 0] = static_cast<float>(result.s[i]);
    msg.data[4 * i + 1] = static_cast<float>(result.x[i]);
    msg.data[4 * i + 2] = static_cast<float>(result.y[i]);
    msg.data[4 * i + 3] = static_cast<float>(result.profile[i]);
  }
  return msg;
}

std::string text_or_file(const std::string& value, const std::string& what) {
  if (value.empty() || value.find('\n') != std::string::npos) return value;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(value, ec)) {
    // One line of YAML parameters holds a ':'; anything else was meant as a file.
    if (value.find(':') != std::string::npos) return value;
    throw std::runtime_error(what + ": no such file: " + value);
  }
  std::ifstream in(value, std::ios::binary);
  if (!in) throw std::runtime_error(what + ": cannot read " + value);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace undergrowth::ros_node
