// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/wheel_contact_model_builder.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "support/synthetic_drive.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/vehicle.hpp"

namespace {

// Records every sample (dz, weight) and the product of the decay factors.
struct RecordingModel {
  std::vector<double> dz;
  std::vector<double> w;
  double decay_product = 1.0;
  std::size_t batches = 0;  // add_samples() calls
  std::size_t add_samples(const std::vector<double>& d, const std::vector<double>& weight) {
    ++batches;
    dz.insert(dz.end(), d.begin(), d.end());
    w.insert(w.end(), weight.begin(), weight.end());
    return d.size();
  }
  void decay(double factor) { decay_product *= factor; }
};

}  // namespace

// Compile every member of the templates we ship.
template class undergrowth::WheelContactModelBuilder<undergrowth::HeightModel<double>>;
template class undergrowth::WheelContactModelBuilder<undergrowth::HeightModel<float>>;
template class undergrowth::WheelContactModelBuilder<RecordingModel>;

using undergrowth::HeightModel;
using undergrowth::HeightModelParams;
using undergrowth::ModelBuilderParams;
using undergrowth::Pose3;
using undergrowth::VehicleGeometry;
using undergrowth::WheelContactModelBuilder;
namespace testing = undergrowth::testing;

namespace {

HeightModel<double> empty_model() {
  HeightModelParams p;
  p.prior_strength = 0.0;
  return HeightModel<double>(p);
}

Pose3 planar_pose(double x, double y, double yaw) {
  return testing::pose_on(testing::SyntheticTerrain(testing::flat_ground()), x, y, yaw);
}

// Drives straight along world +x over `terrain` from x = x_begin to x_end at `speed` [m/s],
// 10 Hz, observing `per_frame` points per frame 2.5-8 m ahead of the vehicle around the tracks,
// with the vegetation chosen by world x (`before` for x < boundary, `after` beyond). Returns the
// number of updates.
template <typename Model>
int drive_straight(WheelContactModelBuilder<Model>& builder,
                   Model& model,
                   const testing::SyntheticTerrain& terrain,
                   const testing::Vegetation& before,
                   const testing::Vegetation& after,
                   double boundary,
                   double x_begin,
                   double x_end,
                   std::size_t per_frame,
                   std::mt19937& rng,
                   double speed = 1.0) {
  const double dt = 0.1;
  const int frames = static_cast<int>(std::floor((x_end - x_begin) / (speed * dt) + 1e-9)) + 1;
  for (int k = 0; k < frames; ++k) {
    const double x = x_begin + speed * dt * k;
    const Pose3 T = testing::pose_on(terrain, x, 0.0, 0.0, 0.95);
    // Only the strips around the wheel tracks (|y| in [0.32, 0.92]): points elsewhere are never
    // tracked, and generating them would only slow the test down.
    const auto vegetation_at = [&](double wx) -> const testing::Vegetation& {
      return wx < boundary ? before : after;
    };
    std::vector<Eigen::Vector3d> points =
        testing::observe_field(terrain, vegetation_at, T, per_frame / 2, 2.5, 8.0, 0.32, 0.92, rng);
    const std::vector<Eigen::Vector3d> right = testing::observe_field(
        terrain, vegetation_at, T, per_frame / 2, 2.5, 8.0, -0.92, -0.32, rng);
    points.insert(points.end(), right.begin(), right.end());
    builder.track(points, T);
    builder.update(T, k * dt, model);
  }
  return frames;
}

}  // namespace

TEST_CASE("VehicleGeometry and ModelBuilderParams reject invalid values", "[model_builder]") {
  const VehicleGeometry good = undergrowth::example_vehicle();
  REQUIRE_NOTHROW(good.validate());
  CHECK(good.rear_x() == 0.0);
  CHECK(good.front_x() == 1.9);
  {
    VehicleGeometry v = good;
    v.wheels.clear();
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    v = good;
    v.wheels[2].x() = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    v = good;
    v.wheel_width = 0.0;
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    v = good;
    v.contact_height = -5.0;  // the limit itself is accepted
    CHECK_NOTHROW(v.validate());
    v.contact_height = 5.01;
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    v.contact_height = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    v = good;
    v.contact_length = -0.1;
    CHECK_THROWS_AS(v.validate(), std::invalid_argument);
    CHECK_THROWS_AS(WheelContactModelBuilder<RecordingModel>(v, ModelBuilderParams{}),
                    std::invalid_argument);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  ModelBuilderParams p;
  REQUIRE_NOTHROW(p.validate());
  p.forgetting_half_life = inf;  // never forget: allowed
  REQUIRE_NOTHROW(p.validate());
  const int field = GENERATE(range(0, 16));
  p = ModelBuilderParams{};
  switch (field) {
    case 0:
      p.max_tracked_points = 0;
      break;
    case 1:
      p.cell_size = 0.0;
      break;
    case 2:
      p.max_points_per_cell = 0;
      break;
    case 3:
      p.corridor_margin = -0.1;
      break;
    case 4:
      p.look_ahead = nan;
      break;
    case 5:
      p.wheel_clearance = -1.0;
      break;
    case 6:
      p.height_band = 0.0;
      break;
    case 7:
      p.drop_behind_margin = inf;
      break;
    case 8:
      p.retain_margin = -0.5;
      break;
    case 9:
      p.forgetting_half_life = 0.0;
      break;
    case 10:
      p.forgetting_half_life = nan;
      break;
    case 11:
      p.max_sweep_distance = 0.0;
      break;
    case 12:
      p.relief_cap = -0.01;
      break;
    case 13:
      p.relief_cap = nan;
      break;
    default:
      p.cell_size = inf;
      break;
  }
  INFO("field " << field);
  CHECK_THROWS_AS(p.validate(), std::invalid_argument);
  CHECK_THROWS_AS(WheelContactModelBuilder<RecordingModel>(good, p), std::invalid_argument);
}

TEST_CASE("The model builder recovers the vegetation distribution on flat and sloped ground",
          "[model_builder]") {
  testing::SyntheticTerrainParams surface = testing::flat_ground();
  struct Case {
    int ground;
    std::size_t cap;
  };
  // cap 2: the per-cell reservoir is active.
  const Case c = GENERATE(Case{0, 16}, Case{1, 16}, Case{2, 2}, Case{0, 2});
  const int ground = c.ground;
  if (ground == 1) {
    surface.slope_x = 0.15;  // climbing and rolling: the contact plane is tilted both ways
    surface.slope_y = -0.08;
    surface.z0 = 3.0;
  } else if (ground == 2) {
    surface.slope_x = -0.1;
    surface.slope_y = 0.2;
  }
  const testing::SyntheticTerrain terrain(surface);
  ModelBuilderParams params;
  params.forgetting_half_life = std::numeric_limits<double>::infinity();
  params.max_points_per_cell = c.cap;
  INFO("ground " << ground << " cap " << params.max_points_per_cell);
  WheelContactModelBuilder<HeightModel<double>> builder(undergrowth::example_vehicle(), params);
  HeightModel<double> model = empty_model();
  const testing::Vegetation veg;
  std::mt19937 rng(42);
  drive_straight(builder, model, terrain, veg, veg, 1e9, 0.0, 20.0, 500, rng);

  INFO("samples " << model.sample_weight());
  REQUIRE(model.sample_weight() > 4000.0);
  CHECK(builder.samples_added() == static_cast<std::size_t>(model.sample_weight()));
  const double ks = testing::ks_distance(model.counts(), model.min_offset(), model.bin_size(), veg);
  const double tv = testing::tv_distance(model.counts(), model.min_offset(), model.bin_size(), veg);
  INFO("KS " << ks << " TV " << tv);
  CHECK(ks < 0.025);  // measured 0.004-0.012 (cap 16: ~35k samples, cap 2: ~8k)
  CHECK(tv < 0.07);   // measured 0.011-0.034
  // The test can tell distributions apart: a taller canopy is far away by the same measure.
  testing::Vegetation taller = veg;
  taller.canopy_mean = 0.2;
  CHECK(testing::ks_distance(model.counts(), model.min_offset(), model.bin_size(), taller) > 0.08);
}

TEST_CASE("The model builder measures dz along world z above the tilted contact plane",
          "[model_builder]") {
  testing::SyntheticTerrainParams plane = testing::flat_ground();
  plane.slope_x = 0.2;
  plane.slope_y = 0.1;
  plane.z0 = -1.0;
  const testing::SyntheticTerrain terrain(plane);
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  WheelContactModelBuilder<RecordingModel> builder(vehicle, ModelBuilderParams{});
  RecordingModel model;
  const Pose3 start = testing::pose_on(terrain, 0.0, 0.0, 0.3);
  // Points along the left front wheel's line, 3-4 m ahead of the base, at known heights above
  // the terrain (which is the contact plane here).
  std::vector<Eigen::Vector3d> points;
  std::vector<double> heights;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d b(3.0 + 0.02 * i, 0.62 + 0.002 * (i % 10 - 5), 0.0);
    const Eigen::Vector3d w = start * b;
    const double h = 0.01 * (i % 7) - 0.02;
    points.emplace_back(w.x(), w.y(), terrain.ground(w.x(), w.y()) + h);
    heights.push_back(h);
  }
  CHECK(builder.track(points, start) == points.size());
  CHECK(builder.tracked() == points.size());
  // Drive over them in 5 cm steps along the start pose's x axis (seen from above).
  const Eigen::Vector2d dir = start.linear().col(0).head<2>().normalized();
  for (int k = 0; k <= 60; ++k) {
    const Eigen::Vector2d xy = 0.05 * k * dir;
    builder.update(testing::pose_on(terrain, xy.x(), xy.y(), 0.3), 0.1 * k, model);
  }
  REQUIRE(model.dz.size() == points.size());
  std::multiset<long> expected;
  std::multiset<long> got;
  for (const double h : heights) expected.insert(std::lround(h * 1e6));
  for (const double d : model.dz) got.insert(std::lround(d * 1e6));
  CHECK(got == expected);
  for (const double w : model.w) CHECK(w == 1.0);
  CHECK(builder.tracked() == 0);
}

TEST_CASE("The model builder tracks only points in the wheel corridors ahead", "[model_builder]") {
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  ModelBuilderParams params;
  WheelContactModelBuilder<RecordingModel> builder(vehicle, params);
  const Pose3 T = planar_pose(10.0, 5.0, 0.0);
  const auto at = [&](double bx, double by, double z) {
    const Eigen::Vector3d w = T * Eigen::Vector3d(bx, by, 0.0);
    return Eigen::Vector3d(w.x(), w.y(), z);
  };
  const std::vector<Eigen::Vector3d> rejected = {
      at(-1.0, 0.62, 0.0),                                      // behind
      at(5.0, 0.0, 0.0),                                        // between the tracks
      at(5.0, 0.62 + 0.125 + 0.06, 0.0),                        // just outside the corridor
      at(1.9 + 0.075 + 10.0 + 0.1, 0.62, 0.0),                  // beyond the look-ahead
      at(1.9 + 0.05, 0.62, 0.0),                                // under a front wheel
      at(1.9 + 0.075 + 0.09, -0.62, 0.0),                       // within the clearance
      at(5.0, 0.62, 3.5),                                       // above the height band
      at(5.0, 0.62, std::numeric_limits<double>::quiet_NaN()),  // not finite
  };
  CHECK(builder.track(rejected, T) == 0);
  CHECK(builder.tracked() == 0);
  const std::vector<Eigen::Vector3d> accepted = {
      at(5.0, 0.62, 0.0), at(5.0, -0.62 - 0.125 - 0.04, 0.0), at(0.5, 0.62, 0.2),
      at(1.9 + 0.075 + 0.11, -0.62, 0.0), at(11.9, 0.7, -2.5)};
  CHECK(builder.track(accepted, T) == accepted.size());
  CHECK(builder.tracked() == accepted.size());
}

TEST_CASE("The model builder drops points that fall behind without being driven over",
          "[model_builder]") {
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  ModelBuilderParams params;
  WheelContactModelBuilder<RecordingModel> builder(vehicle, params);
  RecordingModel model;
  // Points in the corridor margin beside the left wheels' patches: tracked, never under a patch.
  const double y = 0.62 + 0.125 + 0.03;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) points.emplace_back(3.0 + 0.05 * i, y, 0.05);
  REQUIRE(builder.track(points, planar_pose(0.0, 0.0, 0.0)) == points.size());
  builder.update(planar_pose(0.0, 0.0, 0.0), 0.0, model);
  // The rear patch's rear edge is at base x = -0.075; points are dropped 0.1 m behind it, i.e.
  // once the base has passed x_point + 0.175.
  for (int k = 1; k <= 60; ++k) {
    const double x = 0.1 * k;
    builder.update(planar_pose(x, 0.0, 0.0), 0.1 * k, model);
    std::size_t expected = 0;
    for (const Eigen::Vector3d& p : points) {
      if (p.x() - x >= -0.175) ++expected;
    }
    INFO("base x " << x);
    CHECK(builder.tracked() == expected);
  }
  CHECK(builder.tracked() == 0);
  CHECK(builder.tracked_cells() == 0);
  CHECK(model.dz.empty());
}

TEST_CASE("The model builder does not skip points when the vehicle moves far between updates",
          "[model_builder]") {
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  ModelBuilderParams params;
  params.look_ahead = 30.0;
  // Points every centimetre along the left wheels' line, spread across the patch width.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 2000; ++i) {
    points.emplace_back(2.5 + 0.01 * i, 0.62 + 0.124 * std::sin(0.37 * i), 0.001 * (i % 100));
  }
  const double speed = GENERATE(1.0, 5.0, 20.0);  // [m/s] at 10 Hz: 0.1 m to 2 m per update
  INFO("speed " << speed);
  {
    WheelContactModelBuilder<RecordingModel> builder(vehicle, params);
    RecordingModel model;
    REQUIRE(builder.track(points, planar_pose(0.0, 0.0, 0.0)) == points.size());
    for (int k = 0; 0.1 * speed * k <= 30.0; ++k) {
      builder.update(planar_pose(0.1 * speed * k, 0.0, 0.0), 0.1 * k, model);
    }
    CHECK(model.dz.size() == points.size());
    CHECK(builder.tracked() == 0);
  }
  if (speed > 5.0) {
    // Control: without the sweep (every move taken as a jump) most points are skipped.
    params.max_sweep_distance = 0.01;
    WheelContactModelBuilder<RecordingModel> builder(vehicle, params);
    RecordingModel model;
    builder.track(points, planar_pose(0.0, 0.0, 0.0));
    for (int k = 0; 0.1 * speed * k <= 30.0; ++k) {
      builder.update(planar_pose(0.1 * speed * k, 0.0, 0.0), 0.1 * k, model);
    }
    CHECK(model.dz.size() < points.size() / 4);
  }
}

TEST_CASE("The swept patches match a brute-force sweep while turning", "[model_builder]") {
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  ModelBuilderParams params;
  params.corridor_margin = 4.0;  // track everything ahead, whatever the curvature
  params.retain_margin = 4.0;
  WheelContactModelBuilder<RecordingModel> builder(vehicle, params);
  RecordingModel model;

  // Flat ground; point i has height i * 1e-5, so a sample's dz names its point.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(2.5, 6.0);
  std::uniform_real_distribution<double> uy(-3.0, 3.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 1500; ++i) points.emplace_back(ux(rng), uy(rng), 1e-5 * i);

  // An arc: 5 m/s, 0.4 rad/s yaw rate, 10 Hz.
  std::vector<Pose3> poses;
  std::vector<Eigen::Vector3d> xy_yaw;
  for (int k = 0; k <= 12; ++k) {
    const double yaw = 0.04 * k;
    const double r = 0.5 / 0.04;
    xy_yaw.emplace_back(r * std::sin(yaw), r * (1.0 - std::cos(yaw)), yaw);
    poses.push_back(planar_pose(xy_yaw.back().x(), xy_yaw.back().y(), yaw));
  }
  REQUIRE(builder.track(points, poses.front()) == points.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    builder.update(poses[k], 0.1 * static_cast<double>(k), model);
  }
  std::set<long> consumed;
  for (const double dz : model.dz) consumed.insert(std::lround(dz * 1e5));
  REQUIRE(consumed.size() == model.dz.size());

  // Brute force: 100 interpolated poses per step (for a rotation about z, slerp interpolates the
  // yaw linearly); a point inside a patch shrunk by 1 cm must have been consumed, one never inside
  // a patch grown by 1 cm must not. Plain scalars: this loop is hot under sanitizers.
  struct Planar {
    double x, y, c, s;
  };
  std::vector<Planar> sweep = {{xy_yaw[0].x(), xy_yaw[0].y(), 1.0, 0.0}};
  for (std::size_t k = 1; k < xy_yaw.size(); ++k) {
    for (int j = 1; j <= 100; ++j) {
      const double f = j / 100.0;
      const Eigen::Vector3d v = (1.0 - f) * xy_yaw[k - 1] + f * xy_yaw[k];
      sweep.push_back({v.x(), v.y(), std::cos(v.z()), std::sin(v.z())});
    }
  }
  std::vector<double> wx;
  std::vector<double> wy;
  for (const Eigen::Vector2d& w : vehicle.wheels) {
    wx.push_back(w.x());
    wy.push_back(w.y());
  }
  const auto ever_inside = [&](const Eigen::Vector3d& p, double grow) {
    const double px = p.x();
    const double py = p.y();
    for (const Planar& T : sweep) {
      const double qx = T.c * (px - T.x) + T.s * (py - T.y);
      const double qy = -T.s * (px - T.x) + T.c * (py - T.y);
      for (std::size_t w = 0; w < wx.size(); ++w) {
        if (std::abs(qx - wx[w]) <= 0.075 + grow && std::abs(qy - wy[w]) <= 0.125 + grow) {
          return true;
        }
      }
    }
    return false;
  };
  int must = 0;
  int must_not = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool got = consumed.count(static_cast<long>(i)) > 0;
    INFO("point " << i << " at " << points[i].transpose());
    if (!ever_inside(points[i], 0.01)) {
      ++must_not;
      CHECK_FALSE(got);
    } else if (ever_inside(points[i], -0.01)) {
      ++must;
      CHECK(got);
    }
  }
  CHECK(must > 75);       // the arc really passes over many points ...
  CHECK(must_not > 750);  // ... and misses many
}

TEST_CASE("The model builder hands the model one batch per update, the samples add() would get",
          "[model_builder]") {
  const VehicleGeometry vehicle = undergrowth::example_vehicle();
  ModelBuilderParams params;
  params.forgetting_half_life = std::numeric_limits<double>::infinity();  // compare the adds only
  WheelContactModelBuilder<RecordingModel> recording(vehicle, params);
  WheelContactModelBuilder<HeightModel<double>> learning(vehicle, params);
  // Points on both left wheel lines 1-4 m ahead, heights above the (flat) ground cycling.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 300; ++i) {
    points.emplace_back(1.0 + 0.01 * i, 0.62 + 0.001 * (i % 9 - 4), 0.01 * (i % 13) - 0.03);
  }
  const Pose3 start = planar_pose(0.0, 0.0, 0.0);
  recording.track(points, start);
  learning.track(points, start);
  const std::size_t tracked = recording.tracked();
  REQUIRE(tracked > 200);
  REQUIRE(learning.tracked() == tracked);
  RecordingModel record;
  HeightModel<double> learned = empty_model();
  for (int k = 0; k <= 40; ++k) {
    const std::size_t batches = record.batches;
    const std::size_t samples = record.dz.size();
    const Pose3 T = planar_pose(0.1 * k, 0.0, 0.0);
    const std::size_t added = recording.update(T, 0.1 * k, record);
    CHECK(learning.update(T, 0.1 * k, learned) == added);
    CHECK(record.batches - batches == (added > 0 ? 1U : 0U));  // one call, none when empty
    CHECK(record.dz.size() - samples == added);
  }
  REQUIRE(record.dz.size() == tracked);  // every tracked point was driven over
  CHECK(recording.tracked() == 0);
  // The same samples, one add() at a time, give the learned model bit for bit.
  HeightModel<double> one_by_one = empty_model();
  for (std::size_t i = 0; i < record.dz.size(); ++i) one_by_one.add(record.dz[i], record.w[i]);
  CHECK(learned.counts() == one_by_one.counts());
  CHECK(learned.log_table() == one_by_one.log_table());
}

TEST_CASE("The model builder forgets with the configured half-life while moving",
          "[model_builder]") {
  ModelBuilderParams params;
  params.forgetting_half_life = 2.0;
  WheelContactModelBuilder<RecordingModel> builder(undergrowth::example_vehicle(), params);
  RecordingModel model;
  // Driving at 1 m/s: pose at time t is x = t.
  const auto at = [](double t) {
    return planar_pose(t, 0.0, 0.0);
  };
  builder.update(at(10.0), 10.0, model);
  CHECK(model.decay_product == 1.0);  // first update: nothing elapsed
  builder.update(at(11.0), 11.0, model);
  builder.update(at(13.0), 13.0, model);
  CHECK(model.decay_product == Approx(std::pow(0.5, 1.5)));
  builder.update(at(13.5), 13.0, model);  // time did not advance
  builder.update(at(14.0), 12.0, model);  // nor went back
  CHECK(model.decay_product == Approx(std::pow(0.5, 1.5)));
  builder.update(at(15.0), 15.0, model);  // from 13 s, the latest time seen
  CHECK(model.decay_product == Approx(std::pow(0.5, 2.5)));
  // Standing still for a minute forgets nothing ...
  builder.update(at(15.0), 45.0, model);
  builder.update(at(15.0), 75.0, model);
  CHECK(model.decay_product == Approx(std::pow(0.5, 2.5)));
  // ... and the clock restarts from the last stationary update.
  builder.update(at(16.0), 76.0, model);
  CHECK(model.decay_product == Approx(std::pow(0.5, 3.0)));
  builder.update(at(1e6), 1e9, model);  // a huge gap forgets everything, still a valid factor
  CHECK(model.decay_product > 0.0);
  CHECK_THROWS_AS(builder.update(at(0.0), std::numeric_limits<double>::quiet_NaN(), model),
                  std::invalid_argument);
  Pose3 bad = at(0.0);
  bad.translation().x() = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(builder.update(bad, 2e9, model), std::invalid_argument);

  // forget_when_stationary: wall time counts even standing still.
  params.forget_when_stationary = true;
  WheelContactModelBuilder<RecordingModel> wall(undergrowth::example_vehicle(), params);
  RecordingModel wall_model;
  wall.update(at(0.0), 0.0, wall_model);
  wall.update(at(0.0), 4.0, wall_model);
  CHECK(wall_model.decay_product == Approx(0.25));
}

TEST_CASE("Forgetting lets the model follow a change of vegetation", "[model_builder]") {
  const testing::Vegetation short_grass{0.6, 0.015, 0.05};
  const testing::Vegetation stubble{0.3, 0.015, 0.2};
  const auto run = [&](double half_life) {
    ModelBuilderParams params;
    params.forgetting_half_life = half_life;
    WheelContactModelBuilder<HeightModel<double>> builder(undergrowth::example_vehicle(), params);
    HeightModel<double> model = empty_model();
    std::mt19937 rng(5);
    // 20 m of short grass, then 20 m of stubble (the boundary at x = 21 m is reached by the
    // sensor's near edge at base x = 18.5 m and by the front wheels at 19.1 m).
    drive_straight(builder, model, testing::SyntheticTerrain(testing::flat_ground()), short_grass,
                   stubble, 21.0, 0.0, 40.0, 400, rng);
    return model;
  };
  const HeightModel<double> forgetting = run(4.0);
  const HeightModel<double> remembering = run(std::numeric_limits<double>::infinity());
  const auto ks = [](const HeightModel<double>& m, const testing::Vegetation& v) {
    return testing::ks_distance(m.counts(), m.min_offset(), m.bin_size(), v);
  };
  INFO("forgetting: KS to stubble " << ks(forgetting, stubble) << ", to grass "
                                    << ks(forgetting, short_grass));
  INFO("remembering: KS to stubble " << ks(remembering, stubble));
  CHECK(ks(forgetting, stubble) < 0.04);  // measured 0.019, 0.38 and 0.17
  CHECK(ks(forgetting, short_grass) > 0.15);
  CHECK(ks(remembering, stubble) > 0.08);  // without forgetting it is stuck in between
}

TEST_CASE("The model builder's memory stays bounded over a long drive", "[model_builder]") {
  ModelBuilderParams params;
  params.max_tracked_points = GENERATE(std::size_t{200}, std::size_t{100000});  // 200 binds
  WheelContactModelBuilder<HeightModel<double>> builder(undergrowth::example_vehicle(), params);
  HeightModel<double> model = empty_model();
  std::mt19937 rng(3);
  const testing::Vegetation veg;
  const testing::SyntheticTerrain terrain(testing::flat_ground());
  // Circles and figure-eights, 1500 frames at 10 Hz, 2 m/s, observing a wide area ahead.
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
  std::size_t peak = 0;
  std::size_t peak_first_half = 0;
  std::size_t samples_last_quarter = 0;
  const int frames = 800;
  for (int k = 0; k < frames; ++k) {
    const Pose3 T = testing::pose_on(terrain, x, y, yaw);
    const std::vector<Eigen::Vector3d> pts =
        testing::observe(terrain, veg, T, 400, 0.0, 10.0, -4.0, 4.0, rng);
    builder.track(pts, T);
    const std::size_t added = builder.update(T, 0.1 * k, model);
    if (k >= 3 * frames / 4) samples_last_quarter += added;
    REQUIRE(builder.tracked() <= params.max_tracked_points);
    REQUIRE(builder.tracked_cells() <= builder.tracked());
    peak = std::max(peak, builder.tracked());
    if (k < frames / 2) peak_first_half = peak;
    const double yaw_rate = (k / 200) % 2 == 0 ? 0.3 : -0.3;
    yaw += 0.1 * yaw_rate;
    x += 0.2 * std::cos(yaw);
    y += 0.2 * std::sin(yaw);
  }
  INFO("cap " << params.max_tracked_points << " peak " << peak << " first half "
              << peak_first_half);
  CHECK(peak <= params.max_tracked_points);
  CHECK(samples_last_quarter > 100);  // still learning at the end (measured: 725 with cap 200)
  // No growth with drive length: the second half never exceeds the first half's peak by much.
  CHECK(static_cast<double>(peak) <= 1.1 * static_cast<double>(peak_first_half));
}

TEST_CASE("The model builder measures dz above the contact plane of a raised base frame",
          "[model_builder][contact_height]") {
  testing::SyntheticTerrainParams plane = testing::flat_ground();
  plane.slope_x = 0.2;
  plane.slope_y = 0.1;
  const testing::SyntheticTerrain terrain(plane);
  const double above = 0.3;  // the base origin 0.3 m up its z axis from the ground
  VehicleGeometry vehicle = undergrowth::example_vehicle();
  vehicle.contact_height = -above;
  const auto raised = [&](const Pose3& on_ground) {
    return Pose3(on_ground * Eigen::Translation3d(0.0, 0.0, above));
  };
  CHECK(vehicle.contact_pose(raised(Pose3::Identity())).isApprox(Pose3::Identity(), 1e-15));
  WheelContactModelBuilder<RecordingModel> builder(vehicle, ModelBuilderParams{});
  RecordingModel model;
  const Pose3 start = testing::pose_on(terrain, 0.0, 0.0, 0.3);
  std::vector<Eigen::Vector3d> points;
  std::vector<double> heights;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d w = start * Eigen::Vector3d(3.0 + 0.02 * i, -0.62, 0.0);
    const double h = 0.01 * (i % 5);
    points.emplace_back(w.x(), w.y(), terrain.ground(w.x(), w.y()) + h);
    heights.push_back(h);
  }
  CHECK(builder.track(points, raised(start)) == points.size());
  const Eigen::Vector2d dir = start.linear().col(0).head<2>().normalized();
  for (int k = 0; k <= 60; ++k) {
    const Eigen::Vector2d xy = 0.05 * k * dir;
    builder.update(raised(testing::pose_on(terrain, xy.x(), xy.y(), 0.3)), 0.1 * k, model);
  }
  REQUIRE(model.dz.size() == points.size());
  std::multiset<long> expected;
  std::multiset<long> got;
  for (const double h : heights) expected.insert(std::lround(h * 1e6));
  for (const double d : model.dz) got.insert(std::lround(d * 1e6));
  CHECK(got == expected);  // without contact_height every dz would be about 0.3 m too high
}

namespace {

// Ground height [m] at world y of the ridge along each wheel's track of example_vehicle():
// +2 cm outside |y| = 0.62, -2 cm inside.
double ridge_height(double y) {
  return std::abs(y) > 0.62 ? 0.02 : -0.02;
}

// Drives example_vehicle() along +x over flat ground with the ridge (ridge_height()), with points
// on the ground ahead, and returns every sample; `map` is given to update() when set.
RecordingModel drive_over_ridge(const ModelBuilderParams& params,
                                const WheelContactModelBuilder<RecordingModel>::MapHeight& map) {
  WheelContactModelBuilder<RecordingModel> builder(undergrowth::example_vehicle(), params);
  RecordingModel model;
  std::vector<Eigen::Vector3d> points;
  for (double x = 2.5; x < 5.0; x += 0.02) {
    for (const double side : {-1.0, 1.0}) {
      for (double y = 0.51; y < 0.74; y += 0.02) points.emplace_back(x, side * y, ridge_height(y));
    }
  }
  builder.track(points, planar_pose(0.0, 0.0, 0.0));
  for (int k = 0; k <= 40; ++k) {
    const Pose3 T = planar_pose(0.1 * k, 0.0, 0.0);
    if (map) {
      builder.update(T, 0.1 * k, model, map);
    } else {
      builder.update(T, 0.1 * k, model);
    }
  }
  return model;
}

double spread(const std::vector<double>& v) {
  double mean = 0.0;
  for (const double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double ss = 0.0;
  for (const double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size()));
}

}  // namespace

TEST_CASE("With a map the model builder removes the relief within each patch, keeping the level",
          "[model_builder][relief]") {
  const auto truth = [](const undergrowth::Position2& p) {
    return ridge_height(p.y());
  };
  const ModelBuilderParams params;  // relief_cap 0.1
  const RecordingModel plain = drive_over_ridge(params, {});
  REQUIRE(plain.dz.size() > 1000);
  // The tyre rests on the plane z = 0, the mean of the ridge: the samples learn the ridge.
  CHECK(spread(plain.dz) > 0.018);

  const RecordingModel corrected = drive_over_ridge(params, truth);
  REQUIRE(corrected.dz.size() == plain.dz.size());  // the same points, in the same order
  double sum_plain = 0.0;
  double sum_corrected = 0.0;
  double largest_shift = 0.0;
  for (std::size_t i = 0; i < plain.dz.size(); ++i) {
    sum_plain += plain.dz[i];
    sum_corrected += corrected.dz[i];
    largest_shift = std::max(largest_shift, std::abs(corrected.dz[i] - plain.dz[i]));
  }
  INFO("spread " << spread(corrected.dz) << " largest shift " << largest_shift);
  CHECK(spread(corrected.dz) < 0.006);  // each batch's samples at its mean height of the ridge
  CHECK(std::abs(sum_corrected - sum_plain) < 1e-9);  // the shifts of a batch sum to zero
  CHECK(largest_shift <= 0.04 + 1e-12);

  SECTION("each shift is capped at relief_cap") {
    ModelBuilderParams capped = params;
    capped.relief_cap = 0.005;
    const RecordingModel c = drive_over_ridge(capped, truth);
    REQUIRE(c.dz.size() == plain.dz.size());
    double largest = 0.0;
    for (std::size_t i = 0; i < c.dz.size(); ++i) {
      largest = std::max(largest, std::abs(c.dz[i] - plain.dz[i]));
    }
    CHECK(largest == Approx(0.005).margin(1e-12));
    CHECK(spread(c.dz) > 0.012);
  }
  SECTION("relief_cap 0, or a map without heights, leaves the samples as they were") {
    ModelBuilderParams off = params;
    off.relief_cap = 0.0;
    CHECK(drive_over_ridge(off, truth).dz == plain.dz);
    const auto unknown = [](const undergrowth::Position2&) {
      return std::numeric_limits<double>::quiet_NaN();
    };
    CHECK(drive_over_ridge(params, unknown).dz == plain.dz);
  }
}

TEST_CASE("With a map the wheels check it where they passed, once the vehicle has passed",
          "[model_builder][map_error]") {
  // Flat ground z = 0 under a 0.25 m canopy (every point at 0.25 m), a map 32 mm too low.
  const ModelBuilderParams params;
  const auto run = [&](const WheelContactModelBuilder<RecordingModel>::MapHeight& map,
                       double& first_sample_x, double& first_check_x) {
    WheelContactModelBuilder<RecordingModel> builder(undergrowth::example_vehicle(), params);
    RecordingModel model;
    std::vector<Eigen::Vector3d> points;
    for (double x = 2.5; x < 10.0; x += 0.02) {
      for (const double side : {-1.0, 1.0}) {
        for (double y = 0.51; y < 0.74; y += 0.04) points.emplace_back(x, side * y, 0.25);
      }
    }
    builder.track(points, planar_pose(0.0, 0.0, 0.0));
    first_sample_x = first_check_x = std::numeric_limits<double>::quiet_NaN();
    for (int k = 0; k <= 100; ++k) {
      const double x = 0.1 * k;
      if (map) {
        builder.update(planar_pose(x, 0.0, 0.0), 0.1 * k, model, map);
      } else {
        builder.update(planar_pose(x, 0.0, 0.0), 0.1 * k, model);
      }
      double checks = 0.0;
      for (std::size_t c = 0; c < undergrowth::WheelCheckedError::kClasses; ++c) {
        checks += builder.map_error().weight(c);
      }
      if (std::isnan(first_sample_x) && !model.dz.empty()) first_sample_x = x;
      if (std::isnan(first_check_x) && checks > 0.0) first_check_x = x;
    }
    return builder.map_error();
  };
  const auto low_map = [](const undergrowth::Position2&) {
    return -0.032;
  };
  double sample_x = 0.0;
  double check_x = 0.0;
  const undergrowth::WheelCheckedError checked = run(low_map, sample_x, check_x);
  const double delay =
      WheelContactModelBuilder<RecordingModel>(undergrowth::example_vehicle(), params)
          .check_delay();
  CHECK(delay == Approx(1.9 + 0.15));  // front to rear patch edge of example_vehicle()
  REQUIRE(std::isfinite(sample_x));
  REQUIRE(std::isfinite(check_x));
  INFO("first sample at x " << sample_x << ", first check at x " << check_x);
  CHECK(check_x - sample_x >= delay - 0.1 - 1e-9);  // not before the vehicle passed
  CHECK(check_x - sample_x <= delay + 0.1 + 1e-9);  // and then at once
  // Every check at depth 0.25 + 0.032 (class 5) with |error| 0.032.
  const std::size_t k = undergrowth::WheelCheckedError::depth_class(0.282);
  REQUIRE(checked.weight(k) >= undergrowth::WheelCheckedError::kMinWeight);
  CHECK(checked.mean_depth(k) == Approx(0.282).margin(1e-9));
  CHECK(checked.median_abs_error(k) >= 0.03);
  CHECK(checked.median_abs_error(k) <= 0.035);
  for (std::size_t c = 0; c < undergrowth::WheelCheckedError::kClasses; ++c) {
    if (c != k) CHECK(checked.weight(c) == 0.0);
  }
  // Without a map (or with one that has no heights) nothing is checked.
  const undergrowth::WheelCheckedError none = run({}, sample_x, check_x);
  CHECK(std::isnan(check_x));
  const auto unknown = [](const undergrowth::Position2&) {
    return std::numeric_limits<double>::quiet_NaN();
  };
  const undergrowth::WheelCheckedError none2 = run(unknown, sample_x, check_x);
  CHECK(std::isnan(check_x));
  CHECK(none.weight(k) == 0.0);
  CHECK(none2.weight(k) == 0.0);
}
