// SPDX-License-Identifier: BSD-3-Clause
// The ROS side of tests/ros/node_replay_test.sh: plays a bag to a running undergrowth_node (paced
// mode), waits until the node has processed every cloud, and checks
//   1. the node's maps against `run`'s ground.tif and ground_std.tif on the same bag: the node's
//      final window, cell by cell at the map points' world positions, and every map it published
//      stitched by run's rule (GlobalGroundMap::paint: a cell keeps the value painted with the
//      largest observation count, ties to the later) against the whole raster;
//   2. the node's diagnostics: nothing dropped, skipped or failed;
//   3. the ~height image on ~image_geometry holds the last map's heights;
//   4. a path published on ~path gets a speed command and a speed profile.
// With `live` (the node in live mode, updates slower than the clouds): instead of 1 and 2, the
// node dropped clouds, counted them (processed + dropped + skipped = received), and still maps.
// Usage: replay_check BAG RUN_DIR NODE_NAME [live]. Exit 0 when all hold, 1 otherwise (with a
// message).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float32.h>
#include <std_msgs/Float32MultiArray.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include "dataset/raster.hpp"
#include "ros/ros_pose.hpp"
#include "undergrowth/grid/grid.hpp"

namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error(what);
}

// Polls `done` until it holds or `seconds` pass (false then).
bool wait_for(const std::function<bool()>& done, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline || !ros::ok()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

float field_at(const sensor_msgs::PointCloud2& cloud, std::size_t i, std::uint32_t offset) {
  float v = 0.0F;
  std::memcpy(&v, cloud.data.data() + i * cloud.point_step + offset, sizeof v);
  return v;
}

std::uint32_t offset_of(const sensor_msgs::PointCloud2& cloud, const std::string& name) {
  for (const sensor_msgs::PointField& f : cloud.fields) {
    if (f.name == name) {
      if (f.datatype != sensor_msgs::PointField::FLOAT32)
        fail("map field " + name + " not float32");
      return f.offset;
    }
  }
  fail("the map has no field " + name);
}

struct Received {
  std::mutex mutex;
  sensor_msgs::PointCloud2::ConstPtr map;
  std::vector<sensor_msgs::PointCloud2::ConstPtr> maps;  // every one, in arrival order
  std::map<std::string, std::string> diagnostics;        // the node's key-values
  std::size_t speed_commands = 0;
  float speed = std::numeric_limits<float>::quiet_NaN();
  std_msgs::Float32MultiArray::ConstPtr profile;
  sensor_msgs::Image::ConstPtr height;       // ~publish_images
  nav_msgs::MapMetaData::ConstPtr geometry;  // its latched geometry
};

std::size_t count_of(Received& r, const std::string& key) {
  const std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.diagnostics.find(key);
  return it == r.diagnostics.end() ? 0 : std::stoul(it->second);
}

// 1. The node's maps against run's rasters (paced mode).
void compare_maps(Received& got, const fs::path& run_dir, std::size_t clouds) {
  std::vector<sensor_msgs::PointCloud2::ConstPtr> maps;
  {
    const std::lock_guard<std::mutex> lock(got.mutex);
    maps = got.maps;
  }
  const undergrowth::GridGeometry g = undergrowth::apps::read_grid_yaml(run_dir / "ground.yaml");
  const undergrowth::Grid<float> ground =
      undergrowth::apps::read_raster_tif(run_dir / "ground.tif", g.origin, g.resolution);
  const undergrowth::Grid<float> ground_std =
      undergrowth::apps::read_raster_tif(run_dir / "ground_std.tif", g.origin, g.resolution);
  // Within float precision (the same float computation gives the same bits).
  const auto same = [](double a, double b, double tol) {
    return (std::isnan(a) && std::isnan(b)) || std::abs(a - b) <= tol;
  };
  const auto describe = [](const char* what, const undergrowth::CellIndex& c, double z, double sd,
                           double run_z, double run_sd) {
    std::printf("%s cell (col %d, row %d): node z %.7f std %.7f, run z %.7f std %.7f\n", what,
                c.col, c.row, z, sd, run_z, run_sd);
  };

  // 1a. The final window, cell by cell. A cell whose final observation count is below one an
  // earlier window had there keeps that earlier estimate in run's raster (the stitching rule);
  // those are left to 1b.
  undergrowth::Grid<float> painted = undergrowth::make_unknown_grid<float>(g);
  undergrowth::Grid<float> painted_std = undergrowth::make_unknown_grid<float>(g);
  undergrowth::Grid<float> painted_count(g, 0.0F);
  std::size_t compared = 0, mismatched = 0, superseded = 0;
  double worst = 0.0;
  for (std::size_t m = 0; m < maps.size(); ++m) {
    const sensor_msgs::PointCloud2& cloud = *maps[m];
    const std::uint32_t ox = offset_of(cloud, "x"), oy = offset_of(cloud, "y"),
                        oz = offset_of(cloud, "z"), os = offset_of(cloud, "std"),
                        oc = offset_of(cloud, "count");
    offset_of(cloud, "state");
    const bool last = m + 1 == maps.size();
    const std::size_t n = std::size_t{cloud.width} * cloud.height;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d p(field_at(cloud, i, ox), field_at(cloud, i, oy));
      const auto cell = g.cell_of(p);
      if (!cell) {
        fail("map point outside run's raster: x " + std::to_string(p.x()) + ", y " +
             std::to_string(p.y()));
      }
      const float z = field_at(cloud, i, oz), sd = field_at(cloud, i, os),
                  count = field_at(cloud, i, oc);
      const bool paints = count >= painted_count.at(*cell);
      if (paints) {
        painted.at(*cell) = z;
        painted_std.at(*cell) = sd;
        painted_count.at(*cell) = count;
      }
      if (!last) continue;
      if (!paints) {
        ++superseded;
        continue;
      }
      ++compared;
      const double dz = std::abs(static_cast<double>(z) - ground.at(*cell));
      if (std::isfinite(dz)) worst = std::max(worst, dz);
      if (!same(z, ground.at(*cell), 1e-5) || !same(sd, ground_std.at(*cell), 1e-6)) {
        if (mismatched < 5)
          describe("final window", *cell, z, sd, ground.at(*cell), ground_std.at(*cell));
        ++mismatched;
      }
    }
  }
  std::printf(
      "final window: %zu cells compared with run's ground.tif, %zu differ (largest |dz| "
      "%.3g m); %zu cells hold an earlier window's estimate there\n",
      compared, mismatched, worst, superseded);
  if (compared < 100) fail("the node's final map has only " + std::to_string(compared) + " cells");
  if (mismatched > 0)
    fail(std::to_string(mismatched) + " cells of the final window differ from run's");

  // 1b. Every map, stitched, against the whole raster (needs every map: one per cloud).
  if (maps.size() != clouds) {
    fail("received " + std::to_string(maps.size()) + " maps for " + std::to_string(clouds) +
         " clouds (a map per processed cloud expected)");
  }
  std::size_t cells = 0, differ = 0;
  for (std::size_t i = 0; i < ground.data.size(); ++i) {
    if (std::isnan(ground.data[i]) && std::isnan(painted.data[i])) continue;
    ++cells;
    if (!same(painted.data[i], ground.data[i], 1e-5) ||
        !same(painted_std.data[i], ground_std.data[i], 1e-6)) {
      if (differ < 5) {
        describe("stitched", g.cell_at(i), painted.data[i], painted_std.data[i], ground.data[i],
                 ground_std.data[i]);
      }
      ++differ;
    }
  }
  std::printf("stitched maps: %zu cells of run's raster compared, %zu differ\n", cells, differ);
  if (differ > 0) fail(std::to_string(differ) + " cells of the stitched maps differ from run's");
}

// The ~height image (32FC1, row 0 at the minimum y) on its latched geometry holds the last map's
// heights at the map points' cells.
void check_images(Received& got, const ros::Time& last_stamp) {
  if (!wait_for(
          [&] {
            const std::lock_guard<std::mutex> lock(got.mutex);
            return got.height && got.height->header.stamp == last_stamp && got.geometry;
          },
          10.0)) {
    fail("no height image stamped with the last cloud's stamp, or no image geometry");
  }
  const std::lock_guard<std::mutex> lock(got.mutex);
  const sensor_msgs::Image& image = *got.height;
  const nav_msgs::MapMetaData& meta = *got.geometry;
  if (image.encoding != "32FC1" || image.width != meta.width || image.height != meta.height ||
      image.step != 4 * image.width ||
      image.data.size() != std::size_t{image.step} * image.height) {
    fail("height image: " + image.encoding + " " + std::to_string(image.width) + " x " +
         std::to_string(image.height) + " on a geometry of " + std::to_string(meta.width) + " x " +
         std::to_string(meta.height));
  }
  const sensor_msgs::PointCloud2& map = *got.map;
  const std::uint32_t ox = offset_of(map, "x"), oy = offset_of(map, "y"), oz = offset_of(map, "z");
  const std::size_t n = std::size_t{map.width} * map.height;
  const double res = static_cast<double>(meta.resolution);
  for (std::size_t i = 0; i < n; ++i) {
    const double col = std::floor((field_at(map, i, ox) - meta.origin.position.x) / res);
    const double row = std::floor((field_at(map, i, oy) - meta.origin.position.y) / res);
    if (!(col >= 0 && row >= 0 && col < image.width && row < image.height)) {
      fail("a map point outside the height image");
    }
    float v = 0.0F;
    std::memcpy(&v,
                image.data.data() + static_cast<std::size_t>(row) * image.step +
                    4 * static_cast<std::size_t>(col),
                sizeof v);
    if (!(v == field_at(map, i, oz))) fail("the height image differs from the map");
  }
  std::printf("height image: %u x %u, equal to the map at its %zu cells\n", image.width,
              image.height, n);
}

int check(const fs::path& bag_file, const fs::path& run_dir, const std::string& node, bool live) {
  ros::NodeHandle nh;
  Received got;
  ros::Subscriber map_sub = nh.subscribe<sensor_msgs::PointCloud2>(
      node + "/map", 100000, [&](const sensor_msgs::PointCloud2::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(got.mutex);
        got.map = m;
        got.maps.push_back(m);
      });
  ros::Subscriber diag_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
        for (const diagnostic_msgs::DiagnosticStatus& s : m->status) {
          if (s.name.rfind(node, 0) != 0) continue;
          const std::lock_guard<std::mutex> lock(got.mutex);
          for (const diagnostic_msgs::KeyValue& kv : s.values) got.diagnostics[kv.key] = kv.value;
        }
      });
  ros::Subscriber speed_sub = nh.subscribe<std_msgs::Float32>(
      node + "/speed_command", 10, [&](const std_msgs::Float32::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(got.mutex);
        ++got.speed_commands;
        got.speed = m->data;
      });
  ros::Subscriber profile_sub = nh.subscribe<std_msgs::Float32MultiArray>(
      node + "/speed_profile", 10, [&](const std_msgs::Float32MultiArray::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(got.mutex);
        got.profile = m;
      });
  ros::Subscriber height_sub = nh.subscribe<sensor_msgs::Image>(
      node + "/height", 10, [&](const sensor_msgs::Image::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(got.mutex);
        got.height = m;
      });
  ros::Subscriber geometry_sub = nh.subscribe<nav_msgs::MapMetaData>(
      node + "/image_geometry", 10, [&](const nav_msgs::MapMetaData::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(got.mutex);
        got.geometry = m;
      });
  ros::AsyncSpinner spinner(2);
  spinner.start();

  // The bag: the latched topics first, then /tf and the clouds in bag order.
  rosbag::Bag bag(bag_file.string(), rosbag::bagmode::Read);
  rosbag::View view(bag);
  tf2_msgs::TFMessage statics;
  std_msgs::String vehicle;
  std::vector<rosbag::MessageInstance> stream;
  std::size_t clouds = 0;
  ros::Time last_stamp;
  geometry_msgs::TransformStamped last_base;
  for (const rosbag::MessageInstance& m : view) {
    if (m.getTopic() == "/tf_static") {
      for (const auto& t : m.instantiate<tf2_msgs::TFMessage>()->transforms) {
        statics.transforms.push_back(t);
      }
    } else if (m.getTopic() == "/undergrowth/vehicle") {
      vehicle = *m.instantiate<std_msgs::String>();
    } else if (m.getTopic() == "/tf") {
      stream.push_back(m);
      for (const auto& t : m.instantiate<tf2_msgs::TFMessage>()->transforms) last_base = t;
    } else if (m.getTopic() == "/points") {
      stream.push_back(m);
      ++clouds;
      last_stamp = std::max(last_stamp, m.instantiate<sensor_msgs::PointCloud2>()->header.stamp);
    }
  }
  if (clouds == 0) fail(bag_file.string() + ": no cloud on /points");

  ros::Publisher static_pub = nh.advertise<tf2_msgs::TFMessage>("/tf_static", 1, true);
  ros::Publisher vehicle_pub = nh.advertise<std_msgs::String>("/undergrowth/vehicle", 1, true);
  ros::Publisher tf_pub = nh.advertise<tf2_msgs::TFMessage>("/tf", 100000);
  ros::Publisher points_pub = nh.advertise<sensor_msgs::PointCloud2>("/points", 100000);
  ros::Publisher path_pub = nh.advertise<nav_msgs::Path>(node + "/path", 1, true);
  static_pub.publish(statics);
  vehicle_pub.publish(vehicle);
  if (!wait_for(
          [&] {
            return points_pub.getNumSubscribers() > 0 && tf_pub.getNumSubscribers() > 0 &&
                   static_pub.getNumSubscribers() > 0 && vehicle_pub.getNumSubscribers() > 0 &&
                   map_sub.getNumPublishers() > 0 && diag_sub.getNumPublishers() > 0;
          },
          30.0)) {
    fail("the node did not connect within 30 s (subscribers: /points " +
         std::to_string(points_pub.getNumSubscribers()) + ", /tf " +
         std::to_string(tf_pub.getNumSubscribers()) + ")");
  }
  std::printf("playing %zu clouds (%zu messages) from %s\n", clouds, stream.size(),
              bag_file.c_str());
  for (const rosbag::MessageInstance& m : stream) {
    if (m.getTopic() == "/tf") {
      tf_pub.publish(m.instantiate<tf2_msgs::TFMessage>());
    } else {
      points_pub.publish(m.instantiate<sensor_msgs::PointCloud2>());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }

  if (live) {
    // Live: the node drops clouds it cannot keep up with, counts them, and still maps.
    const auto settled = [&] {
      return count_of(got, "frames_waiting") == 0 &&
             count_of(got, "frames_processed") + count_of(got, "frames_dropped") +
                     count_of(got, "frames_without_tf") + count_of(got, "frames_failed") ==
                 count_of(got, "frames_received") &&
             count_of(got, "frames_received") > 0;
    };
    // Settled twice, a diagnostics period apart (a cloud may still be on its way).
    if (!wait_for(settled, 60.0) ||
        (std::this_thread::sleep_for(std::chrono::milliseconds(1500)), !wait_for(settled, 60.0))) {
      fail("the node's counts did not settle within 60 s");
    }
    const std::size_t received = count_of(got, "frames_received");
    const std::size_t dropped = count_of(got, "frames_dropped");
    const std::size_t processed = count_of(got, "frames_processed");
    std::printf("live: %zu clouds sent, %zu received, %zu processed, %zu dropped\n", clouds,
                received, processed, dropped);
    if (received > clouds) fail("diagnostics: more clouds received than sent");
    if (dropped == 0)
      fail("live mode dropped no cloud although the updates are slower than the clouds");
    if (processed == 0) fail("live mode processed no cloud");
    const std::lock_guard<std::mutex> lock(got.mutex);
    if (!got.map) fail("no map");
  } else {
    // Paced: the node processes every cloud, however slowly.
    if (!wait_for([&] { return count_of(got, "frames_processed") >= clouds; }, 90.0)) {
      fail("the node processed " + std::to_string(count_of(got, "frames_processed")) + " of " +
           std::to_string(clouds) + " clouds within 90 s (received " +
           std::to_string(count_of(got, "frames_received")) + ", without tf " +
           std::to_string(count_of(got, "frames_without_tf")) + ", failed " +
           std::to_string(count_of(got, "frames_failed")) + ")");
    }
    if (!wait_for(
            [&] {
              const std::lock_guard<std::mutex> lock(got.mutex);
              return got.map && got.map->header.stamp == last_stamp;
            },
            10.0)) {
      fail("no map stamped with the last cloud's stamp");
    }
    for (const char* key : {"frames_dropped", "frames_without_tf", "frames_failed"}) {
      if (count_of(got, key) != 0) {
        fail(std::string("diagnostics: ") + key + " = " + std::to_string(count_of(got, key)));
      }
    }
    if (count_of(got, "frames_received") != clouds) fail("diagnostics: frames_received != clouds");
  }

  if (!live) {
    compare_maps(got, run_dir, clouds);
    check_images(got, last_stamp);
  }

  // 4. A path from the last base pose, 8 m straight ahead: a speed command comes back.
  const Eigen::Isometry3d T = undergrowth::ros1::to_isometry(last_base.transform);
  const Eigen::Vector3d ahead = T.linear().col(0);
  nav_msgs::Path path;
  path.header.frame_id = last_base.header.frame_id;
  path.header.stamp = last_stamp;
  for (int i = 0; i <= 16; ++i) {
    geometry_msgs::PoseStamped p;
    p.header = path.header;
    p.pose.position.x = T.translation().x() + 0.5 * i * ahead.x();
    p.pose.position.y = T.translation().y() + 0.5 * i * ahead.y();
    p.pose.orientation = last_base.transform.rotation;
    path.poses.push_back(p);
  }
  std::size_t before = 0;
  {
    const std::lock_guard<std::mutex> lock(got.mutex);
    before = got.speed_commands;
  }
  path_pub.publish(path);
  if (!wait_for(
          [&] {
            const std::lock_guard<std::mutex> lock(got.mutex);
            return got.speed_commands > before && got.profile;
          },
          10.0)) {
    fail("no speed command within 10 s of publishing a path");
  }
  const std::lock_guard<std::mutex> lock(got.mutex);
  std::printf("speed command %.3f m/s, profile of %zu points\n", static_cast<double>(got.speed),
              got.profile->data.size() / 4);
  if (!(got.speed >= 0.0F && got.speed <= 3.0F)) fail("speed command outside [0, v_cap]");
  if (got.profile->layout.dim.size() != 2 || got.profile->layout.dim[1].size != 4 ||
      got.profile->data.size() != 4 * std::size_t{got.profile->layout.dim[0].size} ||
      got.profile->data.size() < 8) {
    fail("malformed speed profile");
  }
  std::printf("node replay: OK\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "undergrowth_replay_check", ros::init_options::NoSigintHandler);
  const bool live = argc == 5 && std::string(argv[4]) == "live";
  if (argc != 4 && !live) {
    std::fprintf(stderr, "usage: replay_check BAG RUN_DIR NODE_NAME [live]\n");
    return 2;
  }
  if (!wait_for([] { return ros::master::check(); }, 30.0)) {
    std::fprintf(stderr, "replay_check: no ROS master at %s\n", ros::master::getURI().c_str());
    return 1;
  }
  int rc = 1;
  try {
    rc = check(argv[1], argv[2], argv[3], live);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay_check: FAILED: %s\n", e.what());
    rc = 1;
  }
  ros::shutdown();
  return rc;
}
