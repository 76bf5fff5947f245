// SPDX-License-Identifier: BSD-3-Clause
// LAS clouds in dataset folders, end to end through the `run` pipeline: tiny_stubble's clouds
// as .las give the PLY original's metrics, and a world-frame survey written as .las at UTM-sized
// coordinates (x ~ 5e5 m, y ~ 5.4e6 m) gives the same metrics as near the origin (the reader's
// PointCloudData::origin carried in double through the run).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "pipeline.hpp"
#include "support/las_writer.hpp"
#include "support/temp_dir.hpp"
#include "support/world_survey.hpp"
#include "undergrowth/io/point_file.hpp"

namespace fs = std::filesystem;
namespace apps = undergrowth::apps;
namespace cli = undergrowth::cli;
using undergrowth::testing::LasFile;

namespace {

cli::PipelineResult run_seeded(const fs::path& dir) {
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  return cli::run_pipeline(apps::Dataset::open(dir), options);
}

std::size_t count_files(const fs::path& dir, const std::string& extension) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) n += entry.path().extension() == extension;
  return n;
}

}  // namespace

TEST_CASE("tiny_stubble with its clouds as .las gives the PLY original's metrics",
          "[pipeline][las]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path dir = tmp / "tiny_las";
  fs::copy("data/tiny_stubble", dir, fs::copy_options::recursive);
  // 0.1 mm records (the finest common LAS scale): the conversion moves each point by at most
  // 0.05 mm, plus the float rounding of the reader's point - origin (~1 um at 20 m).
  undergrowth::testing::convert_clouds_to_las(dir, 1e-4);
  REQUIRE(count_files(dir / "clouds", ".ply") == 0);
  REQUIRE(count_files(dir / "clouds", ".las") == 20);
  {
    const undergrowth::io::PointCloudData ply =
        undergrowth::io::read_points("data/tiny_stubble/clouds/000007.ply");
    const undergrowth::io::PointCloudData las =
        undergrowth::io::read_points(dir / "clouds" / "000007.las");
    REQUIRE(las.points.size() == ply.points.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < ply.points.size(); ++i) {
      const Eigen::Vector3d back = las.origin + las.points[i].cast<double>();
      worst = std::max(worst, (back - ply.points[i].cast<double>()).cwiseAbs().maxCoeff());
    }
    CHECK(worst < 0.5e-4 + 2e-6);
  }

  const cli::PipelineResult ply = run_seeded("data/tiny_stubble");
  const cli::PipelineResult las = run_seeded(dir);
  CHECK(las.frames == ply.frames);
  CHECK(las.points == ply.points);
  // Moved by <= 0.05 mm, a point changes cell, height bin or side of the window's edge only when
  // it lay that close to one: a handful of 85,000 (1 measured: a point leaving the window).
  CHECK(las.points_used + 10 > ply.points_used);
  CHECK(ply.points_used + 10 > las.points_used);
  for (const char* method : {"mean", "median", "minimum", "proposed"}) {
    const undergrowth::ErrorMetrics& a = ply.metrics.at(method);
    const undergrowth::ErrorMetrics& b = las.metrics.at(method);
    INFO(method << ": PLY cells " << a.cells << ", ME " << 1e3 * a.mean_error << " mm, RMSE "
                << 1e3 * a.rmse << " mm; LAS cells " << b.cells << ", ME " << 1e3 * b.mean_error
                << " mm, RMSE " << 1e3 * b.rmse << " mm");
    CHECK(b.cells == a.cells);
    // The baselines move with their points (<= 0.05 mm), but for the few cells a point enters
    // or leaves (measured: ME and RMSE within 0.015 mm). The proposed map's seeded chains take
    // other draws in every cell whose histogram changed, so its metrics move more (measured:
    // ME -0.37 mm, RMSE +0.21 mm; with 1 um records still ME -0.05, RMSE +0.09 mm): 1 mm, a
    // twentieth of its 23 mm RMSE.
    const double tolerance = std::string(method) == "proposed" ? 1e-3 : 1e-4;
    CHECK(std::abs(b.rmse - a.rmse) < tolerance);
    CHECK(std::abs(b.mean_error - a.mean_error) < tolerance);
  }
}

TEST_CASE("A world-frame survey as .las at UTM coordinates gives the metrics it has near zero",
          "[pipeline][las][world]") {
  const undergrowth::testing::TempDir tmp;
  const undergrowth::testing::WorldSurvey survey;  // 12 m x 10 m at (1200, 3400), z ~ 100 m
  const std::vector<Eigen::Vector3d> points = survey.points();
  const Eigen::Vector3d near_offset(survey.origin.x(), survey.origin.y(), survey.base_height);
  // The records of both copies are the same int32 values (the points quantised to 0.1 mm around
  // the survey's corner); only the header's offset moves, by whole metres.
  std::vector<std::vector<LasFile::Record>> parts(2);
  {
    LasFile quantiser;
    quantiser.scale = Eigen::Vector3d::Constant(1e-4);
    quantiser.offset = near_offset;
    for (std::size_t i = 0; i < points.size(); ++i) {
      parts[i % 2].push_back(quantiser.raw(points[i]));
    }
  }
  const auto run_at = [&](const Eigen::Vector3d& shift, const std::string& name) {
    undergrowth::testing::WorldSurvey shifted = survey;
    shifted.origin += shift.head<2>();
    shifted.base_height += shift.z();
    const fs::path dir = tmp / name;
    shifted.write(dir, 2);  // dataset.yaml, ground_truth.tif (shifted) and .xyz clouds ...
    for (int part = 0; part < 2; ++part) {  // ... replaced by .las clouds
      const std::string stem = "part_" + std::to_string(part);
      fs::remove(dir / "clouds" / (stem + ".xyz"));
      LasFile las;
      las.scale = Eigen::Vector3d::Constant(1e-4);
      las.offset = near_offset + shift;
      las.records = parts[static_cast<std::size_t>(part)];
      las.write(dir / "clouds" / (stem + ".las"));
    }
    REQUIRE(count_files(dir / "clouds", ".las") == 2);
    REQUIRE(count_files(dir / "clouds", ".xyz") == 0);
    return run_seeded(dir);
  };
  const Eigen::Vector3d utm(500000.0, 5400000.0, 300.0);
  const cli::PipelineResult a = run_at(Eigen::Vector3d::Zero(), "near");
  const cli::PipelineResult b = run_at(utm, "utm");
  CHECK(a.world_frame);
  CHECK(b.world_frame);
  CHECK(b.points == a.points);
  CHECK(b.points_used == a.points_used);
  CHECK(b.ground.geometry.origin.isApprox(a.ground.geometry.origin + utm.head<2>(), 1e-12));
  CHECK(b.origin.z() == Approx(a.origin.z() + utm.z()).margin(1e-9));
  for (const char* method : {"mean", "median", "minimum", "proposed"}) {
    const undergrowth::ErrorMetrics& ma = a.metrics.at(method);
    const undergrowth::ErrorMetrics& mb = b.metrics.at(method);
    INFO(method << ": near RMSE " << 1e3 * ma.rmse << " mm, UTM RMSE " << 1e3 * mb.rmse << " mm");
    CHECK(mb.cells == ma.cells);
    CHECK(mb.rmse == Approx(ma.rmse).margin(1e-5));
    CHECK(mb.mean_error == Approx(ma.mean_error).margin(1e-5));
  }
  // The survey itself is recovered (as from its .xyz files: RMSE ~19 mm on the prior model).
  CHECK(a.metrics.at("proposed").rmse < 0.025);
  CHECK(a.metrics.at("median").rmse < 0.008);
}
