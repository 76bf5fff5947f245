// SPDX-License-Identifier: BSD-3-Clause
// The node's ROS-free core (apps/ros_node): GroundMapper gives `run`'s map cell for cell, picks
// run's local frame, shifts its outputs to the world, and limits speeds along a world path.

#include "ros_node/ground_mapper.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "pipeline.hpp"
#include "undergrowth/vehicle.hpp"

namespace {

using undergrowth::EstimatorParams;
using undergrowth::StridedPointView;
using undergrowth::ros_node::GroundMapper;
using undergrowth::ros_node::MapLayers;
using undergrowth::ros_node::MapSnapshot;

// Georeferenced, so float could not hold the world coordinates.
const Eigen::Vector3d kWorldOffset(500123.37, 5000456.81, 31.4159);

double ground_z(double x, double y) {
  const double lx = x - kWorldOffset.x();
  const double ly = y - kWorldOffset.y();
  return kWorldOffset.z() + 0.2 * std::sin(0.3 * lx) + 0.05 * ly;
}

struct Frame {
  double time = 0.0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3f> points_sensor;  // a few NaN among them
};

struct Scene {
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();
  std::vector<Frame> frames;
};

// A drive along a heading of 0.1 rad over ground_z with stubble on it, seen by a sensor 1.5 m up
// pitched down; each frame sees 0.5 to 8 m ahead.
Scene make_scene(int num_frames) {
  Scene scene;
  scene.T_base_sensor.translation() = Eigen::Vector3d(0.4, 0.0, 1.5);
  scene.T_base_sensor.linear() =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02);
  std::exponential_distribution<double> canopy(1.0 / 0.08);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double yaw = 0.1;
  for (int k = 0; k < num_frames; ++k) {
    Frame f;
    f.time = 100.0 + 0.1 * k;
    const double s = 0.4 * k;
    const double bx = kWorldOffset.x() + s * std::cos(yaw);
    const double by = kWorldOffset.y() + s * std::sin(yaw);
    f.T_world_base.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    f.T_world_base.translation() = Eigen::Vector3d(bx, by, ground_z(bx, by));
    const Eigen::Isometry3d T_sensor_world = (f.T_world_base * scene.T_base_sensor).inverse();
    for (double a = 0.5; a < 8.0; a += 0.06) {
      for (double b = -2.5; b < 2.5; b += 0.06) {
        const double x = bx + a * std::cos(yaw) - b * std::sin(yaw) + jitter(rng);
        const double y = by + a * std::sin(yaw) + b * std::cos(yaw) + jitter(rng);
        const double z = ground_z(x, y) + (u(rng) < 0.4 ? 0.01 * jitter(rng) : canopy(rng));
        f.points_sensor.push_back((T_sensor_world * Eigen::Vector3d(x, y, z)).cast<float>());
      }
    }
    const float nan = std::numeric_limits<float>::quiet_NaN();
    f.points_sensor.emplace_back(nan, 0.0F, 1.0F);
    f.points_sensor.emplace_back(1.0F, nan, nan);
    scene.frames.push_back(std::move(f));
  }
  return scene;
}

StridedPointView view_of(const std::vector<Eigen::Vector3f>& points) {
  StridedPointView v;
  v.data = reinterpret_cast<const std::uint8_t*>(points.data());
  v.count = points.size();
  v.stride = sizeof(Eigen::Vector3f);
  return v;
}

EstimatorParams test_params() {
  EstimatorParams p;
  p.grid.cols = 60;
  p.grid.rows = 60;
  p.grid.seed = 3;
  return p;
}

GroundMapper run_mapper(const Scene& scene, const EstimatorParams& params) {
  GroundMapper mapper(undergrowth::example_vehicle(), params);
  for (const Frame& f : scene.frames) {
    mapper.add_frame(view_of(f.points_sensor), f.T_world_base, scene.T_base_sensor, f.time);
  }
  return mapper;
}

}  // namespace

TEST_CASE("GroundMapper's window equals run's raster cell for cell") {
  const Scene scene = make_scene(14);
  namespace apps = undergrowth::apps;
  namespace cli = undergrowth::cli;
  apps::DatasetDescription description;
  description.vehicle = undergrowth::example_vehicle();
  description.sensor.T_base_sensor = scene.T_base_sensor;
  std::vector<std::string> names;
  std::vector<apps::TimedPose> poses;
  for (const Frame& f : scene.frames) {
    names.push_back("frame " + std::to_string(names.size()));
    poses.push_back({f.time, f.T_world_base});
  }
  const apps::Dataset dataset = apps::Dataset::from_frames("synthetic", description, names, poses);
  cli::PipelineOptions options;
  options.params = test_params();
  options.memory_available = std::uint64_t{1} << 36;
  options.read_cloud = [&](const apps::Dataset&, std::size_t k) {
    undergrowth::io::PointCloudData cloud;  // finite points, as a reader returns them
    for (const Eigen::Vector3f& p : scene.frames[k].points_sensor) {
      if (p.allFinite()) {
        cloud.points.push_back(p);
      } else {
        ++cloud.dropped_non_finite;
      }
    }
    return cloud;
  };
  const cli::PipelineResult run = cli::run_pipeline(dataset, options);

  // run's lattice: its raster's origin (ground.yaml's `origin`).
  EstimatorParams params = test_params();
  params.grid_anchor = run.ground.geometry.origin;
  const GroundMapper mapper = run_mapper(scene, params);
  CHECK(mapper.frames() == scene.frames.size());
  CHECK(mapper.origin() == run.origin);
  const MapLayers world = mapper.snapshot().world();
  std::size_t compared = 0;
  for (int r = 0; r < world.height.rows(); ++r) {
    for (int c = 0; c < world.height.cols(); ++c) {
      const float z = world.height(r, c);
      if (!std::isfinite(z)) continue;
      const auto cell = run.ground.geometry.cell_of(world.height.geometry.cell_center({c, r}));
      REQUIRE(cell);
      INFO("cell row " << r << " col " << c);
      REQUIRE(run.ground.at(*cell) == z);  // bit for bit
      REQUIRE(run.ground_std.at(*cell) == world.height_std(r, c));
      ++compared;
    }
  }
  CHECK(compared > 1000);
}

TEST_CASE(
    "GroundMapper's local frame is the first base pose's x y and contact plane z on the bin "
    "lattice") {
  const Scene scene = make_scene(2);
  const EstimatorParams params = test_params();
  GroundMapper mapper(undergrowth::example_vehicle(), params);
  CHECK_FALSE(mapper.started());
  CHECK_THROWS_AS(mapper.snapshot(), std::logic_error);
  const Frame& f = scene.frames[0];
  const undergrowth::ros_node::FrameResult r =
      mapper.add_frame(view_of(f.points_sensor), f.T_world_base, scene.T_base_sensor, f.time);
  CHECK(mapper.started());
  CHECK(r.frame == 0);
  CHECK(r.points_read == f.points_sensor.size());
  CHECK(r.stats.non_finite == 2);
  CHECK(r.stats.points == r.points_read);
  CHECK(r.stats.used > 0);
  CHECK(mapper.origin().head<2>() == f.T_world_base.translation().head<2>());
  const double bin = params.model.bin_size;
  const double contact_z =
      undergrowth::example_vehicle().contact_pose(f.T_world_base).translation().z();
  CHECK(mapper.origin().z() == bin * std::round(contact_z / bin));

  // The world layers: the local window shifted by the origin, heights in double then float.
  const MapSnapshot snap = mapper.snapshot();
  const MapLayers world = snap.world();
  CHECK(world.height.geometry.origin ==
        snap.local.height.geometry.origin + mapper.origin().head<2>());
  CHECK(world.state.geometry.origin == world.height.geometry.origin);
  std::size_t finite = 0;
  for (std::size_t i = 0; i < world.height.data.size(); ++i) {
    const float local = snap.local.height.data[i];
    if (!std::isfinite(local)) {
      CHECK(std::isnan(world.height.data[i]));
      continue;
    }
    ++finite;
    CHECK(world.height.data[i] ==
          static_cast<float>(static_cast<double>(local) + mapper.origin().z()));
    CHECK(std::abs(world.height.data[i] - kWorldOffset.z()) < 1.0);
  }
  CHECK(finite > 100);
}

TEST_CASE("GroundMapper's grid_anchor is a world position") {
  const Scene scene = make_scene(1);
  EstimatorParams params = test_params();
  params.grid_anchor = Eigen::Vector2d(500000.03, 5000000.07);
  const GroundMapper mapper = run_mapper(scene, params);
  const Eigen::Vector2d o = mapper.snapshot().world().height.geometry.origin;
  const double res = params.grid.resolution;
  for (int a = 0; a < 2; ++a) {
    const double k = (o[a] - params.grid_anchor[a]) / res;
    CHECK(std::abs(k - std::round(k)) < 1e-6);
  }
}

TEST_CASE("GroundMapper rejects a bad frame and changes nothing") {
  const Scene scene = make_scene(2);
  GroundMapper mapper(undergrowth::example_vehicle(), test_params());
  const Frame& f = scene.frames[0];
  Eigen::Isometry3d upside_down = f.T_world_base;
  upside_down.linear() = Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  CHECK_THROWS_AS(
      mapper.add_frame(view_of(f.points_sensor), upside_down, scene.T_base_sensor, f.time),
      std::invalid_argument);
  CHECK_FALSE(mapper.started());  // the next frame picks the local frame
  mapper.add_frame(view_of(f.points_sensor), f.T_world_base, scene.T_base_sensor, f.time);
  CHECK(mapper.origin().head<2>() == f.T_world_base.translation().head<2>());
  CHECK_THROWS_AS(
      mapper.add_frame(view_of(f.points_sensor), f.T_world_base, scene.T_base_sensor, f.time - 1.0),
      std::invalid_argument);  // time going backwards
  CHECK(mapper.frames() == 1);
  CHECK_THROWS_AS(GroundMapper(undergrowth::VehicleGeometry{}, test_params()),
                  std::invalid_argument);
}

TEST_CASE("MapSnapshot limits speeds along a world path over the local map") {
  const Scene scene = make_scene(10);
  const GroundMapper mapper = run_mapper(scene, test_params());
  const MapSnapshot snap = mapper.snapshot();
  const undergrowth::CurvatureSpeedLimiter limiter(undergrowth::SpeedLimiterParams{},
                                                   undergrowth::example_vehicle());
  std::vector<undergrowth::PathPose> path;
  const Eigen::Vector3d start = scene.frames.back().T_world_base.translation();
  for (int i = 0; i <= 10; ++i) {
    undergrowth::PathPose p;
    p.position = start.head<2>() + 0.5 * i * Eigen::Vector2d(std::cos(0.1), std::sin(0.1));
    p.yaw = 0.1;
    path.push_back(p);
  }
  const undergrowth::SpeedLimitResult r = snap.speed_limit(limiter, path, 2.5);
  CHECK(std::isfinite(r.command));
  CHECK(r.command >= 0.0);
  CHECK(r.command <= 2.5);
  REQUIRE_FALSE(r.x.empty());
  CHECK(r.x.front() == Approx(start.x()).margin(1e-6));
  CHECK(r.y.front() == Approx(start.y()).margin(1e-6));
  // Ground under the wheels known somewhere ahead, at world heights.
  bool known = false;
  for (Eigen::Index i = 0; i < r.wheel_height.size(); ++i) {
    const double h = r.wheel_height.data()[i];
    if (std::isfinite(h)) {
      known = true;
      CHECK(std::abs(h - kWorldOffset.z()) < 1.0);
    }
  }
  CHECK(known);
}
