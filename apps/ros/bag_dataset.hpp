// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A ROS 1 bag file as `undergrowth run`'s input (docs/ros.md): the sensor_msgs/PointCloud2
/// messages of one topic are the frames, in header-stamp order; each frame's T_world_base is the
/// tf2 transform world <- base at the cloud's stamp, from the bag's /tf and /tf_static (or from a
/// nav_msgs/Odometry topic: header.frame_id <- child_frame_id); T_base_sensor is base <- the
/// cloud's frame_id at its stamp. A transform the bag holds between exactly those two frames at
/// exactly that stamp (or static) is used as written; any other is tf2's (chained, interpolated).
/// Frame times [s] are measured from the first cloud's stamp (in
/// integer nanoseconds, then double: no rounding at today's 1.7e9 s). The vehicle is the --vehicle
/// file's, else the bag's latched std_msgs/String on /undergrowth/vehicle (a dataset.yaml
/// `vehicle:` block). Clouds are read one at a time, on demand. Every error names the bag file.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "dataset/dataset.hpp"
#include "undergrowth/io/point_file.hpp"

namespace undergrowth::ros1 {

/// The topic on which `simulate --bag` stores, and `run` finds, the vehicle description.
inline constexpr const char* kVehicleTopic = "/undergrowth/vehicle";

/// Where a bag's frames and poses come from (run's --cloud-topic, --world-frame, ...).
struct BagInputOptions {
  std::string cloud_topic;               ///< PointCloud2 topic; required.
  std::string world_frame = "odom";      ///< The map's frame.
  std::string base_frame = "base_link";  ///< The vehicle's base frame (its wheels' frame).
  std::string odom_topic;                ///< nav_msgs/Odometry topic; empty: /tf only.
  std::optional<std::filesystem::path> vehicle_file;  ///< --vehicle: YAML with a vehicle block.
};

/// An opened bag: an apps::Dataset of its frames (poses, vehicle, T_base_sensor; root() is the
/// bag file), and its clouds.
class BagDataset {
 public:
  /// Reads the bag's index, its transforms (all of them; a tf2 buffer as long as the bag) and
  /// every cloud's header, and checks each cloud's transforms.
  /// @throws std::runtime_error "<bag>: <problem>": not a bag; the cloud topic absent (the bag's
  /// topics listed) or not PointCloud2; no cloud; a transform missing at a cloud's stamp (both
  /// frames and the stamp named); no vehicle description.
  static BagDataset open(const std::filesystem::path& bag, const BagInputOptions& options);

  [[nodiscard]] const apps::Dataset& dataset() const noexcept { return dataset_; }
  /// Frame k's finite points in the first cloud's sensor frame (a later cloud in another frame,
  /// or with another base <- sensor transform, is moved into it), float as in the message.
  /// @throws std::runtime_error naming the bag, the topic and the frame (unsupported fields).
  [[nodiscard]] io::PointCloudData load_cloud(std::size_t k) const;

  ~BagDataset();
  BagDataset(BagDataset&&) noexcept;
  BagDataset& operator=(BagDataset&&) noexcept;
  BagDataset(const BagDataset&) = delete;
  BagDataset& operator=(const BagDataset&) = delete;

 private:
  struct Impl;
  explicit BagDataset(std::unique_ptr<Impl> impl, apps::Dataset dataset);
  std::unique_ptr<Impl> impl_;
  apps::Dataset dataset_;
};

/// True when `path` names a bag file (extension .bag, case-insensitive).
[[nodiscard]] bool is_bag_file(const std::filesystem::path& path);

}  // namespace undergrowth::ros1
