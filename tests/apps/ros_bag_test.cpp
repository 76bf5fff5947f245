// SPDX-License-Identifier: BSD-3-Clause
// ROS 1 bags as input and output (apps/ros): PointCloud2 views against a brute-force reading of
// the bytes, a dataset folder through write_bag() and BagDataset::open() unchanged, and every
// documented error naming the bag.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include "dataset/dataset.hpp"
#include "ros/bag_dataset.hpp"
#include "ros/bag_writer.hpp"
#include "ros/point_cloud2.hpp"
#include "ros/ros_pose.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/vehicle.hpp"

namespace fs = std::filesystem;
namespace ua = undergrowth::apps;
namespace ur = undergrowth::ros1;
using Catch::Matchers::Contains;
using undergrowth::testing::TempDir;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using PF = sensor_msgs::PointField;

// A cloud with x, y, z of `type` at offsets 16, 0, 8 (x last in memory), `step` bytes per point
// and an intensity field between, from `points` (NaN allowed).
sensor_msgs::PointCloud2 strided_cloud(const std::vector<Eigen::Vector3d>& points,
                                       std::uint8_t type,
                                       std::uint32_t step) {
  sensor_msgs::PointCloud2 c;
  const std::uint32_t w = type == PF::FLOAT32 ? 4 : 8;
  const std::uint32_t offsets[3] = {2 * w + 4, 0, w};
  for (int a = 0; a < 3; ++a) {
    PF f;
    f.name = std::string(1, static_cast<char>('x' + a));
    f.offset = offsets[a];
    f.datatype = type;
    f.count = 1;
    c.fields.push_back(f);
  }
  PF intensity;
  intensity.name = "intensity";
  intensity.offset = 2 * w;
  intensity.datatype = PF::UINT16;
  intensity.count = 1;
  c.fields.push_back(intensity);
  c.height = 1;
  c.width = static_cast<std::uint32_t>(points.size());
  c.point_step = step;
  c.row_step = step * c.width;
  c.data.assign(points.size() * step, 0xAB);
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      std::uint8_t* at = c.data.data() + i * step + offsets[a];
      if (type == PF::FLOAT32) {
        const float v = static_cast<float>(points[i][a]);
        std::memcpy(at, &v, 4);
      } else {
        const double v = points[i][a];
        std::memcpy(at, &v, 8);
      }
    }
  }
  return c;
}

std::vector<Eigen::Vector3d> random_points(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  std::vector<Eigen::Vector3d> p(n);
  for (Eigen::Vector3d& q : p) q = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return p;
}

// A small dataset folder of sensor-frame clouds with a rotating, climbing base.
ua::Dataset write_folder(const fs::path& dir, std::size_t frames) {
  ua::DatasetDescription d;
  d.vehicle = undergrowth::example_vehicle();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(-1.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.9, 0.375, 1.55);
  d.sensor.T_base_sensor = T;
  ua::DatasetWriter writer(dir, d);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-3.0F, 3.0F);
  for (std::size_t k = 0; k < frames; ++k) {
    ua::TimedPose pose;
    pose.timestamp = 0.1 * static_cast<double>(k);
    pose.T_world_base.linear() =
        Eigen::AngleAxisd(0.05 * static_cast<double>(k), Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
    pose.T_world_base.translation() = Eigen::Vector3d(0.3 * static_cast<double>(k), 0.01, 0.02);
    std::vector<Eigen::Vector3f> points(200);
    for (Eigen::Vector3f& p : points) p = Eigen::Vector3f(u(rng), u(rng), u(rng) + 5.0F);
    writer.add_cloud_frame(pose, points);
  }
  writer.finish();
  return ua::Dataset::open(dir);
}

geometry_msgs::TransformStamped stamped(const std::string& parent,
                                        const std::string& child,
                                        const ros::Time& t,
                                        const Eigen::Isometry3d& T) {
  geometry_msgs::TransformStamped s;
  s.header.stamp = t;
  s.header.frame_id = parent;
  s.child_frame_id = child;
  s.transform = ur::to_transform(T);
  return s;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("view_of(PointCloud2): any offsets, stride and float type read the bytes in place") {
  const std::vector<Eigen::Vector3d> points = random_points(57, 3);
  for (const std::uint8_t type : {PF::FLOAT32, PF::FLOAT64}) {
    for (const std::uint32_t step : {type == PF::FLOAT32 ? 16U : 28U, 48U}) {
      CAPTURE(int(type), step);
      const sensor_msgs::PointCloud2 cloud = strided_cloud(points, type, step);
      const undergrowth::StridedPointView view = ur::view_of(cloud, "test");
      REQUIRE(view.count == points.size());
      CHECK(view.data == cloud.data.data());  // no copy
      for (std::size_t i = 0; i < points.size(); ++i) {
        const Eigen::Vector3d p =
            undergrowth::traits::PointSource<undergrowth::StridedPointView>::point(view, i);
        CAPTURE(i);
        if (type == PF::FLOAT32) {
          const Eigen::Vector3f stored = points[i].cast<float>();
          REQUIRE(p.cast<float>() == stored);
        } else {
          REQUIRE(p == points[i]);
        }
      }
    }
  }
}

TEST_CASE("to_point_cloud_data drops and counts NaN points, keeps the rest in order") {
  std::vector<Eigen::Vector3d> points = random_points(10, 4);
  points[2].x() = kNaN;
  points[7].z() = std::numeric_limits<double>::infinity();
  const sensor_msgs::PointCloud2 cloud = strided_cloud(points, PF::FLOAT64, 40);
  const undergrowth::io::PointCloudData data = ur::to_point_cloud_data(ur::view_of(cloud, "c"));
  CHECK(data.dropped_non_finite == 2);
  REQUIRE(data.points.size() == 8);
  CHECK(data.points[2] == points[3].cast<float>());
  CHECK(data.points[7] == points[9].cast<float>());
}

TEST_CASE("view_of rejects layouts it cannot read, naming the cloud and the problem") {
  const std::vector<Eigen::Vector3d> points = random_points(5, 5);
  sensor_msgs::PointCloud2 c = strided_cloud(points, PF::FLOAT32, 16);
  SECTION("a missing field") {
    c.fields.erase(c.fields.begin() + 1);
    CHECK_THROWS_WITH(ur::view_of(c, "bag.bag: cloud 3"),
                      Contains("bag.bag: cloud 3") && Contains("no field 'y'"));
  }
  SECTION("an integer coordinate type") {
    c.fields[2].datatype = PF::INT16;
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("field 'z' is INT16") && Contains("FLOAT32"));
  }
  SECTION("mixed float types") {
    c.fields[1].datatype = PF::FLOAT64;
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("different datatypes"));
  }
  SECTION("big-endian data") {
    c.is_bigendian = true;
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("big-endian"));
  }
  SECTION("fewer bytes than the header declares") {
    c.data.resize(c.data.size() - 1);
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("declares 5 points of 16 bytes"));
  }
  SECTION("a field past point_step") {
    c.point_step = 12;  // x at offset 12 runs to 16
    c.row_step = 60;
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("runs past the record stride 12"));
  }
  SECTION("padded rows") {
    c.height = 5;
    c.width = 1;
    c.row_step = 20;
    CHECK_THROWS_WITH(ur::view_of(c, "c"), Contains("rows are padded"));
  }
}

TEST_CASE("write_bag then BagDataset::open: the folder's poses, clouds and vehicle, unchanged") {
  TempDir tmp("undergrowth_ros_bag_test_");
  const ua::Dataset folder = write_folder(tmp / "folder", 12);
  const fs::path bag = tmp / "drive.bag";
  ur::write_bag(folder, bag);
  ur::BagInputOptions options;
  options.cloud_topic = "/points";
  const ur::BagDataset in = ur::BagDataset::open(bag, options);
  const ua::Dataset& d = in.dataset();
  REQUIRE(d.num_frames() == folder.num_frames());
  CHECK(d.root() == bag);
  CHECK(d.description().vehicle.wheels == folder.description().vehicle.wheels);
  CHECK(d.description().vehicle.wheel_width == folder.description().vehicle.wheel_width);
  CHECK(d.description().sensor.T_base_sensor.isApprox(folder.description().sensor.T_base_sensor,
                                                      1e-15));
  for (std::size_t k = 0; k < d.num_frames(); ++k) {
    CAPTURE(k);
    // Bit for bit: the quaternions travel as poses.txt holds them, times to the nanosecond.
    CHECK(d.poses()[k].T_world_base.matrix() == folder.poses()[k].T_world_base.matrix());
    CHECK(std::abs(d.poses()[k].timestamp - folder.poses()[k].timestamp) < 1e-12);
    CHECK(in.load_cloud(k).points == folder.load_cloud(k).points);
  }
  CHECK_THROWS_AS(d.load_cloud(0), std::logic_error);  // the bag reads its clouds, not files
}

TEST_CASE("BagDataset::open: poses from a nav_msgs/Odometry topic, the vehicle from --vehicle") {
  TempDir tmp("undergrowth_ros_bag_test_");
  const fs::path bag = tmp / "odom.bag";
  const ros::Time t0(1700000000, 0);
  {
    rosbag::Bag out(bag.string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage statics;
    statics.transforms.push_back(
        stamped("base_link", "lidar", t0, Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.0, 2.0))));
    out.write("/tf_static", t0, statics);
    for (int k = 0; k < 5; ++k) {
      const ros::Time t = t0 + ros::Duration(0.5 * k);
      nav_msgs::Odometry odom;
      odom.header.stamp = t;
      odom.header.frame_id = "map";
      odom.child_frame_id = "base_link";
      odom.pose.pose.position.x = 2.0 * k;
      odom.pose.pose.orientation.w = 1.0;
      out.write("/odom", t, odom);
      if (k < 4) {  // clouds halfway between odometry messages: interpolated poses
        sensor_msgs::PointCloud2 c = ur::make_xyz_cloud({Eigen::Vector3f(1.0F, 2.0F, -2.0F)});
        c.header.stamp = t + ros::Duration(0.25);
        c.header.frame_id = "lidar";
        out.write("/velodyne_points", c.header.stamp, c);
      }
    }
  }
  const fs::path vehicle = tmp / "vehicle.yaml";
  std::ofstream(vehicle) << "# the robot\n" << ua::vehicle_yaml(undergrowth::example_vehicle());
  ur::BagInputOptions options;
  options.cloud_topic = "/velodyne_points";
  options.world_frame = "map";
  options.odom_topic = "/odom";
  options.vehicle_file = vehicle;
  const ur::BagDataset in = ur::BagDataset::open(bag, options);
  REQUIRE(in.dataset().num_frames() == 4);
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(in.dataset().poses()[k].T_world_base.translation().x() ==
          Approx(2.0 * static_cast<double>(k) + 1.0));
    CHECK(in.dataset().poses()[k].timestamp == Approx(0.5 * static_cast<double>(k)));
  }
  CHECK(in.dataset().description().sensor.T_base_sensor.translation() ==
        Eigen::Vector3d(1.0, 0.0, 2.0));
  CHECK(in.dataset().description().vehicle.wheels == undergrowth::example_vehicle().wheels);

  SECTION("without --vehicle and without the bag's vehicle message: a message says what to do") {
    options.vehicle_file.reset();
    CHECK_THROWS_WITH(ur::BagDataset::open(bag, options), Contains(bag.string()) &&
                                                              Contains("no vehicle description") &&
                                                              Contains("--vehicle"));
  }
  SECTION("without the odometry topic there is no map <- base_link transform") {
    options.odom_topic.clear();
    const std::string e = error_of([&] { (void)ur::BagDataset::open(bag, options); });
    CHECK_THAT(e, Contains(bag.string()) && Contains("no transform from 'base_link' to 'map'") &&
                      Contains("1700000000.250000000"));
  }
}

TEST_CASE("BagDataset::open: a missing topic lists the bag's topics, other errors name the bag") {
  TempDir tmp("undergrowth_ros_bag_test_");
  const ua::Dataset folder = write_folder(tmp / "folder", 3);
  const fs::path bag = tmp / "drive.bag";
  ur::write_bag(folder, bag);
  ur::BagInputOptions options;
  options.cloud_topic = "/camera/points";
  CHECK_THROWS_WITH(ur::BagDataset::open(bag, options),
                    Contains(bag.string() + ": no topic '/camera/points'") &&
                        Contains("/points (sensor_msgs/PointCloud2)") &&
                        Contains("/tf (tf2_msgs/TFMessage)"));
  options.cloud_topic = "/tf";
  CHECK_THROWS_WITH(ur::BagDataset::open(bag, options),
                    Contains("holds tf2_msgs/TFMessage, expected sensor_msgs/PointCloud2"));
  options.cloud_topic = "/points";
  options.base_frame = "chassis";
  CHECK_THROWS_WITH(ur::BagDataset::open(bag, options),
                    Contains("no transform from 'chassis' to 'odom'"));

  const fs::path junk = tmp / "junk.bag";
  std::ofstream(junk) << "not a bag at all";
  options.base_frame = "base_link";
  CHECK_THROWS_WITH(ur::BagDataset::open(junk, options),
                    Contains(junk.string() + ": cannot read as a ROS 1 bag"));
  CHECK_THROWS_WITH(ur::BagDataset::open(tmp / "absent.bag", options),
                    Contains("absent.bag: cannot open: no such file"));
}

TEST_CASE("BagDataset::load_cloud: an unsupported field type names the bag, topic and cloud") {
  TempDir tmp("undergrowth_ros_bag_test_");
  const fs::path bag = tmp / "ints.bag";
  const ros::Time t0(1700000000, 0);
  {
    rosbag::Bag out(bag.string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(stamped("odom", "base_link", t0, Eigen::Isometry3d::Identity()));
    out.write("/tf", t0, tf);
    sensor_msgs::PointCloud2 c = strided_cloud(random_points(3, 1), PF::FLOAT32, 16);
    c.fields[0].datatype = PF::UINT32;
    c.header.stamp = t0;
    c.header.frame_id = "base_link";
    out.write("/points", t0, c);
    std_msgs::String v;
    v.data = ua::vehicle_yaml(undergrowth::example_vehicle());
    out.write(ur::kVehicleTopic, t0, v);
  }
  ur::BagInputOptions options;
  options.cloud_topic = "/points";
  const ur::BagDataset in = ur::BagDataset::open(bag, options);
  CHECK_THROWS_WITH(in.load_cloud(0), Contains(bag.string() + ": cloud 0 on '/points'") &&
                                          Contains("field 'x' is UINT32"));
}

TEST_CASE("parse_vehicle_yaml reads vehicle_yaml back exactly and names the source in errors") {
  undergrowth::VehicleGeometry v = undergrowth::example_vehicle();
  v.contact_height = -0.123456789;
  const undergrowth::VehicleGeometry back = ua::parse_vehicle_yaml(ua::vehicle_yaml(v), "msg");
  CHECK(back.wheels == v.wheels);
  CHECK(back.wheel_width == v.wheel_width);
  CHECK(back.contact_length == v.contact_length);
  CHECK(back.contact_height == v.contact_height);
  CHECK_THROWS_WITH(ua::parse_vehicle_yaml("other: 1\n", "bag.bag:/undergrowth/vehicle"),
                    Contains("bag.bag:/undergrowth/vehicle: vehicle: missing"));
  CHECK_THROWS_WITH(ua::parse_vehicle_yaml("vehicle: {wheels: [[0, 0]], wheel_width: -1, "
                                           "contact_length: 0.1}\n",
                                           "v"),
                    Contains("v: vehicle.wheel_width"));
}
