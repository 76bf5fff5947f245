// SPDX-License-Identifier: BSD-3-Clause
// Field simulator: exact ground truth, ray casting against brute-force oracles, the stereo
// error model's statistics, occlusion, vehicle settling, routes, the Figure-3-like histogram,
// and datasets written through DatasetWriter (read back, byte-identical for the same seed).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "sim/field_simulator.hpp"
#include "sim/random.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/vehicle.hpp"

namespace sim = undergrowth::sim;
namespace fs = std::filesystem;
using undergrowth::GridGeometry;

using undergrowth::testing::TempDir;

namespace {

Eigen::AlignedBox2d box(double x0, double y0, double x1, double y1) {
  return Eigen::AlignedBox2d(Eigen::Vector2d(x0, y0), Eigen::Vector2d(x1, y1));
}

// The bare scenario with every terrain feature off except a plane of the given slopes.
sim::ScenarioParams plane_params(double slope_x, double slope_y) {
  sim::ScenarioParams p = sim::scenario("bare");
  sim::TerrainParams& t = p.terrain;
  t.slope_x = slope_x;
  t.slope_y = slope_y;
  t.swale_amplitude = 0.0;
  t.furrow_depth = 0.0;
  t.tracks.depth_min = t.tracks.depth_max = 0.0;
  t.tracks.berm_height = 0.0;
  t.cross_tracks_enabled = false;
  t.ditch_enabled = false;
  t.roughness = 0.0;
  t.fine_roughness = 0.0;
  return p;
}

// Stereo model with only the disparity noise left on.
void only_disparity_noise(sim::StereoNoiseParams& n) {
  n.enabled = true;
  n.mismatch_fraction = 0.0;
  n.ambiguous_fraction = 0.0;
  n.dropout = 0.0;
  n.far_dropout = 0.0;
  n.low_texture_fraction = 0.0;
}

Eigen::Isometry3d sensor_pose(const sim::Field& f, double x, double y, double yaw) {
  return f.settle_vehicle(x, y, yaw) * f.T_base_sensor();
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

double stddev(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double ss = 0.0;
  for (const double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

/// Heights above the true ground [m] of the points a scenario's sensor returns from three poses
/// along y = 2.5 (every 6th pixel), inside an 18 m x 15 m patch of it.
std::vector<double> heights_above_ground(const std::string& scenario) {
  sim::ScenarioParams p = sim::scenario(scenario);
  p.extent = box(-3, -5, 15, 10);
  p.camera.ray_step = 6;
  const sim::Field f(p, 1);
  std::vector<double> dz;
  for (const double x : {-2.0, 0.5, 3.0}) {
    const Eigen::Isometry3d t = sensor_pose(f, x, 2.5, 0.0);
    for (const Eigen::Vector3f& q : f.sense(t, static_cast<std::uint64_t>(x * 10 + 100))) {
      const Eigen::Vector3d w = t * q.cast<double>();
      if (!p.extent.contains(w.head<2>())) continue;
      dz.push_back(w.z() - f.ground_height(w.x(), w.y()));
    }
  }
  return dz;
}

}  // namespace

TEST_CASE("scenario() knows the four scenarios and lists them for an unknown name", "[sim]") {
  for (const std::string& name : sim::scenario_names()) {
    const sim::ScenarioParams p = sim::scenario(name);
    CHECK(p.name == name);
    CHECK_NOTHROW(p.validate());
  }
  CHECK(sim::scenario("stubble").vegetation.layers.size() == 2);
  CHECK(sim::scenario("bare").vegetation.layers.empty());
  CHECK(sim::scenario("tussock").vegetation.tussocks.per_m2 > 0.0);
  CHECK_THROWS_AS(sim::scenario("moss"), std::invalid_argument);
  CHECK_THROWS_WITH(sim::scenario("moss"),
                    Catch::Contains("stubble") && Catch::Contains("tussock"));
}

TEST_CASE("The simulator's vehicle is the library's example vehicle, and the one vehicle type",
          "[sim]") {
  static_assert(
      std::is_same_v<decltype(sim::ScenarioParams::vehicle), undergrowth::VehicleGeometry>);
  const undergrowth::VehicleGeometry example = undergrowth::example_vehicle();
  for (const std::string& name : sim::scenario_names()) {
    const sim::ScenarioParams p = sim::scenario(name);
    CHECK(p.vehicle.wheels == example.wheels);
    CHECK(p.vehicle.wheel_width == example.wheel_width);
    CHECK(p.vehicle.contact_length == example.contact_length);
    CHECK(p.vehicle.contact_height == 0.0);
  }
}

TEST_CASE("Invalid simulator parameters are rejected", "[sim]") {
  sim::ScenarioParams p = plane_params(0.0, 0.0);
  p.extent = box(0, 0, 2, 2);
  SECTION("ray step") {
    p.camera.ray_step = 0;
  }
  SECTION("terrain resolution") {
    p.terrain.resolution = 0.0;
  }
  SECTION("stalk density") {
    p.vegetation.layers.push_back(sim::StalkLayer{});
    p.vegetation.layers.back().density = -1.0;
  }
  SECTION("collinear wheels") {
    p.vehicle.wheels = {{0, 0}, {1, 0}, {2, 0}};
  }
  SECTION("two wheels") {
    p.vehicle.wheels = {{0, 0.5}, {0, -0.5}};
  }
  SECTION("base origin off the ground") {
    p.vehicle.contact_height = -0.3;
  }
  SECTION("wheel width") {
    p.vehicle.wheel_width = 0.0;
  }
  SECTION("disparity noise") {
    p.stereo.disparity_sigma = -0.1;
  }
  CHECK_THROWS_AS(sim::Field(p, 1), std::invalid_argument);
}

TEST_CASE("The true ground is the bilinear lattice of the analytic surface, whatever the extent",
          "[sim][terrain]") {
  const sim::ScenarioParams p = sim::scenario("bare");
  const sim::Terrain small(p.terrain, p.rows, 7, box(0, 0, 4, 3));
  const sim::Terrain large(p.terrain, p.rows, 7, box(-3, -2, 8, 6));
  sim::Stream rng(1);
  double max_node_error = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double x = rng.uniform(-1.0, 5.0);  // also outside `small`'s table
    const double y = rng.uniform(-1.0, 4.0);
    REQUIRE(small.height(x, y) == large.height(x, y));
    const double res = p.terrain.resolution;
    const double nx = std::round(x / res) * res;
    const double ny = std::round(y / res) * res;
    const double node = static_cast<double>(static_cast<float>(large.analytic_height(nx, ny)));
    max_node_error = std::max(max_node_error, std::abs(large.height(nx, ny) - node));
  }
  CHECK(max_node_error < 1e-6);
  // A different seed gives a different surface.
  const sim::Terrain other(p.terrain, p.rows, 8, box(0, 0, 4, 3));
  CHECK(other.height(1.23, 2.34) != small.height(1.23, 2.34));
}

TEST_CASE("The default terrain has ruts, cross tracks, a ditch and cm-scale roughness",
          "[sim][terrain]") {
  const sim::ScenarioParams p = sim::scenario("bare");
  const sim::Terrain t(p.terrain, p.rows, 3, box(-1, -1, 27, 14));
  // Deepest point of a feature within a window across its nominal line.
  auto deepest = [&](const Eigen::Vector2d& centre, const Eigen::Vector2d& across, int feature) {
    double d = 0.0;
    for (int i = -40; i <= 40; ++i) {
      const Eigen::Vector2d q = centre + (0.01 * i) * across;
      const sim::Terrain::FeatureDepths f = t.feature_depths(q.x(), q.y());
      d = std::max(d, feature == 0 ? f.track : (feature == 1 ? f.cross_track : f.ditch));
    }
    return d;
  };
  const Eigen::Vector2d unit_y(0.0, 1.0);
  for (const double y : {1.65, 3.55, 6.45, 8.35}) {  // the two pairs in the survey region
    for (const double x : {-0.5, 4.0, 9.5}) {
      INFO("rut at x " << x << " y " << y);
      const double d = deepest({x, y}, unit_y, 0);
      CHECK(d > 0.07);
      CHECK(d < 0.25);
    }
  }
  CHECK(t.feature_depths(2.0, 5.0).track == 0.0);  // between the pairs
  const double a = p.rows.direction + p.terrain.cross_tracks.angle;
  const Eigen::Vector2d along(std::cos(a), std::sin(a));
  const Eigen::Vector2d normal(-along.y(), along.x());
  for (const double side : {-1.0, 1.0}) {
    const double d = deepest(Eigen::Vector2d(5.0, 5.0) + side * 0.9 * normal, normal, 1);
    CHECK(d > 0.025);
    CHECK(d < 0.08);
  }
  const Eigen::Vector2d ditch_normal(-std::sin(p.terrain.ditch_direction),
                                     std::cos(p.terrain.ditch_direction));
  for (const double s : {2.0, 8.0}) {
    const Eigen::Vector2d c =
        p.terrain.ditch_point + s * Eigen::Vector2d(std::cos(p.terrain.ditch_direction),
                                                    std::sin(p.terrain.ditch_direction));
    const double d = deepest(c, 2.0 * ditch_normal, 2);  // window +-0.8 m covers the meander
    CHECK(d > 0.18);
    CHECK(d < 0.36);
  }
  // Roughness: residual of a plane fit over a 2 m x 2 m patch between the ruts.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const Eigen::Vector3d q(11.0 + 0.05 * i, 4.0 + 0.05 * j, 0.0);
      pts.emplace_back(q.x(), q.y(), t.height(q.x(), q.y()));
      const Eigen::Vector3d row(1.0, q.x(), q.y());
      ata += row * row.transpose();
      atb += row * pts.back().z();
    }
  }
  const Eigen::Vector3d plane = ata.ldlt().solve(atb);
  std::vector<double> residuals;
  for (const Eigen::Vector3d& q : pts)
    residuals.push_back(q.z() - plane.dot(Eigen::Vector3d(1.0, q.x(), q.y())));
  const double rough = stddev(residuals);
  CHECK(rough > 0.006);
  CHECK(rough < 0.03);
}

TEST_CASE("Without noise, every point returned from bare ground lies on the true surface",
          "[sim][raycast]") {
  sim::ScenarioParams p = sim::scenario("bare");
  p.extent = box(-2, -9, 19, 13);
  p.camera.ray_step = 8;
  p.stereo.enabled = false;
  const sim::Field f(p, 11);
  for (const Eigen::Vector3d& pose :
       {Eigen::Vector3d(0.0, 2.0, 0.1), Eigen::Vector3d(3.0, 5.0, 0.9)}) {
    const Eigen::Isometry3d t = sensor_pose(f, pose.x(), pose.y(), pose.z());
    const std::vector<sim::SensedPoint> pts = f.sense_detailed(t, 5);
    REQUIRE(pts.size() > 2000);
    double worst = 0.0;
    for (const sim::SensedPoint& s : pts) {
      REQUIRE(s.kind == sim::SurfaceKind::kGround);
      REQUIRE(s.sensor == s.truth);
      REQUIRE(s.sensor.norm() <= p.camera.max_range);
      const Eigen::Vector3d w = t * s.sensor;
      worst = std::max(worst, std::abs(w.z() - f.ground_height(w.x(), w.y())));
    }
    CHECK(worst < 1e-6);
    // The float output is the same points, rounded.
    const std::vector<Eigen::Vector3f> floats = f.sense(t, 5);
    REQUIRE(floats.size() == pts.size());
    double worst_float = 0.0;
    for (const Eigen::Vector3f& q : floats) {
      const Eigen::Vector3d w = t * q.cast<double>();
      worst_float = std::max(worst_float, std::abs(w.z() - f.ground_height(w.x(), w.y())));
    }
    CHECK(worst_float < 2e-5);
  }
}

TEST_CASE("Terrain ray casting finds the first crossing that a brute-force march finds",
          "[sim][raycast]") {
  sim::ScenarioParams p = sim::scenario("bare");
  p.extent = box(-1, -1, 14, 11);
  const sim::Field f(p, 4);
  sim::Stream rng(99);
  int hits = 0;
  for (int k = 0; k < 80; ++k) {
    const Eigen::Vector3d o(rng.uniform(0.0, 5.0), rng.uniform(0.0, 10.0), rng.uniform(0.5, 2.0));
    const double az = rng.uniform(-0.8, 0.8);
    const double el = rng.uniform(0.1, 1.2);  // below the horizon
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                            -std::sin(el));
    const double max_t = 12.0;
    // Brute force: 2 mm steps of the signed gap, then bisection.
    auto gap = [&](double t) {
      const Eigen::Vector3d q = o + t * d;
      return q.z() - f.ground_height(q.x(), q.y());
    };
    double t_bf = -1.0;
    for (double t = 0.0; t < max_t; t += 0.002) {
      if (gap(t + 0.002) <= 0.0) {
        double lo = t;
        double hi = t + 0.002;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (gap(mid) > 0.0 ? lo : hi) = mid;
        }
        t_bf = hi;
        break;
      }
    }
    const std::optional<sim::RayHit> hit = f.cast_ray(o, d, max_t);
    INFO("ray " << k << " o " << o.transpose() << " d " << d.transpose() << " t_bf " << t_bf);
    // Rays are cast only inside the tabulated extent.
    if (t_bf >= 0.0 && !f.terrain().extent().contains(Eigen::Vector2d((o + t_bf * d).head<2>()))) {
      continue;
    }
    if (t_bf < 0.0) {
      CHECK(!hit);
      continue;
    }
    REQUIRE(hit);
    ++hits;
    CHECK(hit->kind == sim::SurfaceKind::kGround);
    CHECK(std::abs(gap(hit->range)) < 1e-9);
    // The caster may find a grazing crossing between two march samples, never a later one.
    CHECK(hit->range <= t_bf + 1e-9);
    CHECK(hit->range > t_bf - 0.01);
  }
  CHECK(hits > 60);
}

TEST_CASE("Vegetation ray casting through the index equals testing every primitive",
          "[sim][raycast]") {
  const std::string name =
      GENERATE(std::string("stubble"), std::string("grass"), std::string("tussock"));
  sim::ScenarioParams p = sim::scenario(name);
  p.extent = box(0, 0, 5, 4);
  const sim::Field f(p, 21);
  const sim::Vegetation& v = f.vegetation();
  REQUIRE(!v.empty());
  sim::Stream rng(5);
  int hits = 0;
  for (int k = 0; k < 100; ++k) {
    // Aimed at a random point near the ground inside the field, from 0.5-4 m away.
    const Eigen::Vector3d target(rng.uniform(0.5, 4.5), rng.uniform(0.5, 3.5), 0.0);
    const double az = rng.uniform(-3.14, 3.14);
    const double el = rng.uniform(0.05, 1.5);
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                            -std::sin(el));
    const Eigen::Vector3d o =
        target + Eigen::Vector3d(0.0, 0.0, f.ground_height(target.x(), target.y()) + 0.1) -
        rng.uniform(0.5, 4.0) * d;
    const sim::Vegetation::Hit fast = v.intersect(o, d, 0.0, 8.0);
    const sim::Vegetation::Hit slow = v.intersect_brute_force(o, d, 0.0, 8.0);
    INFO(name << " ray " << k);
    // The index covers its grid only: leaning stalks at the border poke out of it.
    if (std::isfinite(slow.t) &&
        !f.terrain().extent().contains(Eigen::Vector2d((o + slow.t * d).head<2>()))) {
      continue;
    }
    REQUIRE(std::isfinite(fast.t) == std::isfinite(slow.t));
    if (!std::isfinite(fast.t)) continue;
    ++hits;
    CHECK(fast.t == slow.t);
    CHECK(fast.kind == slow.kind);
  }
  CHECK(hits > 20);
}

TEST_CASE("A stalk between the camera and the ground hides the ground behind it",
          "[sim][raycast]") {
  sim::ScenarioParams p = plane_params(0.0, 0.0);
  p.extent = box(-1, -3, 16, 3);
  p.stereo.enabled = false;
  sim::Field f(p, 1);
  f.add_stalk({3.0, 0.0}, 0.5, 0.02);
  const Eigen::Vector3d o(0.0, 0.0, 1.5);
  // Aimed at the ground 1 m behind the stalk: passes x = 3 at z = 0.375, below its top.
  const std::optional<sim::RayHit> blocked = f.cast_ray(o, Eigen::Vector3d(4.0, 0.0, -1.5), 20.0);
  REQUIRE(blocked);
  CHECK(blocked->kind == sim::SurfaceKind::kStalk);
  CHECK(blocked->point.x() == Approx(2.98).margin(1e-9));
  CHECK(blocked->point.z() == Approx(1.5 - 1.5 * 2.98 / 4.0).margin(1e-9));
  // Beside it, or over its top, the ray reaches the ground.
  const std::optional<sim::RayHit> beside = f.cast_ray(o, Eigen::Vector3d(4.0, 0.2, -1.5), 20.0);
  REQUIRE(beside);
  CHECK(beside->kind == sim::SurfaceKind::kGround);
  const std::optional<sim::RayHit> over = f.cast_ray(o, Eigen::Vector3d(8.0, 0.0, -1.5), 20.0);
  REQUIRE(over);
  CHECK(over->kind == sim::SurfaceKind::kGround);
  // Straight down onto it: the cut top.
  const std::optional<sim::RayHit> down =
      f.cast_ray(Eigen::Vector3d(3.005, 0.0, 2.0), Eigen::Vector3d(0.0, 0.0, -1.0), 5.0);
  REQUIRE(down);
  CHECK(down->kind == sim::SurfaceKind::kStalk);
  CHECK(down->point.z() == Approx(0.5).margin(1e-6));

  // Through the sensor: a thick stalk in view shadows a wedge of ground.
  f.add_stalk({4.0, -0.375}, 1.0, 0.06);
  const Eigen::Isometry3d t = sensor_pose(f, 0.0, 0.0, 0.0);  // camera at x 1.9, y 0.375
  const std::vector<sim::SensedPoint> pts = f.sense_detailed(t, 1);
  int on_stalk = 0;
  for (const sim::SensedPoint& s : pts) {
    const Eigen::Vector3d w = t * s.sensor;
    if (s.kind == sim::SurfaceKind::kStalk) {
      ++on_stalk;
      const double r = (w.head<2>() - Eigen::Vector2d(4.0, -0.375)).norm();
      const bool on_side = std::abs(r - 0.06) < 1e-6;
      const bool on_top = std::abs(w.z() - 1.0) < 1e-6 && r <= 0.06 + 1e-6;
      CHECK((on_side || on_top));
    } else {
      // No ground point in the stalk's shadow: behind it along the camera's view, below its top.
      const Eigen::Vector3d cam = t.translation();
      const Eigen::Vector2d dir = (w.head<2>() - cam.head<2>()).normalized();
      const Eigen::Vector2d to_stalk = Eigen::Vector2d(4.0, -0.375) - cam.head<2>();
      const double along = to_stalk.dot(dir);
      const double miss = std::abs(to_stalk.x() * dir.y() - to_stalk.y() * dir.x());
      const bool behind = (w.head<2>() - cam.head<2>()).norm() > along + 0.06;
      const double z_at_stalk =
          cam.z() + (w.z() - cam.z()) * along / (w.head<2>() - cam.head<2>()).norm();
      CHECK(!(behind && miss < 0.05 && z_at_stalk < 0.95));
    }
  }
  CHECK(on_stalk > 20);
}

TEST_CASE("Depth noise follows sigma_z = z^2 sigma_d / (f B)", "[sim][stereo]") {
  sim::ScenarioParams p = plane_params(0.0, 0.0);
  p.extent = box(-1, -12, 17, 12);
  p.camera.ray_step = 3;
  only_disparity_noise(p.stereo);
  const sim::Field f(p, 2);
  const Eigen::Isometry3d t = sensor_pose(f, 0.0, 0.0, 0.0);
  const double fb = p.camera.fx * p.camera.baseline;
  for (const double z : {4.0, 8.0}) {
    std::vector<double> normalised;
    for (std::uint64_t frame = 0; frame < 2; ++frame) {
      for (const sim::SensedPoint& s : f.sense_detailed(t, frame)) {
        if (std::abs(s.truth.z() - z) > 0.1 * z) continue;
        const double model = s.truth.z() * s.truth.z() * p.stereo.disparity_sigma / fb;
        normalised.push_back((s.sensor.z() - s.truth.z()) / model);
        // The error moves the point along its pixel ray.
        REQUIRE((s.sensor.normalized() - s.truth.normalized()).norm() < 1e-9);
      }
    }
    INFO("depth " << z << " m, " << normalised.size() << " points");
    REQUIRE(normalised.size() > 2000);
    CHECK(stddev(normalised) == Approx(1.0).margin(0.1));
  }
}

TEST_CASE("Mismatch streaks and dropouts occur at the configured rates", "[sim][stereo]") {
  sim::ScenarioParams p = plane_params(0.0, 0.0);
  p.extent = box(-1, -12, 17, 12);
  p.camera.ray_step = 6;
  p.stereo.enabled = false;
  const std::size_t exact = [&] {
    const sim::Field f(p, 3);
    return f.sense_detailed(sensor_pose(f, 0, 0, 0), 0).size();
  }();
  only_disparity_noise(p.stereo);
  SECTION("random dropout") {
    p.stereo.dropout = 0.05;
    const sim::Field f(p, 3);
    double kept = 0.0;
    for (std::uint64_t frame = 0; frame < 3; ++frame) {
      kept += static_cast<double>(f.sense_detailed(sensor_pose(f, 0, 0, 0), frame).size());
    }
    // A few points also cross max_range through the disparity noise.
    CHECK(kept / (3.0 * static_cast<double>(exact)) == Approx(0.95).margin(0.01));
  }
  SECTION("mismatch streaks") {
    p.stereo.mismatch_fraction = 0.03;
    const sim::Field f(p, 3);
    double mismatched = 0.0;
    double total = 0.0;
    int deep = 0;
    for (std::uint64_t frame = 0; frame < 6; ++frame) {
      const Eigen::Isometry3d t = sensor_pose(f, 0, 0, 0);
      for (const sim::SensedPoint& s : f.sense_detailed(t, frame)) {
        total += 1.0;
        if (!s.mismatched) continue;
        mismatched += 1.0;
        const Eigen::Vector3d w = t * s.sensor;
        if (w.z() < -0.1) ++deep;
      }
    }
    CHECK(mismatched / total == Approx(0.03).margin(0.015));
    CHECK(deep > 0);  // far streaks put points well under the ground
  }
}

TEST_CASE("The vehicle settles with its wheel contacts on the ground", "[sim][vehicle]") {
  SECTION("on a sloping plane every contact lies exactly on it") {
    sim::ScenarioParams p = plane_params(0.05, -0.03);
    p.extent = box(-4, -4, 6, 6);
    const sim::Field f(p, 1);
    for (const double yaw : {0.0, 0.7, -2.4}) {
      const Eigen::Isometry3d t = f.settle_vehicle(1.0, 0.5, yaw);
      for (const Eigen::Vector2d& w : f.vehicle().wheels) {
        const Eigen::Vector3d c = t * Eigen::Vector3d(w.x(), w.y(), 0.0);
        // The plane is tabulated at float precision, hence 1e-6.
        CHECK(std::abs(c.z() - f.ground_height(c.x(), c.y())) < 1e-6);
      }
      // Base z axis = the plane's normal; the origin on the ground under (x, y).
      const Eigen::Vector3d n = Eigen::Vector3d(-0.05, 0.03, 1.0).normalized();
      CHECK((t.linear().col(2) - n).norm() < 1e-6);
      CHECK(t.translation().head<2>().isApprox(Eigen::Vector2d(1.0, 0.5)));
      CHECK(t.translation().z() == Approx(f.ground_height(1.0, 0.5)).margin(1e-12));
      // Heading kept: base x projects onto the yaw direction.
      const Eigen::Vector2d x_axis = t.linear().col(0).head<2>().normalized();
      CHECK(x_axis.isApprox(Eigen::Vector2d(std::cos(yaw), std::sin(yaw)), 1e-9));
    }
  }
  SECTION("on the rutted field the plane is the least-squares fit of the contact heights") {
    sim::ScenarioParams p = sim::scenario("bare");
    p.extent = box(-3, -2, 14, 12);
    const sim::Field f(p, 5);
    sim::Stream rng(3);
    double worst = 0.0;
    for (int k = 0; k < 30; ++k) {
      const double x = rng.uniform(0.0, 9.0);
      const double y = rng.uniform(1.0, 9.0);
      const double yaw = rng.uniform(-3.1, 3.1);
      const Eigen::Isometry3d t = f.settle_vehicle(x, y, yaw);
      const Eigen::Vector3d xb = t.linear().col(0);
      const Eigen::Vector3d zb = t.linear().col(2);
      // Plane slopes along / across the heading in the yaw frame.
      const double along = xb.z() / xb.head<2>().norm();
      const double across = -(zb.x() * -std::sin(yaw) + zb.y() * std::cos(yaw)) / zb.z();
      double sum = 0.0;
      for (const Eigen::Vector2d& w : f.vehicle().wheels) {
        const Eigen::Vector3d c = t * Eigen::Vector3d(w.x(), w.y(), 0.0);
        const double residual = c.z() - f.contact_height(c.x(), c.y(), yaw, along, across);
        sum += residual;
        worst = std::max(worst, std::abs(residual));
      }
      CHECK(std::abs(sum) < 2e-3);  // LS residuals sum to ~0 (to the fixed-point iteration)
    }
    CHECK(worst < 0.06);  // a wheel in a 0.1-0.2 m rut, shared by the suspension
  }
}

TEST_CASE("A tyre rests at the mean height of the ground under its patch, not on its highest clod",
          "[sim][vehicle]") {
  // On the rough (wet-harvest, cloddy) field: over many patches, the contact height's mean
  // offset from the ground at the patch centre is ~0 (what the estimator learns relative to the
  // wheels is then the soil surface), and every contact is the mean of its 15 samples, so it
  // lies between their lowest and highest, below the highest by about two roughness stds.
  sim::ScenarioParams p = sim::scenario("rough");
  p.extent = box(-3, -2, 14, 12);
  const sim::Field f(p, 5);
  const undergrowth::VehicleGeometry& v = f.vehicle();
  sim::Stream rng(11);
  double sum_offset = 0.0;
  double sum_below_top = 0.0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    const double x = rng.uniform(0.0, 9.0);
    const double y = rng.uniform(1.0, 9.0);
    const double yaw = rng.uniform(-3.1, 3.1);
    double lo = 1e9;
    double hi = -1e9;
    double mean = 0.0;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -2; j <= 2; ++j) {
        const double along = 0.5 * v.contact_length * i;
        const double across = 0.25 * v.wheel_width * j;
        const double g = f.ground_height(x + std::cos(yaw) * along - std::sin(yaw) * across,
                                         y + std::sin(yaw) * along + std::cos(yaw) * across);
        lo = std::min(lo, g);
        hi = std::max(hi, g);
        mean += g / 15.0;
      }
    }
    const double h = f.contact_height(x, y, yaw);
    REQUIRE(h == Approx(mean).margin(1e-9));
    CHECK(h >= lo);
    CHECK(h <= hi);
    sum_offset += h - f.ground_height(x, y);
    sum_below_top += hi - h;
  }
  CHECK(std::abs(sum_offset / n) < 0.003);
  CHECK(sum_below_top / n > 0.01);  // a rigid plate on the highest clod would sit this much higher
}

TEST_CASE("Survey and traverse routes", "[sim][routes]") {
  const sim::ScenarioParams p = sim::scenario("stubble");
  const std::vector<sim::SurveyPass> passes = p.survey.default_passes();
  REQUIRE(passes.size() == 6);
  std::vector<double> times;
  const std::vector<Eigen::Vector3d> route = sim::survey_path(p).sample_time(10.0, &times);
  REQUIRE(route.size() == times.size());
  CHECK(route == sim::survey_route(p));
  double expected = 0.0;
  for (const sim::SurveyPass& s : passes) expected += (s.end - s.start).norm() / 0.25;
  CHECK(static_cast<double>(route.size()) == Approx(expected).margin(8.0));
  // Turns are not recorded: every frame lies on a pass, heading along it, 0.1 s apart within it.
  for (std::size_t k = 0; k < route.size(); ++k) {
    double best = 1e9;
    for (const sim::SurveyPass& s : passes) {
      const Eigen::Vector2d d = (s.end - s.start).normalized();
      const Eigen::Vector2d r = route[k].head<2>() - s.start;
      const double along = r.dot(d);
      if (along < -1e-6 || along > (s.end - s.start).norm() + 1e-6) continue;
      if (std::abs(sim::wrap_angle(route[k].z() - std::atan2(d.y(), d.x()))) > 1e-6) continue;
      best = std::min(best, std::abs(r.x() * d.y() - r.y() * d.x()));
    }
    REQUIRE(best < 1e-6);
    if (k > 0) REQUIRE(times[k] > times[k - 1]);
  }
  // The passes cross the survey region.
  int inside = 0;
  for (const Eigen::Vector3d& q : route) {
    inside += (q.x() > 0 && q.x() < 10 && q.y() > 0 && q.y() < 10) ? 1 : 0;
  }
  CHECK(inside > static_cast<int>(route.size()) / 2);

  SECTION("Path::connect ends exactly at the goal") {
    sim::Stream rng(8);
    for (int k = 0; k < 50; ++k) {
      sim::Path path(Eigen::Vector3d(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3)));
      path.line(1.0, 2.0);
      const Eigen::Vector3d goal(rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-3, 3));
      path.connect(goal, 3.5, 2.0);
      const Eigen::Vector3d end = path.end_pose();
      CHECK((end.head<2>() - goal.head<2>()).norm() < 1e-6);
      CHECK(std::abs(sim::wrap_angle(end.z() - goal.z())) < 1e-9);
      CHECK(path.length() >=
            (goal.head<2>() - Eigen::Vector2d(path.pose_at(1.0).head<2>())).norm() + 1.0 - 1e-9);
    }
  }
  SECTION("the traverse crosses ruts, cross tracks and the ditch") {
    const sim::Path traverse = sim::traverse_path(p);
    CHECK((traverse.end_pose().head<2>() - p.traverse.waypoints.back()).norm() < 1e-9);
    const std::vector<Eigen::Vector3d> frames = sim::traverse_route(p);
    CHECK(static_cast<double>(frames.size()) ==
          Approx(traverse.length() / p.traverse.speed * 10.0).margin(2.0));
    sim::ScenarioParams bare = sim::scenario("bare");
    bare.extent = box(-8, 2, 36, 19);
    const sim::Field f(bare, 1);
    const std::vector<sim::Hazard> hazards = f.hazards_along(traverse);
    int ruts = 0;
    int cross = 0;
    int ditches = 0;
    for (const sim::Hazard& h : hazards) {
      ruts += h.kind == "rut" ? 1 : 0;
      cross += h.kind == "cross_track" ? 1 : 0;
      if (h.kind == "ditch") {
        ++ditches;
        CHECK(h.position.x() > 22.0);
        CHECK(h.position.x() < 26.0);
        CHECK(h.depth > 0.15);
      }
    }
    CHECK(ruts >= 2);
    CHECK(cross >= 1);
    CHECK(ditches >= 1);
  }
}

TEST_CASE("Ground truth cells hold the exact height at their centres", "[sim]") {
  sim::ScenarioParams p = sim::scenario("bare");
  p.extent = box(0, 0, 5, 5);
  const sim::Field f(p, 9);
  GridGeometry g;
  g.origin = Eigen::Vector2d(1.0, 2.0);
  g.resolution = 0.1;
  g.cols = 20;
  g.rows = 10;
  const undergrowth::Grid<float> truth = f.ground_truth(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d q(1.0 + 0.1 * (c + 0.5), 2.0 + 0.1 * (r + 0.5));
      REQUIRE(truth(r, c) == static_cast<float>(f.ground_height(q.x(), q.y())));
    }
  }
}

TEST_CASE("Stubble heights relative to the true ground have the paper's Figure 3 shape",
          "[sim][stereo]") {
  const std::vector<double> dz = heights_above_ground("stubble");
  REQUIRE(dz.size() > 8000);
  std::vector<int> hist(80, 0);  // 1 cm bins from -0.2 m
  for (const double h : dz) {
    const int b = static_cast<int>(std::floor((h + 0.2) / 0.01));
    if (b >= 0 && b < 80) ++hist[static_cast<std::size_t>(b)];
  }
  const auto peak = std::distance(hist.begin(), std::max_element(hist.begin(), hist.end()));
  const double peak_centre = -0.2 + 0.01 * static_cast<double>(peak) + 0.005;
  const auto n = static_cast<double>(dz.size());
  const double above =
      static_cast<double>(std::count_if(dz.begin(), dz.end(), [](double h) { return h > 0.05; })) /
      n;
  const double below =
      static_cast<double>(std::count_if(dz.begin(), dz.end(), [](double h) { return h < -0.1; })) /
      n;
  const double upper =
      static_cast<double>(std::count_if(dz.begin(), dz.end(), [](double h) { return h > 0.3; })) /
      n;
  INFO("peak " << peak_centre << " above +5cm " << above << " below -10cm " << below
               << " above 30cm " << upper);
  CHECK(std::abs(peak_centre) <= 0.02);
  CHECK(above > 0.20);
  CHECK(below > 0.005);
  CHECK(below < 0.05);
  // Slow decay: the 5-15 cm band holds more than the 15-25 cm band, which holds more than 25-35.
  auto band = [&](double lo, double hi) {
    return std::count_if(dz.begin(), dz.end(), [&](double h) { return h >= lo && h < hi; });
  };
  CHECK(band(0.05, 0.15) > band(0.15, 0.25));
  CHECK(band(0.15, 0.25) > band(0.25, 0.35));
  CHECK(upper < 0.05);
}

TEST_CASE("The lawn's sward hides the soil under an even top a few centimetres up",
          "[sim][stereo]") {
  std::vector<double> dz = heights_above_ground("lawn");
  REQUIRE(dz.size() > 8000);
  std::sort(dz.begin(), dz.end());
  const auto at = [&](double q) {
    return dz[static_cast<std::size_t>(q * static_cast<double>(dz.size() - 1))];
  };
  INFO("q25 " << at(0.25) << " median " << at(0.5) << " q75 " << at(0.75));
  // Most points lie on the turf (cut at 5 cm, 2-8 cm), not on the soil ...
  CHECK(at(0.5) > 0.015);
  CHECK(at(0.5) < 0.06);
  // ... whose top is as even as soil: the upper quartile within 2 cm of the median (the
  // seen-ground rule's grid.seen_spread).
  CHECK(at(0.75) - at(0.5) < 0.02);
}

TEST_CASE("simulate_dataset writes a dataset that reads back, byte-identical for a seed",
          "[sim][dataset]") {
  sim::ScenarioParams p = sim::scenario("stubble");
  p.camera.ray_step = 12;
  p.extent = box(-3, -3, 9, 8);
  sim::SimulationOptions options;
  options.start_frame = 10;
  options.max_frames = 3;
  const TempDir a("undergrowth_sim_test_a_");
  const TempDir b("undergrowth_sim_test_b_");
  const TempDir c("undergrowth_sim_test_c_");
  options.threads = 1;
  const sim::SimulationSummary sa = sim::simulate_dataset(a.path(), p, 42, options);
  options.threads = 2;
  const sim::SimulationSummary sb = sim::simulate_dataset(b.path(), p, 42, options);
  const sim::SimulationSummary sc = sim::simulate_dataset(c.path(), p, 43, options);
  CHECK(sc.frames == 3);
  CHECK(sa.frames == 3);
  CHECK(sa.points == sb.points);
  CHECK(sa.points > 3000);

  const undergrowth::apps::Dataset ds = undergrowth::apps::Dataset::open(a.path());
  REQUIRE(ds.num_frames() == 3);
  REQUIRE(ds.poses().size() == 3);
  CHECK(ds.description().sensor.type == "points");
  CHECK(ds.description().sensor.T_base_sensor.isApprox(p.camera.T_base_sensor()));
  CHECK(ds.description().vehicle.wheels == p.vehicle.wheels);
  const std::optional<undergrowth::Grid<float>> gt = ds.load_ground_truth();
  REQUIRE(gt);
  CHECK(gt->cols() == 100);
  CHECK(gt->rows() == 100);
  const sim::Field f(p, 42);
  CHECK(gt->data == f.ground_truth(gt->geometry).data);
  // Poses: the route's frames 10..12 at 10 Hz, settled on the true ground (position exact; the
  // attitude carries the default 0.1 deg jitter).
  const std::vector<Eigen::Vector3d> route = sim::survey_route(p);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(ds.poses()[k].timestamp == Approx(0.1 * static_cast<double>(10 + k)));
    const Eigen::Isometry3d truth =
        f.settle_vehicle(route[10 + k].x(), route[10 + k].y(), route[10 + k].z());
    CHECK((ds.poses()[k].T_world_base.translation() - truth.translation()).norm() < 1e-9);
    const double angle =
        Eigen::AngleAxisd(ds.poses()[k].T_world_base.linear().transpose() * truth.linear()).angle();
    CHECK(angle < 0.01);
    CHECK(angle > 0.0);
  }
  CHECK(ds.load_cloud(0).points.size() > 500);

  for (const fs::directory_entry& e : fs::recursive_directory_iterator(a.path())) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a.path());
    INFO(rel.string());
    CHECK(read_file(e.path()) == read_file(b.path() / rel));
  }
  CHECK(read_file(a.path() / "clouds" / "000000.ply") !=
        read_file(c.path() / "clouds" / "000000.ply"));
  // A second write into the now non-empty folder is refused.
  CHECK_THROWS_AS(sim::simulate_dataset(a.path(), p, 42, options), std::runtime_error);
}

TEST_CASE("data/tiny_stubble is what the simulator writes (regenerate it if this fails)",
          "[sim][dataset]") {
  // Produced by: undergrowth simulate data/tiny_stubble --scenario stubble --seed 1
  //              --start-frame 16 --frames 20 --ray-step 8   (see data/README.md)
  const undergrowth::apps::Dataset ds = undergrowth::apps::Dataset::open("data/tiny_stubble");
  REQUIRE(ds.num_frames() == 20);
  const sim::ScenarioParams p = sim::scenario("stubble");
  CHECK(ds.description().sensor.T_base_sensor.isApprox(p.camera.T_base_sensor()));
  const std::optional<undergrowth::Grid<float>> gt = ds.load_ground_truth();
  REQUIRE(gt);
  sim::ScenarioParams small = p;
  small.extent = box(-1, -1, 11, 11);
  const sim::Field f(small, 1);
  CHECK(gt->data == f.ground_truth(gt->geometry).data);
  const std::vector<Eigen::Vector3d> route = sim::survey_route(p);
  for (std::size_t k = 0; k < ds.num_frames(); ++k) {
    const Eigen::Vector3d& q = route[16 + k];
    const Eigen::Isometry3d truth = f.settle_vehicle(q.x(), q.y(), q.z());
    REQUIRE((ds.poses()[k].T_world_base.translation() - truth.translation()).norm() < 1e-9);
  }
}
