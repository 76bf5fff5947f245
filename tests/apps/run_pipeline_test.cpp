// SPDX-License-Identifier: BSD-3-Clause
// The `run` pipeline on purpose-built copies of data/tiny_stubble: georeferenced (UTM-sized)
// coordinates, a ground truth off the estimator's lattice, the run's warnings and its
// "nothing estimated" stop, summary.json (the manifest), and the output folder's preparation.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dataset/dataset.hpp"
#include "dataset/raster.hpp"
#include "output_folder.hpp"
#include "pipeline.hpp"
#include "run_summary.hpp"
#include "sha256.hpp"
#include "sim/field_simulator.hpp"
#include "support/temp_dir.hpp"
#include "support/world_survey.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/io/height_model_file.hpp"

namespace fs = std::filesystem;
namespace apps = undergrowth::apps;
namespace cli = undergrowth::cli;
using undergrowth::Grid;
using undergrowth::GridGeometry;

namespace {

const fs::path kTiny = "data/tiny_stubble";

cli::PipelineResult run_on(const fs::path& dir) {
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  return cli::run_pipeline(apps::Dataset::open(dir), options);
}

/// The same raster values, NaN matching NaN.
bool same_values(const Grid<float>& a, const Grid<float>& b) {
  if (a.data.size() != b.data.size()) return false;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    if (!(a.data[i] == b.data[i] || (std::isnan(a.data[i]) && std::isnan(b.data[i])))) {
      return false;
    }
  }
  return true;
}

fs::path copy_of_tiny(const undergrowth::testing::TempDir& tmp, const std::string& name) {
  const fs::path dir = tmp / name;
  fs::copy(kTiny, dir, fs::copy_options::recursive);
  return dir;
}

Grid<float> read_truth(const fs::path& dir, const apps::DatasetDescription& d) {
  return apps::read_raster_tif(dir / d.ground_truth->file, d.ground_truth->origin,
                               d.ground_truth->resolution);
}

/// Replaces the dataset's ground truth by `truth` (its geometry goes into dataset.yaml).
void set_truth(const fs::path& dir, const Grid<float>& truth) {
  apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  d.ground_truth->origin = truth.geometry.origin;
  d.ground_truth->resolution = truth.geometry.resolution;
  apps::write_raster_tif(dir / d.ground_truth->file, truth);
  apps::write_dataset_yaml(dir / "dataset.yaml", d);
}

/// Moves the whole dataset by `shift` in the world: poses, the truth's origin and its heights.
/// The clouds are in the sensor frame and stay as they are.
void shift_dataset(const fs::path& dir, const Eigen::Vector3d& shift) {
  std::vector<apps::TimedPose> poses = apps::read_tum_poses(dir / "poses.txt");
  for (apps::TimedPose& p : poses) p.T_world_base.translation() += shift;
  apps::write_tum_poses(dir / "poses.txt", poses);
  const apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  if (!d.ground_truth) return;
  Grid<float> truth = read_truth(dir, d);
  truth.geometry.origin += shift.head<2>();
  for (float& v : truth.data) v = static_cast<float>(static_cast<double>(v) + shift.z());
  set_truth(dir, truth);
}

void remove_truth(const fs::path& dir) {
  apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  fs::remove(dir / d.ground_truth->file);
  d.ground_truth.reset();
  apps::write_dataset_yaml(dir / "dataset.yaml", d);
}

/// Writes tiny_stubble's first `frames` frames to `dir` with each cloud changed by `change`.
void rewrite_tiny(const fs::path& dir,
                  std::size_t frames,
                  const std::function<void(std::vector<Eigen::Vector3f>&)>& change) {
  const apps::Dataset tiny = apps::Dataset::open(kTiny);
  apps::DatasetWriter writer(dir, tiny.description());
  for (std::size_t k = 0; k < frames; ++k) {
    undergrowth::io::PointCloudData cloud = tiny.load_cloud(k);
    change(cloud.points);
    writer.add_cloud_frame(tiny.poses()[k], cloud.points);
  }
  writer.set_ground_truth(*tiny.load_ground_truth());
  writer.finish();
}

bool has_warning(const cli::PipelineResult& r, const std::string& text) {
  return std::any_of(r.warnings.begin(), r.warnings.end(),
                     [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

std::string warnings_of(const cli::PipelineResult& r) {
  std::string all;
  for (const std::string& w : r.warnings) all += "[" + w + "] ";
  return all;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary) << text;
}

}  // namespace

TEST_CASE("A georeferenced copy (shifted by 500 km, 5400 km, 300 m) gives the same maps",
          "[pipeline][georeferenced]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path utm = copy_of_tiny(tmp, "utm");
  const Eigen::Vector3d shift(500000.0, 5400000.0, 300.0);
  shift_dataset(utm, shift);
  const cli::PipelineResult a = run_on(kTiny);
  const cli::PipelineResult b = run_on(utm);

  // The outputs are in world coordinates: the same raster, moved by the shift.
  CHECK(b.ground.geometry.origin == a.ground.geometry.origin + shift.head<2>());
  REQUIRE(b.ground.geometry.rows == a.ground.geometry.rows);
  REQUIRE(b.ground.geometry.cols == a.ground.geometry.cols);
  const auto compare = [&](const Grid<float>& ga, const Grid<float>& gb, double dz) {
    std::size_t known = 0;
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ga.data.size(); ++i) {
      if (std::isfinite(ga.data[i]) != std::isfinite(gb.data[i])) {
        ++differ;
        continue;
      }
      if (!std::isfinite(ga.data[i])) continue;
      ++known;
      // 2e-4 m: float holds 300 m to 3e-5 m; the maps themselves are the same.
      if (std::abs(static_cast<double>(gb.data[i]) - dz - static_cast<double>(ga.data[i])) > 2e-4) {
        ++differ;
      }
    }
    INFO("known " << known << ", differ " << differ);
    CHECK(known > 3000);
    CHECK(differ == 0);
  };
  compare(a.ground, b.ground, shift.z());
  compare(a.ground_std, b.ground_std, 0.0);
  compare(a.baselines.median, b.baselines.median, shift.z());
  compare(a.baselines.minimum, b.baselines.minimum, shift.z());
  CHECK(b.points_used == a.points_used);
  CHECK(b.contact_samples == a.contact_samples);
  // The same metrics (truth heights in float at 300 m move by < 2e-5 m).
  for (const char* method : {"mean", "median", "minimum", "proposed"}) {
    INFO(method);
    const undergrowth::ErrorMetrics& ma = a.metrics.at(method);
    const undergrowth::ErrorMetrics& mb = b.metrics.at(method);
    CHECK(mb.cells == ma.cells);
    CHECK(std::abs(mb.rmse - ma.rmse) < 5e-5);
    CHECK(std::abs(mb.mean_error - ma.mean_error) < 5e-5);
    CHECK(std::abs(mb.p95_abs_error - ma.p95_abs_error) < 5e-5);
  }
  CHECK(a.metrics.at("proposed").rmse < 0.04);
  // The run's local frame sits at the truth's origin and the first pose's height.
  CHECK(b.origin.head<2>() == shift.head<2>());
  CHECK(std::abs(b.origin.z() - a.origin.z() - shift.z()) < 1e-9);
}

TEST_CASE("Without ground truth a georeferenced copy also gives the same map",
          "[pipeline][georeferenced]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path local = copy_of_tiny(tmp, "local");
  remove_truth(local);
  const fs::path utm = copy_of_tiny(tmp, "utm");
  remove_truth(utm);
  const Eigen::Vector3d shift(500000.0, 5400000.0, 300.0);
  shift_dataset(utm, shift);
  const cli::PipelineResult a = run_on(local);
  const cli::PipelineResult b = run_on(utm);
  REQUIRE_FALSE(b.truth);
  const GridGeometry& ga = a.ground.geometry;
  const GridGeometry& gb = b.ground.geometry;
  // The lattice is snapped to multiples of the resolution in world coordinates, so the shifted
  // raster may start one cell earlier or later; compare cell by cell at the same world place.
  CHECK((gb.origin - ga.origin - shift.head<2>()).cwiseAbs().maxCoeff() <= ga.resolution + 1e-6);
  std::size_t known = 0;
  std::size_t differ = 0;
  for (int r = 0; r < ga.rows; ++r) {
    for (int c = 0; c < ga.cols; ++c) {
      const float va = a.ground(r, c);
      const auto cb = gb.cell_of(ga.cell_center({c, r}) + shift.head<2>());
      const float vb = cb ? b.ground.at(*cb) : std::numeric_limits<float>::quiet_NaN();
      if (std::isfinite(va) != std::isfinite(vb)) {
        ++differ;
        continue;
      }
      if (!std::isfinite(va)) continue;
      ++known;
      if (std::abs(static_cast<double>(vb) - shift.z() - static_cast<double>(va)) > 2e-4) {
        ++differ;
      }
    }
  }
  INFO("known " << known << ", differ " << differ);
  CHECK(known > 4000);
  CHECK(differ == 0);
}

namespace {

/// The mean height of the simulator's true ground over each cell (8 x 8 samples). A cell's
/// estimate stands for its whole footprint; the value at its centre would add the stubble
/// field's 3 cm roughness, sampled at other places on the two lattices, to the comparison.
Grid<float> cell_mean_truth(const undergrowth::sim::Field& field, const GridGeometry& g) {
  constexpr int kSub = 8;
  Grid<float> truth(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      double sum = 0.0;
      for (int i = 0; i < kSub; ++i) {
        for (int j = 0; j < kSub; ++j) {
          const double x = g.origin.x() + g.resolution * (c + (i + 0.5) / kSub);
          const double y = g.origin.y() + g.resolution * (r + (j + 0.5) / kSub);
          sum += field.ground_height(x, y);
        }
      }
      truth(r, c) = static_cast<float>(sum / (kSub * kSub));
    }
  }
  return truth;
}

}  // namespace

TEST_CASE("A ground truth half a cell off the lattice gives the same scores",
          "[pipeline][lattice]") {
  // The simulator's exact truth of tiny_stubble's field (see data/README.md) on a raster whose
  // origin is 0.05 m (half a cell) off the committed one, and on the committed lattice.
  undergrowth::sim::ScenarioParams p = undergrowth::sim::scenario("stubble");
  p.extent = Eigen::AlignedBox2d(Eigen::Vector2d(-1.0, -1.0), Eigen::Vector2d(11.0, 11.0));
  const undergrowth::sim::Field field(p, 1);
  GridGeometry aligned;
  aligned.origin = Eigen::Vector2d(0.0, 0.0);
  aligned.resolution = 0.1;
  aligned.rows = aligned.cols = 99;
  GridGeometry off = aligned;
  off.origin = Eigen::Vector2d(0.05, 0.05);

  const undergrowth::testing::TempDir tmp;
  const fs::path dir_aligned = copy_of_tiny(tmp, "aligned");
  set_truth(dir_aligned, cell_mean_truth(field, aligned));
  const fs::path dir_off = copy_of_tiny(tmp, "off");
  set_truth(dir_off, cell_mean_truth(field, off));
  // Scores averaged over two sampler seeds.
  struct Scores {
    double cells = 0.0, me = 0.0, rmse = 0.0, p95 = 0.0;
    std::size_t observed_without_estimate = 0;
  };
  const auto scores_of = [](const fs::path& dir) {
    Scores s;
    for (const std::uint64_t seed : {1U, 3U}) {
      cli::PipelineOptions options;
      options.params.grid.seed = seed;
      const cli::PipelineResult r = cli::run_pipeline(apps::Dataset::open(dir), options);
      const undergrowth::ErrorMetrics& m = r.metrics.at("proposed");
      s.cells += 0.5 * static_cast<double>(m.cells);
      s.me += 0.5 * m.mean_error;
      s.rmse += 0.5 * m.rmse;
      s.p95 += 0.5 * m.p95_abs_error;
      s.observed_without_estimate += r.cells_observed_without_estimate;
    }
    return s;
  };
  const Scores a = scores_of(dir_aligned);
  const Scores b = scores_of(dir_off);
  INFO("aligned: " << a.cells << " cells, ME " << 1e3 * a.me << " RMSE " << 1e3 * a.rmse << " P95 "
                   << 1e3 * a.p95 << " mm");
  INFO("off:     " << b.cells << " cells, ME " << 1e3 * b.me << " RMSE " << 1e3 * b.rmse << " P95 "
                   << 1e3 * b.p95 << " mm");
  // Both truths lie on the estimator's own lattice, so every observed truth cell gets an
  // estimate (half a cell off, 49 did not: window cells were painted across cell edges).
  CHECK(a.observed_without_estimate == 0);
  CHECK(b.observed_without_estimate == 0);
  // Tolerances from the spread of the scores over lattice offsets (0, 0.025, 0.05, 0.075 m)
  // and seeds, which cut the same points into different cells: RMSE 21.3-22.8 mm, P95
  // 45.0-49.4 mm, ME 0.8-2.0 mm, cells 3848-3917 (gcc 12 Release). Measured here: RMSE 21.6 vs
  // 22.6 mm, P95 45.4 vs 46.4 mm. Half a cell off the lattice (seed 3): RMSE 21.3 -> 27.8 mm,
  // P95 45.0 -> 62.3 mm.
  CHECK(std::abs(b.cells - a.cells) < 0.03 * a.cells);
  CHECK(std::abs(b.rmse - a.rmse) < 0.1 * a.rmse);
  CHECK(std::abs(b.me - a.me) < 0.003);
  CHECK(std::abs(b.p95 - a.p95) < 0.1 * a.p95);
  CHECK(a.rmse < 0.03);
}

TEST_CASE("A ground truth finer than the estimator's cells gets the estimate in every cell",
          "[pipeline][lattice]") {
  // tiny_stubble's truth at 0.05 m (each 0.1 m cell's value in its 2 x 2 quarters): the
  // estimator runs on its own 0.1 m lattice, as before, and every fine cell takes the estimate
  // of the cell over its centre (before, only one quarter in four got one).
  const undergrowth::testing::TempDir tmp;
  const cli::PipelineResult coarse = run_on(kTiny);
  const fs::path dir = copy_of_tiny(tmp, "fine");
  GridGeometry fine_geometry = coarse.truth->geometry;
  fine_geometry.resolution = 0.05;
  fine_geometry.rows *= 2;
  fine_geometry.cols *= 2;
  Grid<float> fine_truth(fine_geometry);
  for (int r = 0; r < fine_geometry.rows; ++r) {
    for (int c = 0; c < fine_geometry.cols; ++c) fine_truth(r, c) = (*coarse.truth)(r / 2, c / 2);
  }
  set_truth(dir, fine_truth);
  const cli::PipelineResult fine = run_on(dir);
  INFO(warnings_of(fine));
  CHECK(has_warning(fine,
                    "the ground truth's raster has cells of 0.05 m and the estimator's of "
                    "0.1 m (grid.resolution)"));
  CHECK_FALSE(has_warning(coarse, "(grid.resolution)"));
  // Every fine cell holds the coarse run's estimate of the cell over it (NaN where none).
  Grid<float> expected(fine_geometry);
  for (int r = 0; r < fine_geometry.rows; ++r) {
    for (int c = 0; c < fine_geometry.cols; ++c) expected(r, c) = coarse.ground(r / 2, c / 2);
  }
  CHECK(same_values(fine.ground, expected));
  CHECK(fine.cells_estimated == 4 * coarse.cells_estimated);
  CHECK(fine.truth_cells_estimated == 4 * coarse.truth_cells_estimated);
  // A coarser truth is said too: each of its cells holds the mean of four estimates.
  const fs::path coarser_dir = copy_of_tiny(tmp, "coarser");
  GridGeometry coarser = coarse.truth->geometry;
  coarser.resolution = 0.2;
  coarser.rows /= 2;
  coarser.cols /= 2;
  set_truth(coarser_dir, Grid<float>(coarser, 0.0F));
  const cli::PipelineResult wide = run_on(coarser_dir);
  CHECK(has_warning(wide, "cells of 0.2 m and the estimator's of 0.1 m"));
}

TEST_CASE("Every method is scored over one cell set: truth, observed, every map finite",
          "[pipeline][metrics]") {
  const cli::PipelineResult r = run_on(kTiny);
  REQUIRE(r.truth);
  const Grid<float>& truth = *r.truth;
  REQUIRE(r.evaluated_cells.size() == truth.data.size());
  const std::vector<const Grid<float>*> maps{&r.baselines.mean, &r.baselines.median,
                                             &r.baselines.minimum, &r.ground};
  std::size_t scored = 0;
  std::size_t observed_truth = 0;
  for (std::size_t i = 0; i < truth.data.size(); ++i) {
    bool all = std::isfinite(truth.data[i]) && r.baselines.count.data[i] >= 1.0F;
    observed_truth += all ? 1 : 0;
    for (const Grid<float>* m : maps) all = all && std::isfinite(m->data[i]);
    CHECK(r.evaluated_cells[i] == all);
    scored += all ? 1 : 0;
  }
  // The proposed map leaves some observed cells unknown, and those leave every method's set.
  CHECK(observed_truth == scored + r.cells_observed_without_estimate);
  REQUIRE(scored > 1000);
  for (const char* name : {"mean", "median", "minimum", "proposed"}) {
    CHECK(r.metrics.at(name).cells == scored);
  }
  const undergrowth::ErrorMetrics proposed =
      undergrowth::error_metrics(r.ground.data, truth.data, r.evaluated_cells);
  CHECK(r.metrics.at("proposed").rmse == proposed.rmse);
}

TEST_CASE("run stops when no point falls inside the output raster", "[pipeline][warnings]") {
  // A ground truth 10 km away (poses in another frame than the truth): nothing to estimate.
  const undergrowth::testing::TempDir tmp;
  const fs::path dir = copy_of_tiny(tmp, "far_truth");
  const apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  Grid<float> truth = read_truth(dir, d);
  truth.geometry.origin = Eigen::Vector2d(10000.0, 10000.0);
  set_truth(dir, truth);
  CHECK_THROWS_WITH(run_on(dir), Catch::Contains("far_truth: nothing estimated: no point fell "
                                                 "inside the output raster") &&
                                     Catch::Contains("x [10000.000, 10010.000]"));
  // Every frame unreadable (and skipped): the run stops, naming the first unreadable frame.
  const fs::path empty = tmp / "unreadable";
  fs::copy(kTiny, empty, fs::copy_options::recursive);
  for (const fs::directory_entry& e : fs::directory_iterator(empty / "clouds")) {
    write_text(e.path(), "ply\n");
  }
  cli::PipelineOptions options;
  options.skip_bad_frames = true;
  CHECK_THROWS_WITH(cli::run_pipeline(apps::Dataset::open(empty), options),
                    Catch::Contains("unreadable: no readable frame (all 20 skipped; the first: ") &&
                        Catch::Contains("000000.ply: bad header"));
}

TEST_CASE("run warns when the truth is mostly not covered", "[pipeline][warnings]") {
  const undergrowth::testing::TempDir tmp;
  const cli::PipelineResult tiny = run_on(kTiny);
  // The truth cropped to the cells the drive covers: no coverage warning.
  const fs::path covered = copy_of_tiny(tmp, "covered");
  {
    const GridGeometry& g = tiny.ground.geometry;
    int r0 = g.rows, r1 = -1, c0 = g.cols, c1 = -1;
    for (int r = 0; r < g.rows; ++r) {
      for (int c = 0; c < g.cols; ++c) {
        if (!std::isfinite(tiny.ground(r, c))) continue;
        r0 = std::min(r0, r);
        r1 = std::max(r1, r);
        c0 = std::min(c0, c);
        c1 = std::max(c1, c);
      }
    }
    REQUIRE(r1 >= r0);
    GridGeometry crop = g;
    crop.origin = g.cell_center({c0, r0}) - Eigen::Vector2d::Constant(0.5 * g.resolution);
    crop.rows = r1 - r0 + 1;
    crop.cols = c1 - c0 + 1;
    Grid<float> truth(crop);
    for (int r = 0; r < crop.rows; ++r) {
      for (int c = 0; c < crop.cols; ++c) truth(r, c) = (*tiny.truth)(r0 + r, c0 + c);
    }
    set_truth(covered, truth);
  }
  const cli::PipelineResult inside = run_on(covered);
  INFO(warnings_of(inside));
  CHECK_FALSE(has_warning(inside, "of the ground truth's"));
  CHECK(inside.truth_cells_estimated > inside.truth_cells / 2);
  // The truth padded to 30 m x 30 m: the drive covers about 5 % of it.
  const fs::path padded = copy_of_tiny(tmp, "padded");
  {
    GridGeometry big = tiny.truth->geometry;
    big.origin -= Eigen::Vector2d(10.0, 10.0);
    big.rows = big.cols = 300;
    Grid<float> truth(big, 0.0F);
    for (int r = 0; r < 100; ++r) {
      for (int c = 0; c < 100; ++c) truth(r + 100, c + 100) = (*tiny.truth)(r, c);
    }
    set_truth(padded, truth);
  }
  const cli::PipelineResult outside = run_on(padded);
  INFO(warnings_of(outside));
  CHECK(has_warning(outside, "of the ground truth's 90000 cells got an estimate (below 50.0 %)"));
  CHECK(outside.truth_cells == 90000);
}

TEST_CASE("run warns when the model learned from few wheel contacts", "[pipeline][warnings]") {
  const undergrowth::testing::TempDir tmp;
  // The first 4 frames: the wheels have not yet reached ground the camera saw.
  rewrite_tiny(tmp / "short", 4, [](std::vector<Eigen::Vector3f>&) {});
  const cli::PipelineResult short_run = run_on(tmp / "short");
  INFO(warnings_of(short_run));
  CHECK(short_run.contact_samples < 1000);
  CHECK(has_warning(short_run, "wheel-contact samples (fewer than 1000)"));
  CHECK(has_warning(short_run, "prior model"));
  const cli::PipelineResult full = run_on(kTiny);
  INFO(warnings_of(full));
  CHECK(full.contact_samples >= 1000);
  CHECK_FALSE(has_warning(full, "wheel-contact samples"));
  CHECK_FALSE(has_warning(full, "outside the estimator's window"));
  CHECK_FALSE(has_warning(full, "non-finite"));
}

TEST_CASE("run warns when most points fall outside the window", "[pipeline][warnings]") {
  const undergrowth::testing::TempDir tmp;
  // Each cloud gets twice its points again, 60 m farther along the camera's z (forward).
  rewrite_tiny(tmp / "far", 20, [](std::vector<Eigen::Vector3f>& points) {
    const std::size_t n = points.size();
    for (int copy = 0; copy < 2; ++copy) {
      for (std::size_t i = 0; i < n; ++i) {
        points.push_back(points[i] +
                         Eigen::Vector3f(0.0F, 0.0F, 60.0F + 10.0F * static_cast<float>(copy)));
      }
    }
  });
  const cli::PipelineResult r = run_on(tmp / "far");
  INFO(warnings_of(r));
  CHECK(has_warning(r, "fell outside the estimator's window (more than 50.0 %)"));
  CHECK(has_warning(r, "the window's size (now 10 m x 10 m: grid.cols x grid.rows cells"));
  CHECK(r.points_outside_window > r.points_read / 2);
}

TEST_CASE("run warns when many points are non-finite", "[pipeline][warnings]") {
  const undergrowth::testing::TempDir tmp;
  rewrite_tiny(tmp / "nan", 20, [](std::vector<Eigen::Vector3f>& points) {
    const std::size_t n = points.size();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < n / 8; ++i) points.emplace_back(nan, 1.0F, 2.0F);
  });
  const cli::PipelineResult r = run_on(tmp / "nan");
  INFO(warnings_of(r));
  CHECK(has_warning(r, "were non-finite (more than 5.0 %)"));
  CHECK(r.points_non_finite > r.points_read / 10);
}

TEST_CASE("summary.json is the manifest: every output with its size and SHA-256",
          "[pipeline][summary]") {
  const undergrowth::testing::TempDir tmp;
  const cli::PipelineResult r = run_on(kTiny);
  // The account adds up.
  CHECK(r.points_read == r.points_used + r.points_outside_window + r.points_non_finite);
  CHECK(r.points_in_output <= r.points_used);
  CHECK(r.frames == 20);
  std::size_t by_state = 0;
  for (const auto& kv : r.cells_by_state) by_state += kv.second;
  CHECK(by_state == r.cells_estimated);
  CHECK(r.cells_by_state.at("observed") > 0);

  const fs::path out = tmp / "out";
  const std::vector<std::string> written = cli::write_run_outputs(out, r);
  REQUIRE(written.size() == 12);
  CHECK(written.back() == cli::kSummaryFile);
  // Every file in the folder is listed, and only those; summary.json lists the others.
  std::set<std::string> on_disk;
  for (const fs::directory_entry& e : fs::directory_iterator(out)) {
    on_disk.insert(e.path().filename().string());
  }
  CHECK(on_disk == std::set<std::string>(written.begin(), written.end()));
  const std::vector<std::string> listed = cli::manifest_files(out / cli::kSummaryFile);
  CHECK(listed == std::vector<std::string>(written.begin(), written.end() - 1));
  const std::set<std::string> known(cli::run_output_names().begin(), cli::run_output_names().end());
  const std::string summary = read_text(out / cli::kSummaryFile);
  for (const std::string& name : written) {
    INFO(name);
    CHECK(known.count(name) == 1);
    if (name == cli::kSummaryFile) continue;
    const cli::FileDigest d = cli::digest_file(out / name);
    CHECK(d.bytes == fs::file_size(out / name));
    CHECK_THAT(summary, Catch::Contains("\"file\": \"" + name +
                                        "\",\n      \"bytes\": " + std::to_string(d.bytes) +
                                        ",\n      \"sha256\": \"" + d.sha256 + "\""));
  }
  CHECK_THAT(summary, Catch::Contains("\"format\": \"undergrowth-run-summary/1\""));
  CHECK_THAT(summary, Catch::Contains("\"read\": " + std::to_string(r.points_read)));
  CHECK_THAT(summary, Catch::Contains("\"processed\": 20"));
  // One wheel-check entry per depth class, the first one's edge 2 cm.
  CHECK_THAT(summary, Catch::Contains("\"wheel_checks\": [{\n      \"depth_below_m\": 0.02,"));
  std::size_t entries = 0;
  for (std::size_t at = summary.find("\"depth_below_m\""); at != std::string::npos;
       at = summary.find("\"depth_below_m\"", at + 1)) {
    ++entries;
  }
  CHECK(entries == undergrowth::WheelCheckedError::kClasses);
  CHECK_THAT(summary, Catch::Contains("\"depth_below_m\": null,"));
  CHECK_THAT(summary, Catch::Contains("\"contact_samples\": " + std::to_string(r.contact_samples)));
  CHECK_THAT(summary, Catch::Contains("\"wall_time_s\": "));
  CHECK_THAT(summary, Catch::Contains("\"warnings\": [\"only 37.2 % of the ground truth's"));
}

TEST_CASE(
    "ground_state.tif: 0 exactly where ground.tif is NaN, 1 exactly where the baselines "
    "saw points, bridged and frozen never beyond bridge_radius of them",
    "[pipeline][state]") {
  const undergrowth::testing::TempDir tmp;
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  SECTION("no expiry (the default)") {}
  SECTION("horizon_frames 3: cells whose data expired freeze") {
    options.params.grid.horizon_frames = 3;
  }
  const cli::PipelineResult r = cli::run_pipeline(apps::Dataset::open(kTiny), options);
  const fs::path out = tmp / "out";
  cli::write_run_outputs(out, r);
  const cv::Mat state = cv::imread((out / "ground_state.tif").string(), cv::IMREAD_UNCHANGED);
  REQUIRE(state.type() == CV_8UC1);
  const GridGeometry geometry = apps::read_grid_yaml(out / "ground.yaml");
  REQUIRE(state.rows == geometry.rows);
  REQUIRE(state.cols == geometry.cols);
  const Grid<float> ground =
      apps::read_raster_tif(out / "ground.tif", geometry.origin, geometry.resolution);
  const Grid<float>& count = r.baselines.count;  // points the baselines saw, per cell
  REQUIRE(count.geometry.rows == geometry.rows);
  REQUIRE(count.geometry.cols == geometry.cols);
  const int radius = options.params.grid.bridge_radius;
  // Chebyshev distance from (r, c) to the nearest cell with points, if within `radius`.
  const auto near_points = [&](int row, int col) {
    for (int rr = std::max(row - radius, 0); rr <= std::min(row + radius, count.rows() - 1); ++rr) {
      for (int cc = std::max(col - radius, 0); cc <= std::min(col + radius, count.cols() - 1);
           ++cc) {
        if (count(rr, cc) > 0.0F) return true;
      }
    }
    return false;
  };
  std::size_t by_value[256] = {};
  std::size_t nan_mismatch = 0;
  std::size_t measured_mismatch = 0;
  std::size_t too_far = 0;
  for (int row = 0; row < state.rows; ++row) {
    for (int col = 0; col < state.cols; ++col) {
      const std::uint8_t v = state.at<std::uint8_t>(row, col);
      ++by_value[v];
      if ((v == 0) != std::isnan(ground(row, col))) ++nan_mismatch;
      // Measured where the baselines saw points: a point the estimator binned makes its cell
      // measured in the same update, painted with support > 0, which a later visit without data
      // cannot overwrite; and the estimator bins only points the baselines also see (tiny_stubble
      // has none beyond the window's height range, which the estimator alone drops).
      if ((v == 1) != (count(row, col) > 0.0F)) ++measured_mismatch;
      // Bridged (and frozen, which was bridged when painted) only within bridge_radius of data.
      if (v >= 2 && !near_points(row, col)) ++too_far;
    }
  }
  CHECK(by_value[0] + by_value[1] + by_value[2] + by_value[3] ==
        static_cast<std::size_t>(state.rows * state.cols));  // values in {0, 1, 2, 3}
  CHECK(nan_mismatch == 0);
  CHECK(measured_mismatch == 0);
  CHECK(too_far == 0);
  CHECK(by_value[1] > 0);
  CHECK(by_value[2] > 0);  // bridging happens here, so the checks above are not vacuous
  CHECK(by_value[0] > 0);
  INFO("frozen " << by_value[3]);
  if (options.params.grid.horizon_frames > 0) CHECK(by_value[3] > 0);
  // summary.json's account agrees with the file.
  CHECK(r.cells_by_state.count("observed") == 1);
  CHECK(r.cells_by_state.at("observed") == by_value[1]);
  CHECK(r.cells_by_state.at("bridged") == by_value[2]);
  CHECK(r.cells_by_state.count("frozen") == (by_value[3] > 0 ? 1U : 0U));
  CHECK(r.cells_estimated == by_value[1] + by_value[2] + by_value[3]);
  const std::string summary = read_text(out / cli::kSummaryFile);
  CHECK_THAT(summary,
             Catch::Contains("\"by_state\": {\n      \"observed\": " + std::to_string(by_value[1]) +
                             ",\n      \"bridged\": " + std::to_string(by_value[2]) +
                             ",\n      \"frozen\": " + std::to_string(by_value[3]) + "\n"));
}

TEST_CASE("SHA-256 matches the FIPS 180-4 examples", "[pipeline][summary]") {
  CHECK(cli::sha256_hex("", 0) ==
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(cli::sha256_hex("abc", 3) ==
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string two_blocks = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  CHECK(cli::sha256_hex(two_blocks.data(), two_blocks.size()) ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // Fed in uneven pieces: the same digest.
  const std::string million(1000000, 'a');
  cli::Sha256 h;
  for (std::size_t at = 0; at < million.size();) {
    const std::size_t take = std::min<std::size_t>(at % 127 + 1, million.size() - at);
    h.update(million.data() + at, take);
    at += take;
  }
  CHECK(h.hex_digest() == "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("prepare_output_folder removes the previous run's outputs and nothing else",
          "[pipeline][output]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path out = tmp / "out";
  fs::create_directories(out / "poses_vo.txt");  // a directory with an output's name: kept
  write_text(tmp / "escape.txt", "outside the folder\n");
  write_text(out / cli::kSummaryFile,
             "{\n  \"outputs\": [{\n      \"file\": \"ground.tif\"\n    }, {\n      \"file\": "
             "\"layer_of_a_newer_version.tif\"\n    }, {\n      \"file\": \"../escape.txt\"\n    "
             "}]\n}\n");
  for (const char* name :
       {"ground.tif", "layer_of_a_newer_version.tif", "metrics.json", "height_model.txt.tmp",
        "ground.png.tmp-4242", "notes.txt", "ground.tif.tmp-x", "ground.tif.old"}) {
    write_text(out / name, "x");
  }
  const std::vector<std::string> removed = cli::prepare_output_folder(out);
  REQUIRE_FALSE(removed.empty());
  CHECK(removed.front() == cli::kSummaryFile);
  for (const char* gone : {"summary.json", "ground.tif", "layer_of_a_newer_version.tif",
                           "metrics.json", "height_model.txt.tmp", "ground.png.tmp-4242"}) {
    INFO(gone);
    CHECK_FALSE(fs::exists(out / gone));
  }
  for (const char* kept : {"notes.txt", "ground.tif.tmp-x", "ground.tif.old", "poses_vo.txt"}) {
    INFO(kept);
    CHECK(fs::exists(out / kept));
  }
  CHECK(fs::exists(tmp / "escape.txt"));
  CHECK(removed.size() == 6);
}

TEST_CASE("prepare_output_folder checks --out before the run", "[pipeline][output]") {
  const undergrowth::testing::TempDir tmp;
  write_text(tmp / "a_file", "x");
  CHECK_THROWS_WITH(cli::prepare_output_folder(tmp / "a_file"),
                    Catch::Contains("a_file: the output folder exists and is not a directory"));
  CHECK_THROWS_WITH(cli::prepare_output_folder(tmp / "a_file" / "sub"),
                    Catch::Contains("sub: cannot create the output folder"));
  CHECK(cli::prepare_output_folder(tmp / "new" / "nested").empty());
  CHECK(fs::is_directory(tmp / "new" / "nested"));
  CHECK(fs::is_empty(tmp / "new" / "nested"));  // the probe is gone
}

TEST_CASE("A run into an old folder leaves exactly the new run's output set",
          "[pipeline][output]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path out = tmp / "out";
  cli::write_run_outputs(out, run_on(kTiny));
  REQUIRE(fs::exists(out / "metrics.json"));
  const fs::path no_truth = copy_of_tiny(tmp, "no_truth");
  remove_truth(no_truth);
  // What `run` does: prepare the folder, run, write.
  cli::prepare_output_folder(out);
  const std::vector<std::string> written = cli::write_run_outputs(out, run_on(no_truth));
  std::set<std::string> on_disk;
  for (const fs::directory_entry& e : fs::directory_iterator(out)) {
    on_disk.insert(e.path().filename().string());
  }
  CHECK(on_disk == std::set<std::string>(written.begin(), written.end()));
  CHECK_FALSE(fs::exists(out / "metrics.json"));
}

namespace {

/// Reports the dataset's base frame `above` metres up its own z axis (a ROS base_link above the
/// ground): every pose moves up, T_base_sensor moves down by as much, so the sensor -- and every
/// point -- stays where it was. `contact_height` goes into dataset.yaml (0: key absent).
void raise_base(const fs::path& dir, double above, double contact_height) {
  std::vector<apps::TimedPose> poses = apps::read_tum_poses(dir / "poses.txt");
  for (apps::TimedPose& p : poses)
    p.T_world_base = p.T_world_base * Eigen::Translation3d(0, 0, above);
  apps::write_tum_poses(dir / "poses.txt", poses);
  apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  d.sensor.T_base_sensor = Eigen::Translation3d(0, 0, -above) * d.sensor.T_base_sensor;
  d.vehicle.contact_height = contact_height;
  apps::write_dataset_yaml(dir / "dataset.yaml", d);
}

const char* const kModeWarning = "height model's mode sits";

}  // namespace

TEST_CASE("A base frame 0.3 m above the ground is warned about, and contact_height fixes it",
          "[pipeline][warnings][contact_height]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path unset = copy_of_tiny(tmp, "base_link_unset");
  raise_base(unset, 0.3, 0.0);
  const fs::path set = copy_of_tiny(tmp, "base_link_set");
  raise_base(set, 0.3, -0.3);
  REQUIRE(apps::read_dataset_yaml(set / "dataset.yaml").vehicle.contact_height == -0.3);

  const cli::PipelineResult a = run_on(kTiny);
  const cli::PipelineResult b = run_on(unset);
  const cli::PipelineResult c = run_on(set);
  INFO("tiny: " << warnings_of(a) << " mode " << a.model_mode);
  INFO("unset: " << warnings_of(b) << " mode " << b.model_mode);
  INFO("set: " << warnings_of(c) << " mode " << c.model_mode);
  CHECK(std::abs(a.model_mode) <= cli::kWarnModelMode);  // measured -5 mm
  CHECK_FALSE(has_warning(a, kModeWarning));
  CHECK(b.model_mode < -0.25);  // the points sit 0.3 m below the assumed contact plane
  CHECK(has_warning(b, kModeWarning));
  CHECK(has_warning(b, "base frame's origin above the ground"));
  CHECK(has_warning(b, "vehicle.contact_height"));
  CHECK_FALSE(has_warning(c, kModeWarning));
  CHECK(c.model_mode == a.model_mode);

  // The warning reaches summary.json; with the key the run is the original run.
  cli::write_run_outputs(tmp / "out_unset", b);
  CHECK(read_text(tmp / "out_unset" / "summary.json").find(kModeWarning) != std::string::npos);
  cli::write_run_outputs(tmp / "out_set", c);
  CHECK(read_text(tmp / "out_set" / "summary.json").find(kModeWarning) == std::string::npos);
  CHECK(c.contact_samples == a.contact_samples);
  REQUIRE(c.ground.data.size() == a.ground.data.size());
  std::size_t known = 0;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.ground.data.size(); ++i) {
    const float va = a.ground.data[i];
    const float vc = c.ground.data[i];
    if (std::isfinite(va) != std::isfinite(vc)) {
      ++differ;
      continue;
    }
    if (!std::isfinite(va)) continue;
    ++known;
    if (std::abs(va - vc) > 1e-4F) ++differ;
  }
  INFO("known " << known << ", differ " << differ);
  CHECK(known > 3000);
  CHECK(differ == 0);
  CHECK(std::abs(c.metrics.at("proposed").mean_error - a.metrics.at("proposed").mean_error) < 1e-5);
  // Without it the map is lifted (measured: mean error 21 mm instead of 2 mm; the sampler's
  // bounds near the observed heights keep it from moving the whole 0.3 m).
  CHECK(b.metrics.at("proposed").mean_error > a.metrics.at("proposed").mean_error + 0.01);
}

TEST_CASE("dataset.yaml's vehicle.contact_height: optional, finite, within +-5 m",
          "[pipeline][contact_height]") {
  const undergrowth::testing::TempDir tmp;
  CHECK(apps::read_dataset_yaml(kTiny / "dataset.yaml").vehicle.contact_height == 0.0);
  const fs::path dir = copy_of_tiny(tmp, "bad_height");
  const std::string yaml = read_text(dir / "dataset.yaml");
  const std::string anchor = "  contact_length: 0.15\n";
  REQUIRE(yaml.find(anchor) != std::string::npos);
  const auto with_height = [&](const std::string& value) {
    std::string text = yaml;
    text.insert(text.find(anchor) + anchor.size(), "  contact_height: " + value + "\n");
    write_text(dir / "dataset.yaml", text);
  };
  with_height("-0.45");
  CHECK(apps::read_dataset_yaml(dir / "dataset.yaml").vehicle.contact_height == -0.45);
  for (const char* bad : {"5.5", ".nan", "high"}) {
    INFO(bad);
    with_height(bad);
    try {
      (void)apps::read_dataset_yaml(dir / "dataset.yaml");
      FAIL("accepted contact_height: " << bad);
    } catch (const std::exception& e) {
      const std::string what = e.what();
      CHECK(what.find("dataset.yaml") != std::string::npos);
      CHECK(what.find("vehicle.contact_height") != std::string::npos);
    }
  }
}

/// Kolmogorov-Smirnov distance between two models' distributions (same bins).
double ks_distance(const undergrowth::HeightModel<double>& a,
                   const undergrowth::HeightModel<double>& b) {
  REQUIRE(a.num_bins() == b.num_bins());
  double ca = 0.0;
  double cb = 0.0;
  double worst = 0.0;
  for (std::size_t i = 0; i < a.num_bins(); ++i) {
    ca += a.counts()[i] / a.total_weight();
    cb += b.counts()[i] / b.total_weight();
    worst = std::max(worst, std::abs(ca - cb));
  }
  return worst;
}

// tests/data/models/stubble_150_frames.txt: the model of a long run on another field, made with
//   undergrowth simulate DIR --frames 150 --seed 7
//   undergrowth run DIR --out OUT --seed 3        (OUT/height_model.txt; sample weight 54,383)
TEST_CASE("A warm start from a long run no longer dominates tiny_stubble",
          "[pipeline][warm_start]") {
  const fs::path long_run = "tests/data/models/stubble_150_frames.txt";
  const undergrowth::HeightModel<double> warm = undergrowth::io::load_height_model(long_run);
  const auto run_warm = [&](std::optional<double> cap) {
    cli::PipelineOptions options;
    options.params.grid.seed = 3;
    options.warm_start = long_run;
    if (cap) options.params.warm_start_weight = *cap;
    return cli::run_pipeline(apps::Dataset::open(kTiny), options);
  };
  const cli::PipelineResult fresh = run_on(kTiny);
  const cli::PipelineResult capped = run_warm(std::nullopt);  // the default cap, 2000
  const cli::PipelineResult uncapped = run_warm(std::numeric_limits<double>::infinity());
  CHECK(uncapped.warm_start_weight == Approx(54382.86));
  CHECK(capped.warm_start_loaded_weight == Approx(54382.86));
  CHECK(capped.warm_start_weight == Approx(2000.0));

  // Uncapped, the run ends with the long run's model (its own ~2,700 samples vanish beside its
  // 54,383); capped, its own samples have the larger say. Measured KS distances: uncapped 0.008
  // to the warm model and 0.145 to the fresh run's; capped 0.097 and 0.057.
  const double uncapped_to_fresh = ks_distance(uncapped.model, fresh.model);
  const double capped_to_fresh = ks_distance(capped.model, fresh.model);
  INFO("KS to the fresh run's model: uncapped " << uncapped_to_fresh << ", capped "
                                                << capped_to_fresh);
  INFO("KS to the warm model: uncapped " << ks_distance(uncapped.model, warm) << ", capped "
                                         << ks_distance(capped.model, warm));
  CHECK(ks_distance(uncapped.model, warm) < 0.02);
  CHECK(uncapped_to_fresh > 0.1);
  CHECK(capped_to_fresh < 0.6 * uncapped_to_fresh);
  CHECK(capped_to_fresh < ks_distance(capped.model, warm));

  // The map's mean error moves back towards the fresh run's. Measured (gcc 12 Release): fresh
  // -12.2 mm, capped -7.0 mm, uncapped -4.5 mm. Most of what remains is not weight:
  // tiny_stubble's 4.75 m are mapped largely before its own samples arrive, so its mean error
  // follows the shape of whatever model it starts from.
  const double me_fresh = fresh.metrics.at("proposed").mean_error;
  const double me_capped = capped.metrics.at("proposed").mean_error;
  const double me_uncapped = uncapped.metrics.at("proposed").mean_error;
  INFO("proposed ME: no warm start " << 1e3 * me_fresh << " mm, capped " << 1e3 * me_capped
                                     << " mm, uncapped " << 1e3 * me_uncapped << " mm");
  CHECK(std::abs(me_capped - me_fresh) < std::abs(me_uncapped - me_fresh) - 0.001);
}

// ---- World-frame clouds (sensor.frame world: a survey, no trajectory) ---------------------

TEST_CASE("cloud_to_local applies the cloud's origin in double before float", "[pipeline][world]") {
  // A LAS-style cloud: points relative to a georeferenced origin. Float cannot hold 5.4e6 m to
  // better than 0.5 m, so the origin must be added and the local frame subtracted in double.
  undergrowth::io::PointCloudData cloud;
  cloud.origin = Eigen::Vector3d(500000.0, 5400000.0, 300.0);
  cloud.points = {{0.123F, 0.456F, 0.789F}, {-1.5F, 2.25F, -0.001F}};
  Eigen::Isometry3d T_local_sensor = Eigen::Isometry3d::Identity();
  T_local_sensor.translation() = Eigen::Vector3d(-500000.0, -5400000.0, -300.0);
  std::vector<Eigen::Vector3f> local;
  cli::cloud_to_local(cloud, T_local_sensor, local);
  REQUIRE(local.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK((local[i] - cloud.points[i]).cwiseAbs().maxCoeff() < 1e-6F);
  }
  // With a rotation: R (origin + p) + t, all in double.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(5400000.0, -500000.0, -300.0);  // R * origin = (-5.4e6, 5e5)
  cli::cloud_to_local(cloud, T, local);
  CHECK(std::abs(local[0].x() - (-0.456F)) < 1e-5F);
  CHECK(std::abs(local[0].y() - 0.123F) < 1e-5F);
  CHECK(std::abs(local[0].z() - 0.789F) < 1e-5F);
}

namespace {

cli::PipelineResult run_world(const fs::path& dir, const cli::PipelineOptions& base = {}) {
  cli::PipelineOptions options = base;
  options.params.grid.seed = 3;
  return cli::run_pipeline(apps::Dataset::open(dir), options);
}

}  // namespace

TEST_CASE("A world-frame survey runs on the prior model and recovers a tilted plane",
          "[pipeline][world]") {
  const undergrowth::testing::TempDir tmp;
  const undergrowth::testing::WorldSurvey survey;  // 12 m x 10 m, 5 points per cell, 1 cm noise
  for (const int parts : {1, 2}) {
    DYNAMIC_SECTION("a survey in " << parts << " cloud file(s)") {
      const fs::path dir = tmp / ("survey_" + std::to_string(parts));
      survey.write(dir, parts);
      const cli::PipelineResult r = run_world(dir);
      INFO(warnings_of(r));
      CHECK(r.world_frame);
      CHECK(r.frames == static_cast<std::size_t>(parts));
      CHECK(has_warning(r, cli::world_frame_warning("prior")));
      CHECK(r.contact_samples == 0);
      CHECK(r.warnings.size() == 1);  // nothing else is wrong with this survey
      // The window is the raster: every point used but the few that "%.4f" rounded onto the
      // raster's far edge (x = 1212 or y = 3410, outside it).
      CHECK(r.points_used <= r.points);
      CHECK(r.points_used + 10 > r.points);
      CHECK(r.truth_cells_estimated == r.truth_cells);
      CHECK(r.ground.geometry.origin.isApprox(survey.origin));
      CHECK(r.ground.geometry.cols == survey.cols);
      CHECK(r.ground.geometry.rows == survey.rows);
      // The points' median z: the plane's height at the survey's centre, 100 + 0.3 + 0.1 m.
      CHECK(std::abs(r.origin.z() - 100.4) < 0.02);
      REQUIRE(r.metrics.count("proposed") == 1);
      for (const auto& [name, e] : r.metrics) {
        INFO(name << ": cells " << e.cells << ", ME " << 1e3 * e.mean_error << " mm, RMSE "
                  << 1e3 * e.rmse << " mm");
        CHECK(e.cells == r.metrics.at("proposed").cells);
      }
      const undergrowth::ErrorMetrics& m = r.metrics.at("proposed");
      const undergrowth::ErrorMetrics& median = r.metrics.at("median");
      INFO("proposed: cells " << m.cells << ", ME " << 1e3 * m.mean_error << " mm, RMSE "
                              << 1e3 * m.rmse << " mm; median RMSE " << 1e3 * median.rmse);
      CHECK(static_cast<double>(m.cells) > 0.95 * survey.cols * survey.rows);
      // The data: 1 cm noise and ~5 points a cell give the per-cell median an error of about
      // 1.25 * 10 / sqrt(5) = 5.6 mm.
      CHECK(median.rmse < 0.008);
      // The estimate rests on the prior model, whose mass lies above the ground (vegetation):
      // it puts the ground below the bare points' centre, by ~15 mm measured (gcc 12 Release:
      // ME -15.1 / -14.7 mm, RMSE 19.2 / 19.2 mm with 1 / 2 files). Bound: that bias plus
      // twice the median's spread, and the sign of the bias.
      CHECK(m.rmse < 0.025);
      CHECK(m.mean_error < 0.0);
      CHECK(m.mean_error > -0.025);
    }
  }
}

TEST_CASE("A world-frame survey without ground truth maps the points' box on the lattice",
          "[pipeline][world]") {
  const undergrowth::testing::TempDir tmp;
  undergrowth::testing::WorldSurvey survey;
  survey.origin = Eigen::Vector2d(1200.03, 3400.07);  // off the 0.1 m lattice
  survey.write(tmp / "no_truth", 2, false);
  const cli::PipelineResult r = run_world(tmp / "no_truth");
  CHECK(r.metrics.empty());
  // Snapped outwards: x from 1200.0, y from 3400.0 (the box's corner), 12.0x m -> 121 cells.
  CHECK(r.ground.geometry.origin.isApprox(Eigen::Vector2d(1200.0, 3400.0), 1e-12));
  CHECK(r.ground.geometry.cols == 121);
  CHECK(r.ground.geometry.rows == 101);
  CHECK(r.points_used == r.points);
  CHECK(static_cast<double>(r.cells_estimated) > 0.95 * survey.cols * survey.rows);
  CHECK(has_warning(r, cli::world_frame_warning("prior")));
}

TEST_CASE("A world-frame survey at a georeferenced origin gives the same metrics",
          "[pipeline][world]") {
  // The same points handed in as LAS readers return them: relative to an origin in double,
  // once near (1200, 3400) and once shifted by (500 km, 5400 km, 300 m), truth shifted too.
  const undergrowth::testing::TempDir tmp;
  const undergrowth::testing::WorldSurvey survey;
  const std::vector<Eigen::Vector3d> points = survey.points();
  const auto run_at = [&](const Eigen::Vector3d& shift, const std::string& name) {
    undergrowth::testing::WorldSurvey shifted = survey;
    shifted.origin += shift.head<2>();
    shifted.base_height += shift.z();
    const fs::path dir = tmp / name;
    shifted.write(dir, 2);  // the files only give the frame count: read_cloud hands in clouds
    cli::PipelineOptions options;
    options.read_cloud = [&, shift](const apps::Dataset&, std::size_t k) {
      undergrowth::io::PointCloudData cloud;
      cloud.origin = Eigen::Vector3d(1200.0, 3400.0, 100.0) + shift;
      for (std::size_t i = k; i < points.size(); i += 2) {
        cloud.points.push_back((points[i] - Eigen::Vector3d(1200.0, 3400.0, 100.0)).cast<float>());
      }
      return cloud;
    };
    return run_world(dir, options);
  };
  const cli::PipelineResult a = run_at(Eigen::Vector3d::Zero(), "near");
  const cli::PipelineResult b = run_at(Eigen::Vector3d(500000.0, 5400000.0, 300.0), "utm");
  CHECK(b.ground.geometry.origin.isApprox(a.ground.geometry.origin + Eigen::Vector2d(5e5, 5.4e6)));
  CHECK(b.origin.z() == Approx(a.origin.z() + 300.0).margin(1e-9));
  for (const char* method : {"mean", "median", "minimum", "proposed"}) {
    INFO(method);
    const undergrowth::ErrorMetrics& ma = a.metrics.at(method);
    const undergrowth::ErrorMetrics& mb = b.metrics.at(method);
    CHECK(mb.cells == ma.cells);
    CHECK(mb.rmse == Approx(ma.rmse).margin(1e-5));
    CHECK(mb.mean_error == Approx(ma.mean_error).margin(1e-5));
  }
  CHECK(a.metrics.at("proposed").rmse < 0.025);
}

TEST_CASE("A world-frame survey larger than the estimator's window is an error",
          "[pipeline][world]") {
  const undergrowth::testing::TempDir tmp;
  const fs::path dir = tmp / "huge";
  fs::create_directories(dir / "clouds");
  // 10 km x 10 km at 0.1 m: 1e10 cells, beyond the 4e7 bound.
  write_text(dir / "clouds" / "a.xyz", "0 0 0\n10000 10000 1\n");
  write_text(dir / "dataset.yaml",
             "format: undergrowth-dataset/1\nsensor:\n  type: points\n  frame: world\n");
  CHECK_THROWS_WITH(run_world(dir), Catch::Contains("huge: the survey") &&
                                        Catch::Contains("covers 10000 m x 10000 m") &&
                                        Catch::Contains("more than the estimator's window") &&
                                        Catch::Contains("lower the resolution"));
}

TEST_CASE("Sensor-frame clouds with an origin give the same run as without", "[pipeline][world]") {
  // tiny_stubble's clouds handed in relative to an origin (in the sensor frame), as a LAS reader
  // returns them: the run must add it back before the sensor's pose (ignoring it moves every
  // point by it, 12 m ahead here, and the metrics with them).
  const cli::PipelineResult plain = run_on(kTiny);
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  const Eigen::Vector3d origin(12.0, -3.0, 0.5);
  options.read_cloud = [&](const apps::Dataset& dataset, std::size_t k) {
    undergrowth::io::PointCloudData cloud = dataset.load_cloud(k);
    cloud.origin = origin;
    for (Eigen::Vector3f& p : cloud.points) p = (p.cast<double>() - origin).cast<float>();
    return cloud;
  };
  const cli::PipelineResult shifted = cli::run_pipeline(apps::Dataset::open(kTiny), options);
  CHECK(shifted.points_used == plain.points_used);
  for (const char* method : {"median", "proposed"}) {
    INFO(method);
    const undergrowth::ErrorMetrics& a = plain.metrics.at(method);
    const undergrowth::ErrorMetrics& b = shifted.metrics.at(method);
    CHECK(b.cells == a.cells);
    CHECK(b.rmse == Approx(a.rmse).margin(2e-4));
    CHECK(b.mean_error == Approx(a.mean_error).margin(2e-4));
  }
}

TEST_CASE("A world-frame survey's median height holds over a huge z range", "[pipeline][world]") {
  // 70,000 points 1 cm apart in z (0 to 700 m): more distinct 1 cm bins than the survey's
  // histogram keeps, so it merges them; the median is still 350 m (to 2 cm). They stand beside
  // a one-cell ground truth (which gets 10 points), so the estimator's window stays small.
  const undergrowth::testing::TempDir tmp;
  const fs::path dir = tmp / "tower";
  fs::create_directories(dir / "clouds");
  std::string xyz;
  for (int i = 0; i < 70000; ++i) xyz += "5.05 0.05 " + std::to_string(0.01 * i + 0.005) + "\n";
  for (int i = 0; i < 10; ++i) xyz += "0.05 0.05 350\n";
  write_text(dir / "clouds" / "a.xyz", xyz);
  GridGeometry g;
  g.resolution = 0.1;
  g.cols = g.rows = 1;
  apps::write_raster_tif(dir / "ground_truth.tif", Grid<float>(g, 350.0F));
  write_text(dir / "dataset.yaml",
             "format: undergrowth-dataset/1\nsensor:\n  type: points\n  frame: world\n"
             "ground_truth:\n  file: ground_truth.tif\n  origin: [0, 0]\n  resolution: 0.1\n");
  const cli::PipelineResult r = run_world(dir);
  CHECK(std::abs(r.origin.z() - 350.0) < 0.02);
  CHECK(r.points_used == 10);
  CHECK(r.points_outside_window == 70000);
  CHECK(has_warning(r, "the clouds reach far beyond the ground truth's raster"));
}

TEST_CASE("The track correction moves the map towards the wheels' contacts, not the std",
          "[pipeline][track_correction]") {
  const cli::PipelineResult plain = run_on(kTiny);
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  options.params.track_sigma = 1.0;
  const cli::PipelineResult corrected = cli::run_pipeline(apps::Dataset::open(kTiny), options);
  REQUIRE(plain.ground.data.size() == corrected.ground.data.size());
  std::size_t changed = 0;
  for (std::size_t i = 0; i < plain.ground.data.size(); ++i) {
    // The same cells have a height; the std and the states are the estimator's.
    CHECK(std::isfinite(plain.ground.data[i]) == std::isfinite(corrected.ground.data[i]));
    if (std::isfinite(plain.ground.data[i]) && plain.ground.data[i] != corrected.ground.data[i]) {
      ++changed;
    }
  }
  CHECK(same_values(plain.ground_std, corrected.ground_std));
  CHECK(plain.ground_state.data == corrected.ground_state.data);
  CHECK(changed > 100);
  // The map lies below the truth (tiny_stubble is mapped largely before its own model samples
  // arrive); the contacts, which rest on the soil, pull it up. Measured (gcc 12 Release): ME
  // -14.7 mm, corrected -12.5 mm (4.75 m of two tracks: few contacts, much shrinkage).
  const double me_plain = plain.metrics.at("proposed").mean_error;
  const double me_corrected = corrected.metrics.at("proposed").mean_error;
  INFO("proposed ME " << 1e3 * me_plain << " mm, corrected " << 1e3 * me_corrected << " mm");
  CHECK(me_plain < -0.005);
  CHECK(std::abs(me_corrected) < std::abs(me_plain) - 0.001);
}

TEST_CASE("A world-frame survey has no wheels: the track correction changes nothing",
          "[pipeline][world][track_correction]") {
  const undergrowth::testing::TempDir tmp;
  const undergrowth::testing::WorldSurvey survey;
  const fs::path dir = tmp / "survey";
  survey.write(dir, 1);
  cli::PipelineOptions options;
  options.params.track_sigma = 1.0;
  const cli::PipelineResult with = run_world(dir, options);
  const cli::PipelineResult without = run_world(dir);
  CHECK(same_values(with.ground, without.ground));
}
