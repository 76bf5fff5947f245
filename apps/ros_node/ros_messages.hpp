// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The node's ROS 1 messages from and to GroundMapper's types (docs/ros.md). Every x, y, z is in
/// the map's world frame (header.frame_id) [m].

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/Path.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float32MultiArray.h>
#include <std_msgs/Header.h>

#include "ros_node/ground_mapper.hpp"

namespace undergrowth::ros_node {

/// The map as RViz shows it: one point per cell with a finite height, at the cell centre, with
/// float32 fields x, y, z (height), std, state (GroundState as a number), count (observation
/// weight); point_step 24, one row, dense. Cells in row-major order (row 0 = minimum y).
sensor_msgs::PointCloud2 map_cloud(const MapLayers& world, const std_msgs::Header& header);

/// One float layer as a 32FC1 image: width = cols, height = rows, image row r = grid row r (row 0
/// at the MINIMUM y, unlike a camera image), NaN = unknown; little-endian.
sensor_msgs::Image layer_image(const Grid<float>& layer, const std_msgs::Header& header);

/// The images' geometry: resolution, width (cols), height (rows), origin = world x, y of the
/// outer corner of cell (0, 0) (identity orientation), map_load_time = `stamp`.
nav_msgs::MapMetaData image_geometry(const GridGeometry& geometry, const ros::Time& stamp);

/// The path's poses in the world frame (T_world_path maps the path's frame into it): x, y, and
/// the yaw of each orientation; a pose without a valid quaternion (norm far from 1, e.g. all
/// zero) takes the heading of its segment to the next pose (the last: from the previous one).
std::vector<PathPose> path_poses(const nav_msgs::Path& path, const Eigen::Isometry3d& T_world_path);

/// A speed profile as a 2-D array: dim[0] "point" (n base-path points every ds), dim[1] "field"
/// (4: s [m] from the path's first pose, world x [m], world y [m], speed [m/s] after the braking
/// and acceleration passes). Row-major: data[4 i + k].
std_msgs::Float32MultiArray speed_profile(const SpeedLimitResult& result);

/// A parameter that is YAML text or the path of a YAML file: a one-line value that names an
/// existing file is read; other one-line values are YAML when they hold a ':', else a missing
/// file; values of several lines (and "") are the text itself. `what` names the parameter.
/// @throws std::runtime_error naming `what` and the file when it is missing or unreadable.
std::string text_or_file(const std::string& value, const std::string& what);

}  // namespace undergrowth::ros_node
