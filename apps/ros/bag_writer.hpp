// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A dataset folder of sensor-frame clouds written as a ROS 1 bag (`simulate --bag`): each frame
/// a sensor_msgs/PointCloud2 (float32 x, y, z, as in the folder's files) stamped with its pose's
/// time, a /tf message world <- base at the same stamp (the poses.txt quaternion as written), one
/// /tf_static message base <- sensor, and the vehicle description on /undergrowth/vehicle. The
/// ground truth is not written (a bag has no place for it). Stamps are kBagEpochSeconds plus the
/// poses' times (to the nanosecond); `run` on a bag measures time from its first cloud's stamp, so
/// it sees the folder's times again.

#include <filesystem>
#include <string>

#include "dataset/dataset.hpp"

namespace undergrowth::ros1 {

/// The stamp [s since 1970] of a dataset's time 0 in a written bag (2023-11-14 22:13:20 UTC).
inline constexpr int kBagEpochSeconds = 1700000000;

struct BagWriteOptions {
  std::string cloud_topic = "/points";
  std::string world_frame = "odom";
  std::string base_frame = "base_link";
  std::string sensor_frame = "sensor";
};

/// Writes `dataset` (a folder: sensor type points, frame sensor) to `bag` atomically (a temporary
/// file in the same folder, renamed at the end).
/// @throws std::runtime_error naming the file (cannot write, or a dataset of another kind).
void write_bag(const apps::Dataset& dataset,
               const std::filesystem::path& bag,
               const BagWriteOptions& options = {});

}  // namespace undergrowth::ros1
