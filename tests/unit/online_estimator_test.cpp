// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/online_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "support/synthetic_drive.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/strided.hpp"
#include "undergrowth/vehicle.hpp"

// Compile every member of the templates we ship.
template class undergrowth::OnlineGroundEstimator<undergrowth::HeightModel<double>>;
template class undergrowth::OnlineGroundEstimator<undergrowth::HeightModel<float>>;

using undergrowth::EstimatorParams;
using undergrowth::Grid;
using undergrowth::GridGeometry;
using undergrowth::HeightModel;
using undergrowth::OnlineGroundEstimator;
using undergrowth::Pose3;
using undergrowth::UpdateResult;
using undergrowth::UpdateTiming;
namespace testing = undergrowth::testing;

static_assert(undergrowth::traits::is_point_source_v<
              undergrowth::TransformedPointView<std::vector<Eigen::Vector3f>>>);

namespace {

// A forward-looking camera (OpenCV axes: x right, y down, z forward) 1.6 m above the base
// origin, 1 m ahead of it, pitched 20 degrees down.
Pose3 camera_on_base() {
  const double pitch = 20.0 * 3.14159265358979323846 / 180.0;
  Pose3 T = Pose3::Identity();
  T.linear().col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  T.linear().col(1) = Eigen::Vector3d(-std::sin(pitch), 0.0, -std::cos(pitch));
  T.linear().col(2) = Eigen::Vector3d(std::cos(pitch), 0.0, -std::sin(pitch));
  T.translation() = Eigen::Vector3d(1.0, 0.0, 1.6);
  return T;
}

struct Field {
  testing::SyntheticTerrain terrain;
  testing::Vegetation vegetation;
};

Field stubble_field() {
  Field f;
  testing::SyntheticTerrainParams surface;
  surface.slope_x = 0.04;
  surface.slope_y = -0.03;
  surface.z0 = 1.5;
  surface.wave_amplitude = 0.15;
  surface.wave_length = 12.0;
  f.terrain = testing::SyntheticTerrain(surface);
  f.vegetation = testing::Vegetation{0.3, 0.015, 0.12};  // mostly stubble tops, some ground
  return f;
}

// A 6 m x 6 m window (the paper's is 10 m) from 0.5 m to 6.5 m ahead of the base keeps the tests
// fast, also under sanitizers.
EstimatorParams test_params() {
  EstimatorParams p;
  p.grid.threads = 1;
  p.grid.cols = 60;
  p.grid.rows = 60;
  p.window_ahead = 3.5;
  return p;
}

struct DriveResult {
  undergrowth::ErrorMetrics estimator;
  undergrowth::ErrorMetrics median;
  undergrowth::ErrorMetrics mean;
  double model_samples = 0.0;
};

// Drives straight along +x at 1.5 m/s, 10 Hz, seeing `per_frame` points of the field from the
// camera; then compares the estimator's map and the per-cell median and mean of every point seen
// in the final window's cells, over the cells with truth, observations and an estimate.
template <typename Model>
DriveResult drive_and_compare(OnlineGroundEstimator<Model>& estimator,
                              const Field& field,
                              int frames,
                              std::size_t per_frame,
                              bool sensor_frame) {
  std::mt19937 rng(11);
  const Pose3 T_base_sensor = camera_on_base();
  std::vector<std::vector<Eigen::Vector3d>> seen;
  for (int k = 0; k < frames; ++k) {
    const double x = 0.15 * k;
    const Pose3 T_world_base = testing::pose_on(field.terrain, x, 0.0, 0.0, 0.95);
    std::vector<Eigen::Vector3d> world = testing::observe(
        field.terrain, field.vegetation, T_world_base, per_frame, 2.0, 10.0, -5.0, 5.0, rng);
    if (sensor_frame) {
      const Pose3 T_world_sensor = T_world_base * T_base_sensor;
      const Pose3 T_sensor_world = T_world_sensor.inverse();
      std::vector<Eigen::Vector3f> sensor;
      sensor.reserve(world.size());
      for (const Eigen::Vector3d& p : world) {
        const Eigen::Vector3d q = T_sensor_world * p;
        sensor.push_back(q.cast<float>());
      }
      sensor.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0F, 1.0F);  // skipped
      estimator.update(sensor, T_world_sensor, T_world_base, 0.1 * k);
    } else {
      estimator.update_world(world, T_world_base, 0.1 * k);
    }
    seen.push_back(std::move(world));
  }
  const GridGeometry g = estimator.grid().geometry();
  undergrowth::BaselineAccumulator baseline(g);
  for (const auto& frame : seen) baseline.insert(frame);
  const undergrowth::BaselineMaps maps = baseline.maps();
  const Grid<float> est = estimator.height();
  const Grid<float> truth = field.terrain.truth(g);
  std::vector<bool> mask(g.size(), false);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    mask[i] = maps.count.data[i] > 0.0F && std::isfinite(est.data[i]) &&
              std::isfinite(maps.median.data[i]);
  }
  DriveResult r;
  r.estimator = undergrowth::error_metrics(est.data, truth.data, mask);
  r.median = undergrowth::error_metrics(maps.median.data, truth.data, mask);
  r.mean = undergrowth::error_metrics(maps.mean.data, truth.data, mask);
  r.model_samples = estimator.model().sample_weight();
  return r;
}

}  // namespace

TEST_CASE("TransformedPointView transforms points and passes weights through", "[estimator]") {
  const std::vector<Eigen::Vector3f> points = {Eigen::Vector3f(1.0F, 2.0F, 3.0F),
                                               Eigen::Vector3f(-1.0F, 0.5F, 0.0F)};
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.3, 1.0).normalized()).matrix();
  T.translation() = Eigen::Vector3d(10.0, -4.0, 0.5);
  const auto view = undergrowth::transformed(points, T);
  REQUIRE(undergrowth::traits::size(view) == 2);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d expected = T * points[i].cast<double>();
    CHECK(undergrowth::traits::point(view, i).isApprox(expected, 1e-12));
    CHECK(undergrowth::traits::weight(view, i) == 1.0);
  }
}

TEST_CASE("EstimatorParams and the estimator reject invalid values", "[estimator]") {
  const undergrowth::VehicleGeometry vehicle = undergrowth::example_vehicle();
  EstimatorParams p = test_params();
  REQUIRE_NOTHROW(p.validate());
  SECTION("bin sizes differ") {
    p.grid.bin_size = 0.02;
  }
  SECTION("window_ahead") {
    p.window_ahead = std::numeric_limits<double>::infinity();
  }
  SECTION("recenter_distance") {
    p.recenter_distance = -1.0;
  }
  SECTION("anchor") {
    p.grid_anchor.x() = std::numeric_limits<double>::quiet_NaN();
  }
  SECTION("nested model params") {
    p.model.bin_size = 0.0;
  }
  SECTION("nested builder params") {
    p.builder.cell_size = -1.0;
  }
  SECTION("nested grid params") {
    p.grid.rows = 0;
  }
  CHECK_THROWS_AS(p.validate(), std::invalid_argument);
  CHECK_THROWS_AS(OnlineGroundEstimator<>(vehicle, p), std::invalid_argument);
}

TEST_CASE("The estimator rejects a warm-start model with another bin size and bad poses",
          "[estimator]") {
  const undergrowth::VehicleGeometry vehicle = undergrowth::example_vehicle();
  undergrowth::HeightModelParams mp;
  mp.bin_size = 0.02;
  CHECK_THROWS_AS(OnlineGroundEstimator<>(vehicle, test_params(), HeightModel<double>(mp)),
                  std::invalid_argument);
  OnlineGroundEstimator<> estimator(vehicle, test_params());
  const std::vector<Eigen::Vector3d> none;
  Pose3 bad = Pose3::Identity();
  bad.translation().y() = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(estimator.update_world(none, bad, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(estimator.update(none, bad, Pose3::Identity(), 0.0), std::invalid_argument);
  CHECK_THROWS_AS(
      estimator.update_world(none, Pose3::Identity(), std::numeric_limits<double>::infinity()),
      std::invalid_argument);
  CHECK(estimator.frames() == 0);
}

namespace {

// The message of the std::invalid_argument that `f` throws ("<none>" / "<other>" otherwise).
template <typename F>
std::string invalid_argument_from(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (...) {
    return "<other exception>";
  }
  return "<no exception>";
}

}  // namespace

TEST_CASE("update rejects a pose whose rotation is not a rotation, naming the argument",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<Eigen::Vector3d> points{Eigen::Vector3d(3.0, 0.0, 0.0)};
  Pose3 bad = Pose3::Identity();
  std::string problem;
  SECTION("scaled by 1 + 1e-5") {
    bad.linear() *= 1.0 + 1e-5;
    problem = "not orthonormal";
  }
  SECTION("sheared") {
    bad.linear()(0, 1) = 0.01;
    problem = "not orthonormal";
  }
  SECTION("a reflection") {
    bad.linear()(1, 1) = -1.0;
    problem = "reflection";
  }
  SECTION("a projective last row") {
    bad.matrix()(3, 0) = 0.5;
    problem = "last row";
  }
  CHECK_THAT(invalid_argument_from([&] { estimator.update_world(points, bad, 0.0); }),
             Catch::Contains("T_world_base") && Catch::Contains(problem));
  CHECK_THAT(invalid_argument_from([&] { estimator.update(points, bad, Pose3::Identity(), 0.0); }),
             Catch::Contains("T_world_sensor") && Catch::Contains(problem));
  CHECK_THAT(invalid_argument_from([&] { estimator.update(points, Pose3::Identity(), bad, 0.0); }),
             Catch::Contains("T_world_base") && Catch::Contains(problem));
  CHECK(estimator.frames() == 0);
  // Rounding-level errors (a quaternion normalised in double) are fine.
  Pose3 fine = Pose3::Identity();
  fine.linear() = Eigen::Quaterniond(0.9, 0.1, -0.2, 0.3).normalized().toRotationMatrix();
  fine.linear()(0, 0) += 1e-9;
  CHECK_NOTHROW(estimator.update_world(points, fine, 0.0));
  CHECK(estimator.frames() == 1);
}

TEST_CASE("update rejects a base pose that is not upright (sensor and base poses swapped)",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<Eigen::Vector3d> points{Eigen::Vector3d(3.0, 0.0, 0.0)};
  const Pose3 T_world_base = Pose3::Identity();
  const Pose3 T_world_sensor = T_world_base * camera_on_base();  // z forward, pitched down
  // Swapped: the camera's pose given as the base's.
  CHECK_THAT(
      invalid_argument_from([&] { estimator.update(points, T_world_base, T_world_sensor, 0.0); }),
      Catch::Contains("T_world_base") && Catch::Contains("from world up"));
  CHECK_THAT(invalid_argument_from([&] { estimator.update_world(points, T_world_sensor, 0.0); }),
             Catch::Contains("T_world_base"));
  // Upside down (a z-down world) and tipped 65 degrees: rejected; 55 degrees of slope: fine.
  const auto tipped = [](double deg) {
    Pose3 T = Pose3::Identity();
    T.linear() = Eigen::AngleAxisd(deg * 3.14159265358979323846 / 180.0,
                                   Eigen::Vector3d(0.3, 1.0, 0.0).normalized())
                     .toRotationMatrix();
    return T;
  };
  CHECK_THROWS_AS(estimator.update_world(points, tipped(180.0), 0.0), std::invalid_argument);
  CHECK_THROWS_AS(estimator.update_world(points, tipped(65.0), 0.0), std::invalid_argument);
  CHECK(estimator.frames() == 0);
  CHECK_NOTHROW(estimator.update_world(points, tipped(55.0), 0.0));
  CHECK_NOTHROW(estimator.update(points, T_world_sensor, T_world_base, 0.1));
  CHECK(estimator.frames() == 2);
}

TEST_CASE("update rejects time going backwards and accepts a repeated time",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<Eigen::Vector3d> none;
  REQUIRE_NOTHROW(estimator.update_world(none, Pose3::Identity(), 5.0));
  CHECK_NOTHROW(estimator.update_world(none, Pose3::Identity(), 5.0));
  CHECK_THAT(invalid_argument_from([&] { estimator.update_world(none, Pose3::Identity(), 4.9); }),
             Catch::Contains("time went backwards"));
  CHECK_THROWS_AS(estimator.update(none, Pose3::Identity(), Pose3::Identity(), 0.0),
                  std::invalid_argument);
  CHECK(estimator.frames() == 2);
  CHECK_NOTHROW(estimator.update_world(none, Pose3::Identity(), 5.1));
  CHECK(estimator.frames() == 3);
}

TEST_CASE("update rejects a malformed StridedPointView instead of reading record 0 again",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<float> xyz{3.0F, 0.0F, 0.1F, 3.1F, 0.2F, 0.1F};
  undergrowth::StridedPointView view;  // default: stride 0, no data
  std::string problem;
  SECTION("stride 0 over real data") {
    view.data = reinterpret_cast<const std::uint8_t*>(xyz.data());
    view.count = 2;
    problem = "stride";
  }
  SECTION("null data with a nonzero count") {
    view.count = 2;
    view.stride = 12;
    problem = "null";
  }
  SECTION("default-constructed, stride 0") {
    problem = "stride";
  }
  CHECK_THAT(invalid_argument_from(
                 [&] { estimator.update(view, Pose3::Identity(), Pose3::Identity(), 0.0); }),
             Catch::Contains("points_sensor") && Catch::Contains(problem));
  CHECK_THAT(invalid_argument_from([&] { estimator.update_world(view, Pose3::Identity(), 0.0); }),
             Catch::Contains("points_world") && Catch::Contains(problem));
  CHECK(estimator.frames() == 0);
  const undergrowth::StridedPointView good =
      undergrowth::make_strided_view(xyz.data(), 2, 12, 0, 4, 8);
  const UpdateResult r = estimator.update(good, Pose3::Identity(), Pose3::Identity(), 0.0);
  CHECK(r.stats.points == 2);
  CHECK(r.stats.used == 2);
}

TEST_CASE("update returns how many points it used, skipped as non-finite, found outside",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  // The 6 m x 6 m window is centred 3.5 m ahead of the base at the origin.
  std::vector<Eigen::Vector3d> world;
  for (int i = 0; i < 40; ++i) world.emplace_back(1.0 + 0.1 * i, -1.0 + 0.05 * i, 0.02);  // in
  for (int i = 0; i < 7; ++i) world.emplace_back(30.0 + i, 0.0, 0.0);  // beyond the window
  world.emplace_back(3.0, 0.0, 1e12);                                  // beyond the height range
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 3; ++i) world.emplace_back(3.0, nan, 0.0);
  world.emplace_back(std::numeric_limits<double>::infinity(), 0.0, 0.0);
  const UpdateResult r = estimator.update_world(world, Pose3::Identity(), 0.0);
  CHECK(r.stats.points == 52);
  CHECK(r.stats.used == 40);
  CHECK(r.stats.non_finite == 4);
  CHECK(r.stats.outside_window == 8);
  CHECK(r.stats.contact_samples == 0);  // nothing under the wheels yet
  CHECK(r.total_ms >= 0.0);
  // Through the sensor-frame entry: the same counts, with the points moved into a sensor frame.
  const Pose3 T_world_sensor = camera_on_base();
  std::vector<Eigen::Vector3f> sensor;
  for (const Eigen::Vector3d& p : world)
    sensor.push_back((T_world_sensor.inverse() * p).cast<float>());
  const UpdateResult s = estimator.update(sensor, T_world_sensor, Pose3::Identity(), 0.1);
  CHECK(s.stats.points == 52);
  CHECK(s.stats.used == 40);
  CHECK(s.stats.non_finite == 4);
  CHECK(s.stats.outside_window == 8);
  // Callers that only want the timings keep compiling.
  const UpdateTiming t = estimator.update_world(world, Pose3::Identity(), 0.2);
  CHECK(t.total_ms >= 0.0);
}

TEST_CASE("The estimator places the window ahead of the vehicle", "[estimator]") {
  EstimatorParams p = test_params();
  p.recenter_distance = 0.0;
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p);
  const std::vector<Eigen::Vector3d> none;
  const double yaw = 0.5;
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(100.0, -20.0, 3.0);
  const UpdateTiming timing = estimator.update_world(none, T, 0.0);
  CHECK(timing.total_ms >= 0.0);
  const GridGeometry g = estimator.grid().geometry();
  const undergrowth::Position2 wanted(100.0 + p.window_ahead * std::cos(yaw),
                                      -20.0 + p.window_ahead * std::sin(yaw));
  CHECK(undergrowth::window_centre(T, p.window_ahead).isApprox(wanted, 1e-12));
  const auto cell = g.cell_of(wanted);
  REQUIRE(cell.has_value());
  CHECK(cell->col == g.cols / 2);
  CHECK(cell->row == g.rows / 2);
  // No data yet: unknown everywhere.
  const Grid<float> h = estimator.height();
  CHECK(std::all_of(h.data.begin(), h.data.end(), [](float v) { return std::isnan(v); }));
}

TEST_CASE("The estimator beats the per-cell median on a synthetic stubble field", "[estimator]") {
  const Field field = stubble_field();
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const DriveResult r = drive_and_compare(estimator, field, 100, 2000, true);
  INFO("estimator ME " << 1e3 * r.estimator.mean_error << " mm, RMSE " << 1e3 * r.estimator.rmse
                       << " mm, P95 " << 1e3 * r.estimator.p95_abs_error << " mm");
  INFO("median    ME " << 1e3 * r.median.mean_error << " mm, RMSE " << 1e3 * r.median.rmse
                       << " mm, P95 " << 1e3 * r.median.p95_abs_error << " mm");
  INFO("mean      ME " << 1e3 * r.mean.mean_error << " mm, RMSE " << 1e3 * r.mean.rmse << " mm");
  INFO("cells " << r.estimator.cells << ", model samples " << r.model_samples);
  // Measured (gcc 12 Release, seed 11, GroundGrid defaults of commit 7955d77): estimator ME -1.1
  // / RMSE 19.6 / P95 36.3 mm, median 50.3 / 62.4 / 119.5 mm, mean 84.6 / 92.7 mm, over all 3600
  // cells of the final window (earlier sampler defaults: estimator 5.8 / 32.3 / 58.1 mm).
  REQUIRE(r.estimator.cells > 2500);
  CHECK(r.model_samples > 1000.0);
  CHECK(r.estimator.rmse < 0.6 * r.median.rmse);
  CHECK(std::abs(r.estimator.mean_error) < 0.25 * std::abs(r.median.mean_error));
  CHECK(std::abs(r.estimator.mean_error) < 0.015);
  CHECK(r.estimator.p95_abs_error < r.median.p95_abs_error);
  CHECK(estimator.frames() == 100);
  CHECK(estimator.builder().tracked() <= estimator.params().builder.max_tracked_points);
}

TEST_CASE("Sensor-frame and world-frame input give the same maps", "[estimator]") {
  const Field field = stubble_field();
  OnlineGroundEstimator<> by_sensor(undergrowth::example_vehicle(), test_params());
  OnlineGroundEstimator<> by_world(undergrowth::example_vehicle(), test_params());
  const DriveResult a = drive_and_compare(by_sensor, field, 25, 1500, true);
  const DriveResult b = drive_and_compare(by_world, field, 25, 1500, false);
  CHECK(a.model_samples == Approx(b.model_samples).epsilon(0.01));
  const Grid<float> ha = by_sensor.height();
  const Grid<float> hb = by_world.height();
  REQUIRE(ha.data.size() == hb.data.size());
  std::size_t known = 0;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < ha.data.size(); ++i) {
    CHECK(std::isfinite(ha.data[i]) == std::isfinite(hb.data[i]));
    if (!std::isfinite(ha.data[i])) continue;
    ++known;
    if (std::abs(ha.data[i] - hb.data[i]) > 0.005F) ++differ;
  }
  INFO("known " << known << ", differ by > 5 mm " << differ);
  CHECK(known > 1500);
  CHECK(static_cast<double>(differ) < 0.02 * static_cast<double>(known));
}

TEST_CASE("The estimator without learning keeps its warm-start model", "[estimator]") {
  EstimatorParams p = test_params();
  p.learn_model = false;
  HeightModel<double> warm(p.model);
  warm.add(0.05, 10.0);
  const std::vector<double> before = warm.log_table();
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p, warm);
  const Field field = stubble_field();
  std::mt19937 rng(2);
  for (int k = 0; k < 10; ++k) {
    const Pose3 T = testing::pose_on(field.terrain, 0.15 * k, 0.0, 0.0, 0.95);
    estimator.update_world(
        testing::observe(field.terrain, field.vegetation, T, 2000, 2.0, 10.0, -5.0, 5.0, rng), T,
        0.1 * k);
  }
  CHECK(estimator.builder().tracked() == 0);
  CHECK(estimator.model().sample_weight() == 10.0);
  CHECK(estimator.model().log_table() == before);
  const Grid<float> counts = estimator.observation_count();
  double total = 0.0;
  for (const float c : counts.data) total += static_cast<double>(c);
  CHECK(total > 5000.0);  // of 20,000 points, those that fell in the window
}

TEST_CASE("The estimator's memory stays bounded over a long drive", "[estimator]") {
  EstimatorParams p = test_params();
  p.grid.cols = 40;  // a small window keeps the test fast; the bound argument is the same
  p.grid.rows = 40;
  p.grid.sweeps_per_update = 1;
  p.window_ahead = 2.5;
  p.builder.max_tracked_points = 5000;
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p);
  const Field field = stubble_field();
  std::mt19937 rng(4);
  std::size_t bytes_at_100 = 0;
  std::size_t peak_bytes = 0;
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
  for (int k = 0; k < 300; ++k) {
    const Pose3 T = testing::pose_on(field.terrain, x, y, yaw, 0.95);
    estimator.update_world(
        testing::observe(field.terrain, field.vegetation, T, 800, 1.0, 6.0, -3.0, 3.0, rng), T,
        0.1 * k);
    REQUIRE(estimator.builder().tracked() <= 5000);
    peak_bytes = std::max(peak_bytes, estimator.memory_bytes());
    if (k == 99) bytes_at_100 = peak_bytes;
    yaw += (k / 75) % 2 == 0 ? 0.04 : -0.06;
    x += 0.2 * std::cos(yaw);
    y += 0.2 * std::sin(yaw);
  }
  INFO("bytes after 100 frames " << bytes_at_100 << ", peak over 300 " << peak_bytes);
  CHECK(static_cast<double>(peak_bytes) < 1.25 * static_cast<double>(bytes_at_100));
}

// Hidden: ./model_test "[.benchmark]" -- memory and per-stage time over 10,000 frames with the
// default (paper-sized) parameters. Prints a table; asserts only the memory bound.
TEST_CASE("Estimator memory and timing over 10,000 frames", "[.benchmark][estimator]") {
  EstimatorParams p;
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p);
  const Field field = stubble_field();
  std::mt19937 rng(8);
  UpdateTiming sum;
  std::size_t peak_bytes = 0;
  std::size_t peak_tracked = 0;
  std::size_t peak_grid = 0;
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
  const Pose3 T_base_sensor = camera_on_base();
  std::printf("%8s %12s %12s %12s %10s %10s\n", "frames", "memory_B", "grid_B", "builder_B",
              "tracked", "mean_ms");
  for (int k = 1; k <= 10000; ++k) {
    const Pose3 T = testing::pose_on(field.terrain, x, y, yaw, 0.95);
    const std::vector<Eigen::Vector3d> world =
        testing::observe(field.terrain, field.vegetation, T, 10000, 2.0, 10.0, -5.0, 5.0, rng);
    const Pose3 T_world_sensor = T * T_base_sensor;
    const Pose3 T_sensor_world = T_world_sensor.inverse();
    std::vector<Eigen::Vector3f> sensor;
    sensor.reserve(world.size());
    for (const Eigen::Vector3d& q : world) sensor.push_back((T_sensor_world * q).cast<float>());
    const UpdateTiming t = estimator.update(sensor, T_world_sensor, T, 0.1 * k);
    sum.model_construction_ms += t.model_construction_ms;
    sum.histogram_ms += t.histogram_ms;
    sum.initialisation_ms += t.initialisation_ms;
    sum.resampling_ms += t.resampling_ms;
    sum.other_ms += t.other_ms;
    sum.total_ms += t.total_ms;
    peak_bytes = std::max(peak_bytes, estimator.memory_bytes());
    peak_grid = std::max(peak_grid, estimator.grid().memory_bytes());
    peak_tracked = std::max(peak_tracked, estimator.builder().tracked());
    if (k % 1000 == 0) {
      std::printf("%8d %12zu %12zu %12zu %10zu %10.2f\n", k, estimator.memory_bytes(),
                  estimator.grid().memory_bytes(), estimator.builder().memory_bytes(),
                  estimator.builder().tracked(), sum.total_ms / k);
    }
    // A long tour: gentle S-bends at 1.5 m/s.
    yaw += 0.1 * 0.15 * std::sin(0.002 * k);
    x += 0.15 * std::cos(yaw);
    y += 0.15 * std::sin(yaw);
  }
  const double n = 10000.0;
  std::printf("peak memory %zu B (grid %zu B), peak tracked points %zu\n", peak_bytes, peak_grid,
              peak_tracked);
  std::printf(
      "mean ms per update: model %.3f, histogram %.3f, init %.3f, resample %.3f, "
      "other %.3f, total %.3f\n",
      sum.model_construction_ms / n, sum.histogram_ms / n, sum.initialisation_ms / n,
      sum.resampling_ms / n, sum.other_ms / n, sum.total_ms / n);
  CHECK(peak_tracked <= p.builder.max_tracked_points);
}

TEST_CASE("update rejects a base pose whose window centre is beyond 1e8 m (naming the pose)",
          "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<Eigen::Vector3d> points{Eigen::Vector3d(3.0, 0.0, 0.0)};
  for (const Eigen::Vector3d& t :
       {Eigen::Vector3d(1e30, 0.0, 0.0), Eigen::Vector3d(0.0, -1e30, 0.0),
        Eigen::Vector3d(1e8, 0.0, 0.0)}) {  // + 3.5 m ahead: beyond
    Pose3 far = Pose3::Identity();
    far.translation() = t;
    const std::string message =
        invalid_argument_from([&] { (void)estimator.update_world(points, far, 0.0); });
    INFO(message);
    CHECK(message.find("T_world_base") != std::string::npos);
    CHECK(message.find("1e8 m") != std::string::npos);
  }
  CHECK(estimator.frames() == 0);
  Pose3 near_bound = Pose3::Identity();
  near_bound.translation() = Eigen::Vector3d(-1e8, 0.0, 0.0);  // centre at -1e8 + 3.5 m: fine
  CHECK(estimator.update_world(points, near_bound, 0.0).stats.points == 1);
}

TEST_CASE("update counts points at 1e30 as outside the window", "[estimator][validation]") {
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), test_params());
  const std::vector<Eigen::Vector3d> points{Eigen::Vector3d(3.0, 0.0, 0.0),
                                            Eigen::Vector3d(1e30, 0.0, 0.0),
                                            Eigen::Vector3d(0.0, -1e30, 0.0)};
  const UpdateResult r = estimator.update_world(points, Pose3::Identity(), 0.0);
  CHECK(r.stats.used == 1);
  CHECK(r.stats.outside_window == 2);
}

TEST_CASE("GroundGrid::center_on rejects a position beyond 1e8 m of its anchor",
          "[estimator][validation]") {
  undergrowth::GroundGrid<> grid(test_params().grid, undergrowth::Position2(10.0, 0.0));
  CHECK_THROWS_AS(grid.center_on(undergrowth::Position2(1e30, 0.0)), std::invalid_argument);
  CHECK_THROWS_AS(grid.center_on(undergrowth::Position2(10.0, 1.0001e8)), std::invalid_argument);
  grid.center_on(undergrowth::Position2(10.0 + 1e8, 0.0));
  CHECK(grid.geometry().origin.x() > 1e8 - 10.0);
}

namespace {

// Drives `frames` frames straight along +x over `field` (world-frame points, seed 5) with the base
// pose reported `base_above` metres up its own z axis from the ground (a ROS base_link above the
// contact plane); the points are the same whatever base_above is.
void drive_with_raised_base(OnlineGroundEstimator<>& estimator,
                            const Field& field,
                            int frames,
                            double base_above) {
  std::mt19937 rng(5);
  for (int k = 0; k < frames; ++k) {
    const Pose3 T_ground = testing::pose_on(field.terrain, 0.15 * k, 0.0, 0.0, 0.95);
    const std::vector<Eigen::Vector3d> world = testing::observe(
        field.terrain, field.vegetation, T_ground, 1500, 2.0, 10.0, -5.0, 5.0, rng);
    const Pose3 T_world_base = T_ground * Eigen::Translation3d(0.0, 0.0, base_above);
    estimator.update_world(world, T_world_base, 0.1 * k);
  }
}

}  // namespace

TEST_CASE("A base frame 0.3 m above the ground with contact_height -0.3 gives the same map",
          "[estimator][contact_height]") {
  const Field field = stubble_field();  // sloped both ways: the base is tilted
  OnlineGroundEstimator<> on_ground(undergrowth::example_vehicle(), test_params());
  drive_with_raised_base(on_ground, field, 40, 0.0);
  undergrowth::VehicleGeometry raised_vehicle = undergrowth::example_vehicle();
  raised_vehicle.contact_height = -0.3;
  OnlineGroundEstimator<> raised(raised_vehicle, test_params());
  drive_with_raised_base(raised, field, 40, 0.3);
  OnlineGroundEstimator<> unknown(undergrowth::example_vehicle(), test_params());  // key missing
  drive_with_raised_base(unknown, field, 40, 0.3);

  // The model learns the same samples, so the sampler draws the same maps.
  REQUIRE(on_ground.model().sample_weight() > 500.0);
  CHECK(raised.model().sample_weight() == Approx(on_ground.model().sample_weight()));
  CHECK(raised.builder().samples_added() == on_ground.builder().samples_added());
  const Grid<float> a = on_ground.height();
  const Grid<float> b = raised.height();
  const Grid<float> c = unknown.height();
  CHECK(b.geometry.origin == a.geometry.origin);
  REQUIRE(a.data.size() == b.data.size());
  std::size_t known = 0;
  double worst = 0.0;
  double shift_unknown = 0.0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    CHECK(std::isfinite(a.data[i]) == std::isfinite(b.data[i]));
    if (!std::isfinite(a.data[i]) || !std::isfinite(b.data[i])) continue;
    ++known;
    worst = std::max(worst, static_cast<double>(std::abs(a.data[i] - b.data[i])));
    if (std::isfinite(c.data[i])) shift_unknown += static_cast<double>(c.data[i] - a.data[i]);
  }
  shift_unknown /= static_cast<double>(known);
  INFO("known " << known << ", largest difference " << worst * 1e3 << " mm; without the key "
                << "the map moves by " << shift_unknown * 1e3 << " mm");
  REQUIRE(known > 1500);
  CHECK(worst < 1e-4);
  // Without contact_height the same drive gives a lifted map: the model learns that points sit
  // 0.3 m below the ground (measured +34 mm; the sampler's bounds near the observed heights keep
  // it from moving the whole 0.3 m).
  CHECK(shift_unknown > 0.02);
}

TEST_CASE("A warm-start model enters with at most warm_start_weight", "[estimator][warm_start]") {
  EstimatorParams p = test_params();
  HeightModel<double> heavy(p.model);
  heavy.add(0.05, 50000.0);
  heavy.add(0.02, 10000.0);
  REQUIRE(heavy.sample_weight() == 60000.0);
  const double share = heavy.probability(55);  // the 0.05 bin's probability

  const OnlineGroundEstimator<> capped(undergrowth::example_vehicle(), p, heavy);
  CHECK(p.warm_start_weight == 2000.0);  // the documented default
  CHECK(capped.model().sample_weight() == Approx(2000.0));
  CHECK(capped.model().probability(55) == Approx(share));  // shape kept

  p.warm_start_weight = 500.0;
  CHECK(OnlineGroundEstimator<>(undergrowth::example_vehicle(), p, heavy).model().sample_weight() ==
        Approx(500.0));
  p.warm_start_weight = std::numeric_limits<double>::infinity();  // no cap
  CHECK(OnlineGroundEstimator<>(undergrowth::example_vehicle(), p, heavy).model().sample_weight() ==
        60000.0);
  p.warm_start_weight = 0.0;
  CHECK_THROWS_AS(OnlineGroundEstimator<>(undergrowth::example_vehicle(), p, heavy),
                  std::invalid_argument);
  p.warm_start_weight = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(p.validate(), std::invalid_argument);
}

namespace {

using undergrowth::GroundState;

/// 8 points per cell of flat ground (z ~ N(0, 5 mm)) at random places in the local cells
/// [c0, c1) x [r0, r1) of `g`.
void add_patch(const GridGeometry& g,
               int c0,
               int c1,
               int r0,
               int r1,
               std::mt19937& rng,
               std::vector<Eigen::Vector3d>& out) {
  std::uniform_real_distribution<double> u(0.05, 0.95);
  std::normal_distribution<double> z(0.0, 0.005);
  for (int r = r0; r < r1; ++r) {
    for (int c = c0; c < c1; ++c) {
      for (int i = 0; i < 8; ++i) {
        const double x = g.origin.x() + g.resolution * (c + u(rng));
        const double y = g.origin.y() + g.resolution * (r + u(rng));
        out.emplace_back(x, y, z(rng));
      }
    }
  }
}

/// Chebyshev distance [cells] from each cell to the nearest cell with count > 0 (1e6 if none).
std::vector<int> distance_to_data(const Grid<float>& count) {
  std::vector<int> d(count.data.size(), 1000000);
  for (int r = 0; r < count.rows(); ++r) {
    for (int c = 0; c < count.cols(); ++c) {
      for (int rr = 0; rr < count.rows(); ++rr) {
        for (int cc = 0; cc < count.cols(); ++cc) {
          if (count(rr, cc) > 0.0F) {
            const auto i = static_cast<std::size_t>(r) * static_cast<std::size_t>(count.cols()) +
                           static_cast<std::size_t>(c);
            d[i] = std::min(d[i], std::max(std::abs(rr - r), std::abs(cc - c)));
          }
        }
      }
    }
  }
  return d;
}

/// Cells of `states` (the estimator's cell_states()) that break the contract with height() and
/// observation_count(): 0 exactly where the height is NaN, 1 exactly where the count is > 0.
std::size_t contract_violations(const OnlineGroundEstimator<>& estimator) {
  const Grid<std::uint8_t> states = estimator.cell_states();
  const Grid<float> h = estimator.height();
  const Grid<float> count = estimator.observation_count();
  std::size_t bad = 0;
  for (std::size_t i = 0; i < states.data.size(); ++i) {
    const auto s = static_cast<GroundState>(states.data[i]);
    if (states.data[i] > undergrowth::kGroundStateMax) ++bad;
    if ((s == GroundState::kUnknown) != std::isnan(h.data[i])) ++bad;
    if ((s == GroundState::kMeasured) != (count.data[i] > 0.0F)) ++bad;
  }
  return bad;
}

}  // namespace

TEST_CASE("The public state encoding maps the sampler's states", "[estimator][state]") {
  using undergrowth::CellState;
  using undergrowth::to_ground_state;
  CHECK(static_cast<int>(GroundState::kUnknown) == 0);
  CHECK(static_cast<int>(GroundState::kMeasured) == 1);
  CHECK(static_cast<int>(GroundState::kBridged) == 2);
  CHECK(static_cast<int>(GroundState::kFrozen) == 3);
  CHECK(to_ground_state(CellState::kUnknown) == GroundState::kUnknown);
  CHECK(to_ground_state(CellState::kPending) == GroundState::kUnknown);  // no estimate yet
  CHECK(to_ground_state(CellState::kObserved) == GroundState::kMeasured);
  CHECK(to_ground_state(CellState::kBridged) == GroundState::kBridged);
  CHECK(to_ground_state(CellState::kFrozen) == GroundState::kFrozen);
}

TEST_CASE(
    "bridge_between_data (default): a gap between two patches is filled, the data's edge is not "
    "extended",
    "[estimator][state]") {
  EstimatorParams p = test_params();
  p.learn_model = false;
  REQUIRE(p.grid.bridge_between_data);
  const int radius = p.grid.bridge_radius;
  REQUIRE(radius == 5);
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p);
  const std::vector<Eigen::Vector3d> none;
  estimator.update_world(none, Pose3::Identity(), 0.0);
  const GridGeometry g = estimator.grid().geometry();
  std::mt19937 rng(7);
  // Patch A: cols [10, 15), patch B: cols [24, 29), both rows [10, 15): a 9-cell gap (cols
  // 15-23, the widest that 2 * radius - 1 allows). Patch C: cols [40, 45) x rows [40, 45), alone.
  // Patches D, cols [10, 15), and E, cols [25, 30), both rows [30, 35): a 10-cell gap (cols
  // 15-24), too wide. A-D and B-E are 15 rows apart, too far as well.
  std::vector<Eigen::Vector3d> pts;
  add_patch(g, 10, 15, 10, 15, rng, pts);
  add_patch(g, 24, 29, 10, 15, rng, pts);
  add_patch(g, 40, 45, 40, 45, rng, pts);
  add_patch(g, 10, 15, 30, 35, rng, pts);
  add_patch(g, 25, 30, 30, 35, rng, pts);
  estimator.update_world(pts, Pose3::Identity(), 0.1);
  CHECK(contract_violations(estimator) == 0);
  const Grid<std::uint8_t> s = estimator.cell_states();
  const auto state = [&](int r, int c) {
    return static_cast<GroundState>(s(r, c));
  };
  std::size_t measured = 0;
  std::size_t bridged = 0;
  for (int r = 0; r < s.rows(); ++r) {
    for (int c = 0; c < s.cols(); ++c) {
      measured += static_cast<std::size_t>(state(r, c) == GroundState::kMeasured);
      const bool in_gap = r >= 10 && r < 15 && c >= 15 && c < 24;
      if (state(r, c) == GroundState::kBridged) {
        ++bridged;
        INFO("bridged cell " << r << "," << c);
        CHECK(in_gap);
      }
      if (in_gap) CHECK(state(r, c) == GroundState::kBridged);
    }
  }
  CHECK(measured == 5 * 25);
  CHECK(bridged == 9 * 5);
  // Beside a patch, within bridge_radius of it, but with nothing on the other side: unknown.
  CHECK(state(12, 9) == GroundState::kUnknown);
  CHECK(state(7, 12) == GroundState::kUnknown);
  CHECK(state(42, 46) == GroundState::kUnknown);
  CHECK(state(32, 20) == GroundState::kUnknown);  // the 10-cell gap
  const Grid<float> h = estimator.height();
  CHECK(std::isnan(h(12, 9)));
  CHECK(std::isfinite(h(12, 19)));
  // A bridged cell's std includes the gap's random-walk variance sigma_g^2 d1 d2 / (d1 + d2):
  // the middle of the gap (5 steps to either side: 2.5) more than next to A (1 and 9: 0.9).
  const Grid<float> sd = estimator.height_std();
  const double sg = p.grid.sigma_g;
  CHECK(sd(12, 19) >= sg * std::sqrt(2.5) - 1e-6);
  CHECK(sd(12, 15) >= sg * std::sqrt(0.9) - 1e-6);
  CHECK(sd(12, 12) < sd(12, 19));  // measured: the samples' spread alone

  // bridge_between_data: false, the same frame: everything within bridge_radius is bridged,
  // including cells past the data's edge.
  p.grid.bridge_between_data = false;
  OnlineGroundEstimator<> one_sided(undergrowth::example_vehicle(), p);
  one_sided.update_world(none, Pose3::Identity(), 0.0);
  one_sided.update_world(pts, Pose3::Identity(), 0.1);
  const Grid<std::uint8_t> s1 = one_sided.cell_states();
  CHECK(static_cast<GroundState>(s1(12, 9)) == GroundState::kBridged);
  CHECK(static_cast<GroundState>(s1(42, 46)) == GroundState::kBridged);
}

TEST_CASE(
    "cell_states() with bridge_between_data false: measured on data, bridged up to "
    "bridge_radius and never farther, frozen once the data expire",
    "[estimator][state]") {
  EstimatorParams p = test_params();
  p.learn_model = false;
  p.grid.bridge_between_data = false;
  p.grid.horizon_frames = 3;
  const int radius = p.grid.bridge_radius;
  REQUIRE(radius == 5);  // the patches below are laid out for it
  OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), p);
  const std::vector<Eigen::Vector3d> none;
  estimator.update_world(none, Pose3::Identity(), 0.0);  // places the window (it stays put)
  const GridGeometry g = estimator.grid().geometry();
  {
    const Grid<std::uint8_t> s0 = estimator.cell_states();
    CHECK(s0.geometry.origin == g.origin);
    CHECK(s0.rows() == g.rows);
    CHECK(s0.cols() == g.cols);
    CHECK(std::all_of(s0.data.begin(), s0.data.end(), [](std::uint8_t v) { return v == 0; }));
  }
  std::mt19937 rng(5);
  // Patch A: cols [10, 15), patch B: cols [25, 30), both rows [10, 15): 10 cells apart, so every
  // gap cell is within 5 cells of one of them; the rest of the 60 x 60 window is far from both.
  const auto frame = [&](bool with_a) {
    std::vector<Eigen::Vector3d> pts;
    if (with_a) add_patch(g, 10, 15, 10, 15, rng, pts);
    add_patch(g, 25, 30, 10, 15, rng, pts);
    return pts;
  };
  double t = 0.0;
  std::vector<int> d_first;  // distance to data while both patches are there
  for (int k = 0; k < 3; ++k) {
    estimator.update_world(frame(true), Pose3::Identity(), t += 0.1);
    CHECK(contract_violations(estimator) == 0);
    const Grid<std::uint8_t> s = estimator.cell_states();
    d_first = distance_to_data(estimator.observation_count());
    std::size_t wrong = 0;
    std::size_t bridged = 0;
    std::size_t unknown = 0;
    for (std::size_t i = 0; i < s.data.size(); ++i) {
      const int d = d_first[i];
      const GroundState want = d == 0        ? GroundState::kMeasured
                               : d <= radius ? GroundState::kBridged
                                             : GroundState::kUnknown;
      if (static_cast<GroundState>(s.data[i]) != want) ++wrong;
      bridged += static_cast<std::size_t>(s.data[i] == 2);
      unknown += static_cast<std::size_t>(s.data[i] == 0);
    }
    INFO("frame " << k);
    CHECK(wrong == 0);
    // The patches dilated by 5 cells (rows 5-19, cols 5-34) less the 50 patch cells.
    CHECK(bridged == 15 * 30 - 50);
    CHECK(unknown == 3600 - 15 * 30);
  }
  // Patch A is no longer seen: its points stay for horizon_frames (3) add_frame() calls.
  estimator.update_world(frame(false), Pose3::Identity(), t += 0.1);
  estimator.update_world(frame(false), Pose3::Identity(), t += 0.1);
  CHECK(contract_violations(estimator) == 0);
  const Grid<std::uint8_t> s_before = estimator.cell_states();
  CHECK(s_before(12, 12) == 1);  // A's last points (2 frames ago) are still kept
  const Grid<float> h_before = estimator.height();

  // The next frame expires them: before this update resamples, A and every cell bridged only
  // from A freeze with the estimate they had.
  estimator.update_world(frame(false), Pose3::Identity(), t += 0.1);
  CHECK(contract_violations(estimator) == 0);
  const Grid<std::uint8_t> s = estimator.cell_states();
  const Grid<float> h = estimator.height();
  const std::vector<int> d_now = distance_to_data(estimator.observation_count());
  std::size_t wrong = 0;
  std::size_t frozen = 0;
  std::size_t frozen_measured = 0;  // ... of which were measured before (patch A)
  std::size_t not_kept = 0;
  for (std::size_t i = 0; i < s.data.size(); ++i) {
    const bool had_state = d_first[i] <= radius;
    const GroundState want = d_now[i] == 0        ? GroundState::kMeasured
                             : d_now[i] <= radius ? GroundState::kBridged
                             : had_state          ? GroundState::kFrozen
                                                  : GroundState::kUnknown;
    if (static_cast<GroundState>(s.data[i]) != want) ++wrong;
    if (s.data[i] != 3) continue;
    ++frozen;
    frozen_measured += static_cast<std::size_t>(s_before.data[i] == 1);
    if (!(h.data[i] == h_before.data[i])) ++not_kept;
  }
  CHECK(wrong == 0);
  // A dilated by 5 cells (rows 5-19, cols 5-19) beyond B's reach (cols 20-34): A's own cells,
  // its bridged ring and the gap columns 15-19.
  CHECK(frozen == 15 * 15);
  CHECK(frozen_measured == 25);
  CHECK(not_kept == 0);
  // ... and it stays as it is: frozen cells are not resampled.
  estimator.update_world(frame(false), Pose3::Identity(), t += 0.1);
  const Grid<float> h_later = estimator.height();
  const Grid<std::uint8_t> s_later = estimator.cell_states();
  std::size_t changed = 0;
  for (std::size_t i = 0; i < s.data.size(); ++i) {
    if (s.data[i] == 3 && !(s_later.data[i] == 3 && h_later.data[i] == h.data[i])) ++changed;
  }
  CHECK(changed == 0);
}

TEST_CASE("height_std() is at least the map error the wheels measured at the cell's depth",
          "[estimator][std_from_wheels]") {
  // Dense vegetation: 5 % ground returns under a canopy 0.25 m deep on average.
  Field field = stubble_field();
  field.vegetation.ground_fraction = 0.05;
  field.vegetation.canopy_mean = 0.25;
  EstimatorParams params = test_params();
  params.builder.forgetting_half_life = std::numeric_limits<double>::infinity();  // keep checks
  EstimatorParams plain_params = params;
  plain_params.std_from_wheels = false;
  OnlineGroundEstimator<> calibrated(undergrowth::example_vehicle(), params);
  OnlineGroundEstimator<> plain(undergrowth::example_vehicle(), plain_params);
  drive_and_compare(calibrated, field, 900, 600, false);
  drive_and_compare(plain, field, 900, 600, false);
  const auto same = [](const Grid<float>& a, const Grid<float>& b) {
    return std::equal(a.data.begin(), a.data.end(), b.data.begin(), b.data.end(),
                      [](float x, float y) { return x == y || (std::isnan(x) && std::isnan(y)); });
  };
  CHECK(same(calibrated.height(), plain.height()));  // the std does not change the map
  const Grid<float> sampler = calibrated.grid().height_std();
  CHECK(same(plain.height_std(), plain.grid().height_std()));
  const Grid<float> depth = calibrated.grid().return_depth();
  const Grid<float> count = calibrated.observation_count();
  const Grid<float> height = calibrated.height();
  const Grid<float> std = calibrated.height_std();
  const undergrowth::WheelCheckedError& checks = calibrated.builder().map_error();
  double weight = 0.0;
  double largest = 0.0;
  for (std::size_t c = 0; c < undergrowth::WheelCheckedError::kClasses; ++c) {
    weight += checks.weight(c);
    largest = std::max(largest, checks.weight(c));
  }
  for (std::size_t c = 0; c < undergrowth::WheelCheckedError::kClasses; ++c) {
    UNSCOPED_INFO("class " << c << ": " << checks.weight(c) << " checks, median |error| "
                           << checks.median_abs_error(c) << " m at depth " << checks.mean_depth(c));
  }
  INFO("wheel checks " << weight);
  // 135 m of driving: some depth class has enough checks to set a floor (on this field the
  // wheels find the map about as good as its std says, so the floor rarely binds; what it does
  // where the ground is hidden is measured by `undergrowth evaluate`).
  REQUIRE(largest >= undergrowth::WheelCheckedError::kMinWeight);
  REQUIRE(checks.error_std(0.15) > 0.0);
  std::size_t raised = 0;
  for (std::size_t i = 0; i < std.data.size(); ++i) {
    CHECK(std::isfinite(std.data[i]) == std::isfinite(sampler.data[i]));
    CHECK(std::isfinite(depth.data[i]) == (count.data[i] > 0.0F && std::isfinite(height.data[i])));
    if (!std::isfinite(std.data[i])) continue;
    const auto floor = static_cast<float>(checks.error_std(depth.data[i]));
    CHECK(std.data[i] == std::max(sampler.data[i], floor));
    if (std.data[i] > sampler.data[i]) ++raised;
  }
  INFO("cells whose std the wheels raised: " << raised);
}
