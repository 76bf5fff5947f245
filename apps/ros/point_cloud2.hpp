// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// sensor_msgs/PointCloud2 <-> the library: a cloud's x, y, z read in place through a
/// StridedPointView (undergrowth/traits/strided.hpp), and clouds written for bags and topics.
/// ROS-specific code stays in this thin layer (docs/ros.md).

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <sensor_msgs/PointCloud2.h>

#include "undergrowth/io/point_file.hpp"
#include "undergrowth/traits/strided.hpp"

namespace undergrowth::ros1 {

/// A view of `cloud`'s x, y, z fields, without copying: any field order and offset, any
/// point_step, FLOAT32 or FLOAT64 (all three the same), height x width points (rows without
/// padding: row_step == width * point_step, or height 1). NaN points stay in the view (the
/// estimator drops non-finite points). `what` names the cloud in messages (the bag and topic).
/// The view points into cloud.data: it lives as long as `cloud`.
/// @throws std::runtime_error "<what>: <problem>": a missing x/y/z field, another datatype
/// (named), mixed types, big-endian data, count != 1, a field past point_step, or data shorter
/// than the header declares.
StridedPointView view_of(const sensor_msgs::PointCloud2& cloud, const std::string& what);

/// The view's finite points, as float, with their count of dropped non-finite points (what a
/// dataset folder's point-file reader returns; origin zero).
io::PointCloudData to_point_cloud_data(const StridedPointView& view);

/// A PointCloud2 of `points` with float32 fields x, y, z (point_step 12, dense, one row).
sensor_msgs::PointCloud2 make_xyz_cloud(const std::vector<Eigen::Vector3f>& points);

}  // namespace undergrowth::ros1
