// SPDX-License-Identifier: BSD-3-Clause
// Outliers below the ground (stereo mismatches, multipath returns) must not pull the map down:
// a simulated field the defaults were not tuned on, run clean and with 1 % of its points moved
// (farther along their rays, or straight down), gives nearly the same RMSE.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "pipeline.hpp"
#include "sim/field_simulator.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/metrics.hpp"

namespace fs = std::filesystem;
namespace apps = undergrowth::apps;
namespace cli = undergrowth::cli;

namespace {

/// Changes one sensor-frame point; `T_world_sensor` is its frame's pose.
using PointChange =
    std::function<Eigen::Vector3f(const Eigen::Vector3f&, const Eigen::Isometry3d&, double u)>;

/// Writes `source` to `dir` with each point changed, with probability `fraction`, by `change`
/// (u uniform in [0, 1), drawn per changed point). Seeded: the same points move every time.
void write_with_outliers(const apps::Dataset& source,
                         const fs::path& dir,
                         double fraction,
                         const PointChange& change) {
  std::mt19937_64 rng(20260501);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  apps::DatasetWriter writer(dir, source.description());
  const Eigen::Isometry3d& T_base_sensor = source.description().sensor.T_base_sensor;
  for (std::size_t k = 0; k < source.num_frames(); ++k) {
    undergrowth::io::PointCloudData cloud = source.load_cloud(k);
    const Eigen::Isometry3d T_world_sensor = source.poses()[k].T_world_base * T_base_sensor;
    for (Eigen::Vector3f& p : cloud.points) {
      if (uniform(rng) < fraction) p = change(p, T_world_sensor, uniform(rng));
    }
    writer.add_cloud_frame(source.poses()[k], cloud.points);
  }
  writer.set_ground_truth(*source.load_ground_truth());
  writer.finish();
}

cli::PipelineResult run_on(const fs::path& dir) {
  cli::PipelineOptions options;
  options.params.grid.seed = 5;
  return cli::run_pipeline(apps::Dataset::open(dir), options);
}

/// RMSE [m] of each run's proposed map over the truth cells that every run estimated (their
/// number in `common`).
std::vector<double> rmse_over_common_cells(const std::vector<cli::PipelineResult>& runs,
                                           std::size_t& common) {
  const undergrowth::Grid<float>& truth = *runs.front().truth;
  std::vector<const undergrowth::Grid<float>*> maps;
  for (const cli::PipelineResult& r : runs) maps.push_back(&r.ground);
  const std::vector<bool> mask = undergrowth::common_cells(truth, maps);
  common = static_cast<std::size_t>(std::count(mask.begin(), mask.end(), true));
  std::vector<double> rmse;
  for (const cli::PipelineResult& r : runs) {
    REQUIRE(r.ground.data.size() == truth.data.size());
    rmse.push_back(undergrowth::error_metrics(r.ground.data, truth.data, mask).rmse);
  }
  return rmse;
}

}  // namespace

TEST_CASE("1 % of the points moved below the ground change the RMSE by less than 10 %",
          "[pipeline][outliers]") {
  const undergrowth::testing::TempDir tmp;
  // Short grass at another seed than any tuned scene: a field the defaults never saw.
  undergrowth::sim::SimulationOptions sim;
  sim.max_frames = 80;
  undergrowth::sim::simulate_dataset(tmp / "clean", undergrowth::sim::scenario("grass"), 31, sim);
  const apps::Dataset clean = apps::Dataset::open(tmp / "clean");

  // Stereo mismatches and multipath: the return comes from 5-300 % farther along the ray (the
  // sensor is the origin of its frame), which for a down-looking sensor is below the ground.
  write_with_outliers(clean, tmp / "along_rays", 0.01,
                      [](const Eigen::Vector3f& p, const Eigen::Isometry3d&, double u) {
                        return Eigen::Vector3f(p * static_cast<float>(1.0 + 0.05 + 2.95 * u));
                      });
  // Gross vertical errors: 0.5-30 m straight down in the world frame.
  write_with_outliers(clean, tmp / "straight_down", 0.01,
                      [](const Eigen::Vector3f& p, const Eigen::Isometry3d& T, double u) {
                        const Eigen::Vector3d down_world(0.0, 0.0, -(0.5 + 29.5 * u));
                        const Eigen::Vector3d down_sensor = T.linear().transpose() * down_world;
                        return Eigen::Vector3f(p + down_sensor.cast<float>());
                      });

  std::vector<cli::PipelineResult> runs;
  for (const char* name : {"clean", "along_rays", "straight_down"})
    runs.push_back(run_on(tmp / name));
  std::size_t common = 0;
  const std::vector<double> rmse = rmse_over_common_cells(runs, common);
  INFO("RMSE [mm] clean " << 1e3 * rmse[0] << ", along rays " << 1e3 * rmse[1] << ", straight down "
                          << 1e3 * rmse[2] << " over " << common << " cells");
  // Most of the clean run's estimated truth cells are compared, or the comparison says little.
  REQUIRE(common > runs[0].truth_cells_estimated * 9 / 10);
  CHECK(rmse[1] < 1.10 * rmse[0]);
  CHECK(rmse[2] < 1.10 * rmse[0]);
  // No estimate anywhere near the moved points: the map stays within 0.5 m of the truth.
  for (std::size_t r = 1; r < runs.size(); ++r) {
    double worst = 0.0;
    for (std::size_t i = 0; i < runs[r].ground.data.size(); ++i) {
      const double e = static_cast<double>(runs[r].ground.data[i]) - runs[r].truth->data[i];
      if (std::isfinite(e)) worst = std::max(worst, -e);
    }
    INFO("run " << r << ": deepest estimate below the truth " << worst << " m");
    CHECK(worst < 0.5);
  }
}
