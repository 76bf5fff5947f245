// SPDX-License-Identifier: BSD-3-Clause
// The speed limiter's defaults on maps the estimator makes: on an estimated bare (flat) field the
// command is at least 0.9x what the true ground allows, and over a real bump it still slows down.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <vector>

#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "pipeline.hpp"
#include "sim/field_simulator.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace fs = std::filesystem;
namespace apps = undergrowth::apps;
namespace cli = undergrowth::cli;
namespace sim = undergrowth::sim;
using undergrowth::CurvatureSpeedLimiter;
using undergrowth::Grid;
using undergrowth::PathPose;
using undergrowth::Position2;
using undergrowth::SpeedLimiterParams;

namespace {

/// Straight 3 m paths along world x every 0.5 m of y and every 0.5 m of x over the map, kept
/// where every wheel's ground is known in both maps (so the unknown-ground speed never enters).
struct Commands {
  std::vector<double> estimate, truth;
};

Commands commands_along_paths(const CurvatureSpeedLimiter& limiter,
                              const Grid<float>& estimate,
                              const Grid<float>& truth) {
  Commands out;
  const undergrowth::GridGeometry& g = truth.geometry;
  const double x0 = g.origin.x() + 1.0;
  const double x1 = g.origin.x() + g.cols * g.resolution - 4.0;
  const double y0 = g.origin.y() + 1.5;
  const double y1 = g.origin.y() + g.rows * g.resolution - 1.5;
  for (double y = y0; y <= y1; y += 0.5) {
    for (double x = x0; x <= x1; x += 0.5) {
      const std::vector<PathPose> path =
          undergrowth::poses_from_polyline({Position2(x, y), Position2(x + 3.0, y)});
      const undergrowth::SpeedLimitResult e = limiter.limit(path, estimate, 3.0);
      const undergrowth::SpeedLimitResult t = limiter.limit(path, truth, 3.0);
      if (!e.wheel_height.allFinite() || !t.wheel_height.allFinite()) continue;
      out.estimate.push_back(e.command);
      out.truth.push_back(t.command);
    }
  }
  return out;
}

/// `map` with a smooth bump (raised cosine, `height` high, `length` long along x, across every
/// row) whose crest is at world x = x_c.
Grid<float> with_bump(Grid<float> map, double x_c, double length, double height) {
  const undergrowth::GridGeometry& g = map.geometry;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const double d = g.cell_center({c, r}).x() - x_c;
      if (std::abs(d) >= 0.5 * length) continue;
      map(r, c) += static_cast<float>(0.5 * height * (1.0 + std::cos(2.0 * M_PI * d / length)));
    }
  }
  return map;
}

}  // namespace

TEST_CASE(
    "Speed limits from an estimated bare field are >= 0.9x the true ground's, and a bump still "
    "slows the vehicle",
    "[pipeline][limiter]") {
  undergrowth::testing::TempDir tmp;
  const fs::path dir = tmp.path() / "bare";
  sim::SimulationOptions so;
  so.max_frames = 64;  // the first 16 m pass
  sim::simulate_dataset(dir, sim::scenario("bare"), 7, so);
  cli::PipelineOptions options;
  options.params.grid.seed = 7;
  options.params.grid.threads = 2;
  const apps::Dataset dataset = apps::Dataset::open(dir);
  const cli::PipelineResult r = cli::run_pipeline(dataset, options);
  REQUIRE(r.truth);
  const Grid<float>& truth = *r.truth;
  const undergrowth::VehicleGeometry& vehicle = dataset.description().vehicle;

  const CurvatureSpeedLimiter limiter(SpeedLimiterParams{}, vehicle);
  const Commands flat = commands_along_paths(limiter, r.ground, truth);
  REQUIRE(flat.estimate.size() >= 20);
  std::vector<double> ratio;
  for (std::size_t i = 0; i < flat.estimate.size(); ++i) {
    ratio.push_back(flat.estimate[i] / flat.truth[i]);
  }
  const double median_ratio = undergrowth::median(ratio);
  const double worst_ratio = *std::min_element(ratio.begin(), ratio.end());
  INFO("paths " << ratio.size() << ", ratio median " << median_ratio << ", worst " << worst_ratio);
  CHECK(median_ratio >= 0.9);
  CHECK(undergrowth::percentile(ratio, 10.0) >= 0.9);

  // The former defaults (a_max 2, W = the contact length, 0.2 m) slow the same map by far more:
  // what this test guards against.
  SpeedLimiterParams old;
  old.a_max = 2.0;
  old.smoothing_length = 0.0;
  const Commands strict =
      commands_along_paths(CurvatureSpeedLimiter(old, vehicle), r.ground, truth);
  std::vector<double> old_ratio;
  for (std::size_t i = 0; i < strict.estimate.size(); ++i) {
    old_ratio.push_back(strict.estimate[i] / strict.truth[i]);
  }
  INFO("former defaults: ratio median " << undergrowth::median(old_ratio));
  CHECK(undergrowth::percentile(old_ratio, 10.0) < 0.9);

  // A 0.1 m bump 0.6 m long across the field, 1.5 m ahead of the paths' start: on the estimate
  // as on the truth the limit over it drops well below the planner's 3 m/s.
  const undergrowth::GridGeometry& g = truth.geometry;
  const double x_start = g.origin.x() + 3.0;
  const Grid<float> bumped_estimate = with_bump(r.ground, x_start + 1.5, 0.6, 0.1);
  const Grid<float> bumped_truth = with_bump(truth, x_start + 1.5, 0.6, 0.1);
  int paths = 0;
  for (double y = g.origin.y() + 1.5; y <= g.origin.y() + g.rows * g.resolution - 1.5; y += 0.5) {
    const std::vector<PathPose> path =
        undergrowth::poses_from_polyline({Position2(x_start, y), Position2(x_start + 3.0, y)});
    const undergrowth::SpeedLimitResult e = limiter.limit(path, bumped_estimate, 3.0);
    const undergrowth::SpeedLimitResult t = limiter.limit(path, bumped_truth, 3.0);
    if (!e.wheel_height.allFinite() || !t.wheel_height.allFinite()) continue;
    ++paths;
    const double slowest_e = *std::min_element(e.v_max.begin(), e.v_max.end());
    const double slowest_t = *std::min_element(t.v_max.begin(), t.v_max.end());
    INFO("y " << y << ": slowest limit on the estimate " << slowest_e << ", on the truth "
              << slowest_t);
    CHECK(slowest_t < 2.0);
    CHECK(slowest_e < 2.0);
    // The estimate's own relief around the bump shifts the limit over it by up to ~20 % either
    // way; it must not hide the bump.
    CHECK(slowest_e <= 1.25 * slowest_t);
  }
  CHECK(paths >= 3);
}
