// SPDX-License-Identifier: BSD-3-Clause
// Tests of the closed-loop drive experiment (apps/experiments) and the wheel-terrain contact
// (apps/sim/wheel_contact.hpp) on short routes over small simulated fields.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "experiments/drive_experiment.hpp"
#include "experiments/online_median_map.hpp"
#include "sim/wheel_contact.hpp"
#include "undergrowth/baselines.hpp"

namespace {

using undergrowth::GridGeometry;
using undergrowth::Position2;
using namespace undergrowth::experiments;
namespace sim = undergrowth::sim;

constexpr double kPi = 3.14159265358979323846;

/// A bare field, flat unless asked otherwise, with a 12 m straight route along +x at y = 2 and
/// (optionally) the washout across it at x = 7. Small extent: fast to build.
sim::ScenarioParams test_scenario(bool ditch, double slope_x = 0.0, bool rough = false) {
  sim::ScenarioParams p = sim::scenario("bare");
  sim::TerrainParams& t = p.terrain;
  t.slope_x = slope_x;
  t.slope_y = 0.0;
  t.swale_amplitude = 0.0;
  t.furrow_depth = 0.0;
  t.tracks.depth_min = 0.0;
  t.tracks.depth_max = 0.0;
  t.tracks.berm_height = 0.0;
  t.cross_tracks_enabled = false;
  if (!rough) {
    t.roughness = 0.0;
    t.fine_roughness = 0.0;
  }
  t.ditch_enabled = ditch;
  t.ditch_point = Eigen::Vector2d(7.0, 0.0);
  t.ditch_direction = 0.5 * kPi;
  t.ditch_meander = 0.0;
  p.traverse.waypoints = {Eigen::Vector2d(0.0, 2.0), Eigen::Vector2d(12.0, 2.0)};
  p.extent = Eigen::AlignedBox2d(Eigen::Vector2d(-4.0, -8.0), Eigen::Vector2d(22.0, 12.0));
  return p;
}

double ditch_entry(const sim::Field& field, const sim::Path& route) {
  for (const sim::Hazard& h : field.hazards_along(route)) {
    if (h.kind == "ditch") return h.s;
  }
  FAIL("no ditch along the test route");
  return 0.0;
}

double max_abs_acceleration(const DriveRun& run) {
  double m = 0.0;
  for (const DriveSample& p : run.samples) m = std::max(m, std::abs(p.acceleration));
  return m;
}

/// Speed when the base origin first reaches s.
double speed_at(const DriveRun& run, double s) {
  for (const DriveSample& p : run.samples) {
    if (p.distance >= s) return p.speed;
  }
  return run.samples.back().speed;
}

/// The completion time from the samples alone: sum of ds / mean speed over each step.
double integrated_time(const DriveRun& run) {
  double t = 0.0;
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const DriveSample& a = run.samples[i - 1];
    const DriveSample& b = run.samples[i];
    const double ds = b.distance - a.distance;
    const double v = 0.5 * (a.speed + b.speed);
    if (ds > 0.0) t += ds / v;
  }
  return t;
}

void check_consistent(const DriveRun& run, const DriveParams& params) {
  INFO(to_string(run.control));
  REQUIRE(run.samples.size() > 2);
  CHECK(run.samples.back().distance == Approx(run.route_length).margin(1e-12));
  CHECK(run.completion_time <= run.samples.back().time + 1e-12);
  CHECK(run.completion_time >= run.samples.back().time - params.dt - 1e-12);
  CHECK(integrated_time(run) == Approx(run.completion_time).margin(2.0 * params.dt));
  double lo = 1e9;
  double hi = 0.0;
  for (const DriveSample& p : run.samples) {
    lo = std::min(lo, p.speed);
    hi = std::max(hi, p.speed);
  }
  const double mean_speed = run.route_length / run.completion_time;
  CHECK(mean_speed >= lo - 1e-9);
  CHECK(mean_speed <= hi + 1e-9);
}

}  // namespace

TEST_CASE("The constant-speed run keeps the planner speed and takes length / speed", "[drive]") {
  const sim::ScenarioParams scenario = test_scenario(true);
  const sim::Field field(scenario, 3);
  const sim::Path route = sim::traverse_path(scenario);
  DriveParams params;
  params.planner_speed = 2.5;
  params.limiter.unknown_speed = 2.5;
  const DriveRun run = simulate_drive(field, route, SpeedControl::kConstant, params, 1);
  for (const DriveSample& p : run.samples) {
    REQUIRE(p.speed == 2.5);
    REQUIRE(p.command == 2.5);
  }
  CHECK(run.frames == 0);
  CHECK(run.completion_time == Approx(route.length() / 2.5).margin(1e-9));
  check_consistent(run, params);
  // The washout is felt: the run is not flat.
  CHECK(max_abs_acceleration(run) > 1.0);
}

TEST_CASE("The oracle run never commands above the planner speed and slows before the ditch",
          "[drive]") {
  const sim::ScenarioParams scenario = test_scenario(true);
  const sim::Field field(scenario, 3);
  const sim::Path route = sim::traverse_path(scenario);
  const double ditch = ditch_entry(field, route);  // where the front wheels enter it
  DriveParams params;
  // Low enough that the wheels cross the washout slower than ~0.8 m/s: between about 1 and 3 m/s
  // the body's response to it is not monotonic in speed (the tyre flies over part of it at speed).
  params.limiter.a_max = 3.0;
  const DriveRun constant = simulate_drive(field, route, SpeedControl::kConstant, params, 1);
  const DriveRun oracle = simulate_drive(field, route, SpeedControl::kOracle, params, 1);

  REQUIRE_FALSE(oracle.controls.empty());
  for (const ControlStep& c : oracle.controls) REQUIRE(c.command <= params.planner_speed);
  for (const DriveSample& p : oracle.samples) REQUIRE(p.speed <= params.planner_speed + 1e-12);
  // Control steps every 1 / control_rate.
  for (std::size_t i = 1; i < oracle.controls.size(); ++i) {
    REQUIRE(oracle.controls[i].time - oracle.controls[i - 1].time ==
            Approx(1.0 / params.control_rate).margin(1.5 * params.dt));
  }
  // Flat ground up to the ditch: full speed at first ...
  CHECK(speed_at(oracle, 0.5) == Approx(params.planner_speed));
  // ... braking starts well before the front wheels reach the ditch ...
  double first_slow = -1.0;
  for (const ControlStep& c : oracle.controls) {
    if (c.command < params.planner_speed - 0.05) {
      first_slow = c.distance;
      break;
    }
  }
  REQUIRE(first_slow >= 0.0);
  CHECK(first_slow < ditch - 0.5);
  // ... and the vehicle is slow in it.
  CHECK(speed_at(oracle, ditch) < 0.7 * params.planner_speed);
  CHECK(speed_at(oracle, ditch + 1.0) < 0.7 * params.planner_speed);

  // Slower in the ditch means gentler: the ditch's peak drops.
  const std::vector<HazardInterval> intervals =
      hazard_intervals(field.hazards_along(route), route.length());
  const auto in_ditch = stretches_of(intervals, "ditch");
  REQUIRE_FALSE(in_ditch.empty());
  CHECK(acceleration_stats(oracle, in_ditch).peak <
        0.8 * acceleration_stats(constant, in_ditch).peak);
  CHECK(oracle.completion_time > constant.completion_time);
  check_consistent(oracle, params);
  check_consistent(constant, params);
}

TEST_CASE("The logged vertical acceleration is zero on flat bare ground", "[drive]") {
  SECTION("level ground, constant speed and the controller") {
    const sim::ScenarioParams scenario = test_scenario(false);
    const sim::Field field(scenario, 3);
    const sim::Path route = sim::traverse_path(scenario);
    DriveParams params;
    for (const SpeedControl c : {SpeedControl::kConstant, SpeedControl::kOracle}) {
      const DriveRun run = simulate_drive(field, route, c, params, 1);
      CHECK(max_abs_acceleration(run) < 1e-9);
      // Nothing to slow for.
      for (const ControlStep& step : run.controls) CHECK(step.command == params.planner_speed);
    }
  }
  SECTION("level ground, accelerating from rest") {
    const sim::ScenarioParams scenario = test_scenario(false);
    const sim::Field field(scenario, 3);
    const sim::Path route = sim::traverse_path(scenario);
    DriveParams params;
    params.start_speed = 0.0;
    const DriveRun run = simulate_drive(field, route, SpeedControl::kConstant, params, 1);
    CHECK(max_abs_acceleration(run) < 1e-9);
    CHECK(run.samples[1].speed == Approx(params.vehicle_accel * params.dt));
    check_consistent(run, params);
  }
  SECTION("a uniform 3 % slope at constant speed") {
    const sim::ScenarioParams scenario = test_scenario(false, 0.03);
    const sim::Field field(scenario, 3);
    const sim::Path route = sim::traverse_path(scenario);
    DriveParams params;
    const DriveRun run = simulate_drive(field, route, SpeedControl::kConstant, params, 1);
    INFO("max |a| = " << max_abs_acceleration(run));
    CHECK(max_abs_acceleration(run) < 1e-4);
  }
  SECTION("the contact-patch road model too") {
    const sim::ScenarioParams scenario = test_scenario(false);
    const sim::Field field(scenario, 3);
    const sim::Path route = sim::traverse_path(scenario);
    DriveParams params;
    params.wheel_radius = 0.0;
    const DriveRun run = simulate_drive(field, route, SpeedControl::kConstant, params, 1);
    CHECK(max_abs_acceleration(run) < 1e-9);
  }
}

TEST_CASE("The wheel envelope follows flat ground and bridges a narrow dip", "[drive]") {
  const sim::ScenarioParams flat = test_scenario(false);
  const sim::Field field(flat, 3);
  CHECK(sim::wheel_road_height(field, 3.0, 2.0, 0.0, 0.3) == Approx(field.ground_height(3.0, 2.0)));
  const sim::ScenarioParams with_ditch = test_scenario(true);
  const sim::Field ditch(with_ditch, 3);
  // Over the washout centre the 0.3 m wheel cannot reach the bottom of a 0.7 m wide channel as
  // deep as the ground there, but sits lower than the surrounding ground.
  const double bottom = ditch.ground_height(7.0, 2.0);
  const double rim = ditch.ground_height(5.0, 2.0);
  const double wheel = sim::wheel_road_height(ditch, 7.0, 2.0, 0.0, 0.3);
  CHECK(wheel > bottom + 0.05);
  CHECK(wheel < rim - 0.05);
  // Never below the ground under the wheel.
  for (double x = 5.0; x <= 9.0; x += 0.05) {
    REQUIRE(sim::wheel_road_height(ditch, x, 2.0, 0.0, 0.3) >= ditch.ground_height(x, 2.0) - 1e-12);
  }
}

TEST_CASE("Runs on the proposed and the median maps sense online and slow before the ditch",
          "[drive]") {
  sim::ScenarioParams scenario = test_scenario(true, 0.0, true);
  scenario.camera.ray_step = 12;  // coarse: ~2.5k points per frame
  const sim::Field field(scenario, 5);
  const sim::Path route = sim::traverse_path(scenario);
  const double ditch = ditch_entry(field, route);
  DriveParams params;
  params.estimator.grid.sweeps_per_update = 2;
  params.estimator.grid.cols = 80;  // an 8 m window from 1 m behind the base
  params.estimator.grid.rows = 80;
  params.estimator.window_ahead = 3.0;
  const std::vector<DriveRun> runs = run_drive_experiment(
      field, route, {SpeedControl::kProposed, SpeedControl::kMedian}, params, 11, 2);
  REQUIRE(runs.size() == 2);
  CHECK(runs[0].control == SpeedControl::kProposed);
  CHECK(runs[1].control == SpeedControl::kMedian);
  for (const DriveRun& run : runs) {
    INFO(to_string(run.control));
    // A frame every 1 / frame_rate of driving time (the first at t = 0).
    CHECK(static_cast<double>(run.frames) ==
          Approx(std::floor(run.completion_time * scenario.camera.frame_rate) + 1.0).margin(1.0));
    CHECK(run.points > 1000 * run.frames);
    for (const ControlStep& c : run.controls) REQUIRE(c.command <= params.planner_speed);
    INFO(to_string(run.control) << ": speed at the ditch " << speed_at(run, ditch));
    CHECK(speed_at(run, ditch) < 0.8 * params.planner_speed);
    check_consistent(run, params);
  }
}

TEST_CASE("run_drive_experiment gives the same runs for any thread count", "[drive]") {
  const sim::ScenarioParams scenario = test_scenario(true);
  const sim::Field field(scenario, 3);
  sim::Path route(Eigen::Vector3d(2.0, 2.0, 0.0));  // 6 m over the washout
  route.line(6.0, 1.0);
  DriveParams params;
  const std::vector<SpeedControl> controls{SpeedControl::kOracle, SpeedControl::kConstant};
  const std::vector<DriveRun> one = run_drive_experiment(field, route, controls, params, 1, 1);
  const std::vector<DriveRun> two = run_drive_experiment(field, route, controls, params, 1, 2);
  REQUIRE(one.size() == 2);
  REQUIRE(two.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(one[k].control == controls[k]);
    CHECK(one[k].completion_time == two[k].completion_time);
    REQUIRE(one[k].samples.size() == two[k].samples.size());
    for (std::size_t i = 0; i < one[k].samples.size(); i += 97) {
      REQUIRE(one[k].samples[i].acceleration == two[k].samples[i].acceleration);
    }
  }
}

TEST_CASE("Bad drive options throw", "[drive]") {
  const sim::ScenarioParams scenario = test_scenario(false);
  const sim::Field field(scenario, 3);
  const sim::Path route = sim::traverse_path(scenario);
  const auto bad = [&](auto&& change) {
    DriveParams p;
    change(p);
    CHECK_THROWS_AS(p.validate(), std::invalid_argument);
    CHECK_THROWS_AS(simulate_drive(field, route, SpeedControl::kOracle, p, 1),
                    std::invalid_argument);
  };
  bad([](DriveParams& p) { p.planner_speed = 0.0; });
  bad([](DriveParams& p) { p.planner_speed = std::nan(""); });
  bad([](DriveParams& p) { p.start_speed = -1.0; });
  bad([](DriveParams& p) { p.limiter.a_max = -1.0; });
  bad([](DriveParams& p) { p.limiter.unknown_speed = 4.0; });  // above the 3 m/s planner speed
  bad([](DriveParams& p) { p.vehicle_accel = 0.0; });
  bad([](DriveParams& p) { p.vehicle_decel = -2.0; });
  bad([](DriveParams& p) { p.dt = 0.0; });
  bad([](DriveParams& p) { p.dt = 0.1; });
  bad([](DriveParams& p) { p.control_rate = 2000.0; });  // faster than the dynamics
  bad([](DriveParams& p) { p.look_ahead = 0.0; });
  bad([](DriveParams& p) { p.wheel_radius = -0.1; });
  bad([](DriveParams& p) { p.median_fill_radius = -1; });
  bad([](DriveParams& p) { p.pre_roll = -1.0; });
  bad([](DriveParams& p) { p.suspension.sprung_mass = 0.0; });
  bad([](DriveParams& p) { p.max_time_factor = 1.0; });

  {
    DriveParams p;
    p.limiter.ds = 0.3;  // more than half the 0.5 m smoothing window: the limiter refuses it
    CHECK_THROWS_AS(simulate_drive(field, route, SpeedControl::kOracle, p, 1),
                    std::invalid_argument);
  }

  DriveParams ok;
  CHECK_NOTHROW(ok.validate());
  CHECK_THROWS_AS(run_drive_experiment(field, route, {SpeedControl::kConstant}, ok, 1, 0),
                  std::invalid_argument);
  const DriveRun run = simulate_drive(field, route, SpeedControl::kConstant, ok, 1);
  CHECK_THROWS_AS(decimate(run, 0.0), std::invalid_argument);

  // A vehicle that cannot move is reported, not looped over: a wheel-contact speed of 0 on
  // unknown ground, and the median map knows nothing under the vehicle at the start.
  sim::ScenarioParams coarse = test_scenario(false);
  coarse.camera.ray_step = 32;
  const sim::Field coarse_field(coarse, 3);
  DriveParams stall;
  stall.limiter.unknown_speed = 0.0;
  stall.start_speed = 0.0;
  stall.max_time_factor = 1.5;
  CHECK_THROWS_AS(simulate_drive(coarse_field, route, SpeedControl::kMedian, stall, 1),
                  std::runtime_error);
}

TEST_CASE("OnlineMedianMap matches the batch median baseline and bilinear interpolation",
          "[drive]") {
  GridGeometry g;
  g.origin = Position2(-1.0, 2.0);
  g.resolution = 0.1;
  g.cols = 23;
  g.rows = 17;
  OnlineMedianMap online(g);
  undergrowth::BaselineAccumulator batch(g);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(-1.2, 1.5);
  std::uniform_real_distribution<double> uy(1.8, 3.9);
  std::normal_distribution<double> uz(0.0, 0.2);
  for (int frame = 0; frame < 6; ++frame) {
    std::vector<Eigen::Vector3d> points(400);
    for (Eigen::Vector3d& p : points) p = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    points[0] = Eigen::Vector3d(std::nan(""), 2.5, 0.0);
    const std::size_t added = online.insert(points);
    CHECK(added == batch.insert(points));
    // Read between inserts: the cache must follow new points.
    const undergrowth::Grid<float> expected = batch.maps().median;
    for (int r = 0; r < g.rows; ++r) {
      for (int c = 0; c < g.cols; ++c) {
        const double e = static_cast<double>(expected(r, c));
        if (std::isnan(e)) {
          REQUIRE(std::isnan(online.cell(r, c)));
        } else {
          REQUIRE(online.cell(r, c) == Approx(e).margin(1e-6));
        }
      }
    }
    const undergrowth::Grid<float> grid = online.grid();
    for (int k = 0; k < 200; ++k) {
      const Position2 p(ux(rng), uy(rng));
      const double want = undergrowth::bilinear(grid, p);
      const double got = undergrowth::traits::height(online, p);
      if (std::isnan(want)) {
        REQUIRE(std::isnan(got));
      } else {
        REQUIRE(got == Approx(want).margin(1e-6));
      }
    }
  }
  CHECK(std::isnan(online.cell(-1, 0)));
  CHECK(std::isnan(online.cell(0, g.cols)));
}

TEST_CASE("OnlineMedianMap keeps every point in its cell far from the world origin", "[drive]") {
  // A georeferenced grid (UTM-sized coordinates) whose size is not a multiple of the tile: each
  // point must land in the cell the map's own geometry gives it, across tile edges too.
  GridGeometry g;
  g.origin = Position2(512345.7, 6123456.3);
  g.resolution = 0.1;
  g.cols = 2 * OnlineMedianMap::kTileCells + 3;
  g.rows = OnlineMedianMap::kTileCells + 5;
  OnlineMedianMap online(g);
  undergrowth::BaselineAccumulator batch(g);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(0.0, g.resolution * g.cols);
  std::uniform_real_distribution<double> uy(0.0, g.resolution * g.rows);
  std::normal_distribution<double> uz(100.0, 0.3);
  std::vector<Eigen::Vector3d> points(3000);
  for (Eigen::Vector3d& p : points)
    p = Eigen::Vector3d(g.origin.x() + ux(rng), g.origin.y() + uy(rng), uz(rng));
  // Points on cell and tile edges.
  for (int k = 0; k <= g.cols; ++k) {
    points.emplace_back(g.origin.x() + g.resolution * k, g.origin.y() + 0.05, 100.0 + k);
  }
  CHECK(online.insert(points) == batch.insert(points));
  const undergrowth::BaselineMaps expected = batch.maps();
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const double e = static_cast<double>(expected.median(r, c));
      INFO("cell " << r << ", " << c);
      if (std::isnan(e)) {
        REQUIRE(std::isnan(online.cell(r, c)));
      } else {
        REQUIRE(online.cell(r, c) == e);  // the same float: the core's median, unchanged
      }
    }
  }
}

TEST_CASE("OnlineMedianMap fills holes from observed cells within its fill radius", "[drive]") {
  GridGeometry g;
  g.resolution = 0.1;
  g.cols = 10;
  g.rows = 10;
  OnlineMedianMap map(g, 2);
  CHECK_THROWS_AS(OnlineMedianMap(g, -1), std::invalid_argument);
  // Observations in cells (row 5, col 5) = 1.0 and (row 5, col 7) = 2.0 (two points, median 2).
  const std::vector<Eigen::Vector3d> points{Eigen::Vector3d(0.55, 0.55, 1.0),
                                            Eigen::Vector3d(0.75, 0.55, 2.5),
                                            Eigen::Vector3d(0.75, 0.55, 1.5)};
  CHECK(map.insert(points) == 3);
  CHECK(map.value(5, 5) == 1.0);
  CHECK(map.value(5, 7) == 2.0);
  CHECK(map.value(5, 6) == Approx(1.5));  // both within 2 cells
  CHECK(map.value(5, 3) == Approx(1.0));  // only (5, 5)
  CHECK(map.value(5, 9) == Approx(2.0));  // only (5, 7)
  CHECK(std::isnan(map.value(5, 0)));     // nothing within 2 cells
  CHECK(std::isnan(map.value(2, 5)));
  CHECK(std::isnan(map.cell(5, 6)));  // the median itself stays unknown
  const OnlineMedianMap plain(g);
  CHECK(std::isnan(plain.value(5, 6)));
  // Bilinear over filled values: between the centres of (5, 5) and (5, 6).
  CHECK(undergrowth::traits::height(map, Position2(0.6, 0.55)) == Approx(1.25));
}

TEST_CASE("Hazard intervals merge the same feature's wheel crossings", "[drive]") {
  std::vector<sim::Hazard> hazards(4);
  hazards[0].kind = "ditch";
  hazards[0].s = 10.0;
  hazards[0].depth = 0.2;
  hazards[1].kind = "ditch";
  hazards[1].s = 11.9;  // the rear wheels, a wheelbase later
  hazards[1].depth = 0.25;
  hazards[2].kind = "rut";
  hazards[2].s = 11.0;
  hazards[3].kind = "rut";
  hazards[3].s = 0.1;
  const std::vector<HazardInterval> iv = hazard_intervals(hazards, 13.0, 0.3, 2.0);
  REQUIRE(iv.size() == 3);
  CHECK(iv[0].kind == "rut");
  CHECK(iv[0].s0 == 0.0);  // clipped at the start
  CHECK(iv[0].s1 == Approx(2.1));
  CHECK(iv[1].kind == "ditch");
  CHECK(iv[1].s0 == Approx(9.7));
  CHECK(iv[1].s1 == 13.0);  // clipped at the end
  CHECK(iv[1].depth == 0.25);
  CHECK(iv[2].kind == "rut");
  CHECK(iv[2].s0 == Approx(10.7));
  CHECK(stretches_of(iv, "rut").size() == 2);
  CHECK(stretches_of(iv, "cross_track").empty());
}

TEST_CASE("Acceleration statistics are weighted by distance", "[drive]") {
  DriveRun run;
  // 100 steps of 0.01 m at |a| = 1, then 10 steps of 0.1 m at a = -3 (faster), then 5 of 0.01 m
  // at 10.
  double s = 0.0;
  double t = 0.0;
  run.samples.push_back({0.0, 0.0, 1.0, 1.0, 0.0});
  for (int i = 0; i < 100; ++i) run.samples.push_back({t += 0.01, s += 0.01, 1.0, 1.0, 1.0});
  for (int i = 0; i < 10; ++i) run.samples.push_back({t += 0.01, s += 0.1, 10.0, 10.0, -3.0});
  for (int i = 0; i < 5; ++i) run.samples.push_back({t += 0.01, s += 0.01, 1.0, 1.0, 10.0});
  const AccelerationStats all = acceleration_stats(run);
  CHECK(all.peak == 10.0);
  CHECK(all.distance == Approx(2.05));
  CHECK(all.time == Approx(1.15));
  CHECK(all.min_speed == 1.0);
  // Weights: |a| = 1 over 1 m, 3 over 1 m, 10 over 0.05 m: the 95th percentile by distance
  // (1.9475 m) lies in the 3 m/s^2 stretch; by sample count it would be 10.
  CHECK(all.p95 == 3.0);
  CHECK(all.rms == Approx(std::sqrt((1.0 + 9.0 + 100.0 * 0.05) / 2.05)));
  const AccelerationStats first = acceleration_stats(run, {{0.0, 0.505}});
  CHECK(first.peak == 1.0);
  CHECK(first.distance == Approx(0.5).margin(1e-9));
  const AccelerationStats none = acceleration_stats(run, {{50.0, 60.0}});
  CHECK(std::isnan(none.peak));
  CHECK(none.distance == 0.0);

  const DecimatedRun d = decimate(run, 0.5);
  REQUIRE(d.distance.size() == 5);
  CHECK(d.distance[0] == Approx(0.25));
  CHECK(d.max_abs_acceleration[2] == 3.0);
  CHECK(d.acceleration[2] == -3.0);
  CHECK(d.max_abs_acceleration[4] == 10.0);
}

TEST_CASE("Region statistics cover the whole run and each hazard kind present", "[drive]") {
  DriveRun run;
  double t = 0.0;
  run.samples.push_back({0.0, 0.0, 1.0, 1.0, 0.0});
  for (int i = 1; i <= 1000; ++i) {
    const double s = 0.01 * i;
    run.samples.push_back({t += 0.01, s, 1.0, 1.0, s > 4.0 && s < 5.0 ? 7.0 : 0.5});
  }
  std::vector<HazardInterval> intervals{{"ditch", 3.9, 5.1, 0.2}, {"rut", 8.0, 9.0, 0.1}};
  const RegionStats stats = region_stats(run, intervals);
  REQUIRE(stats.size() == 3);
  CHECK(stats.count("cross_track") == 0);
  CHECK(stats.at("overall").peak == 7.0);
  CHECK(stats.at("overall").distance == Approx(10.0));
  CHECK(stats.at("ditch").peak == 7.0);
  CHECK(stats.at("ditch").distance == Approx(1.2).margin(0.011));
  CHECK(stats.at("rut").peak == 0.5);
  CHECK(reduction_percent(3.0, 4.0) == Approx(25.0));
  CHECK(reduction_percent(5.0, 4.0) == Approx(-25.0));
}

TEST_CASE("drive_experiment reports the four runs in order with their statistics", "[drive]") {
  sim::ScenarioParams scenario = test_scenario(true);
  scenario.traverse.waypoints = {Eigen::Vector2d(3.0, 2.0), Eigen::Vector2d(10.0, 2.0)};
  scenario.camera.ray_step = 32;
  const sim::Field field(scenario, 3);
  DriveParams params;
  params.estimator.grid.sweeps_per_update = 1;
  params.estimator.grid.cols = 60;
  params.estimator.grid.rows = 60;
  const DriveReport report = drive_experiment(field, params, 5, 2);
  CHECK(report.route.length() == Approx(7.0));
  REQUIRE(report.runs.size() == 4);
  REQUIRE(report.stats.size() == 4);
  REQUIRE(report.series.size() == 4);
  const std::vector<SpeedControl> controls = all_speed_controls();
  REQUIRE_FALSE(report.intervals.empty());
  REQUIRE(report.regions.front() == "overall");
  CHECK(std::find(report.regions.begin(), report.regions.end(), "ditch") != report.regions.end());
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(report.runs[k].control == controls[k]);
    const AccelerationStats overall = acceleration_stats(report.runs[k]);
    CHECK(report.stats[k].at("overall").peak == overall.peak);
    CHECK(report.stats[k].at("ditch").p95 ==
          acceleration_stats(report.runs[k], stretches_of(report.intervals, "ditch")).p95);
    CHECK(report.series[k].distance.size() ==
          decimate(report.runs[k], report.series_spacing).distance.size());
    // The same run alone gives the same samples.
    if (k == 3) {
      const DriveRun alone = simulate_drive(field, report.route, controls[k], params, 5);
      CHECK(alone.completion_time == report.runs[k].completion_time);
    }
  }
  CHECK_THROWS_AS(drive_experiment(field, params, 5, 0), std::invalid_argument);
}
