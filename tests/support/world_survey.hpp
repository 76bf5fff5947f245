// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A small world-frame survey dataset (test helper): a tilted plane sampled by points with
/// Gaussian height noise, split into `parts` .xyz files (sensor.frame world, no poses.txt), and
/// the plane as ground_truth.tif. Deterministic for a given seed.

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dataset/dataset.hpp"
#include "dataset/raster.hpp"
#include "undergrowth/grid/grid.hpp"

namespace undergrowth::testing {

struct WorldSurvey {
  Eigen::Vector2d origin{1200.0, 3400.0};  ///< World x, y of the survey's (and truth's) corner.
  double resolution = 0.1;                 ///< Truth cell size [m].
  int cols = 120;                          ///< Truth cells along x (12 m).
  int rows = 100;                          ///< Truth cells along y (10 m).
  double points_per_cell = 5.0;            ///< Mean point density.
  double noise = 0.01;                     ///< Std of the points' height about the plane [m].
  double base_height = 100.0;              ///< Plane height at `origin` [m].
  Eigen::Vector2d slope{0.05, 0.02};       ///< dz/dx, dz/dy.
  std::uint32_t seed = 7;

  /// The plane's height at world x, y [m].
  [[nodiscard]] double height(double x, double y) const {
    return base_height + slope.x() * (x - origin.x()) + slope.y() * (y - origin.y());
  }

  /// The points, world frame, in generation order (x, y uniform over the truth raster).
  [[nodiscard]] std::vector<Eigen::Vector3d> points() const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(0.0, cols * resolution);
    std::uniform_real_distribution<double> uy(0.0, rows * resolution);
    std::normal_distribution<double> dz(0.0, noise);
    const auto n = static_cast<std::size_t>(points_per_cell * cols * rows);
    std::vector<Eigen::Vector3d> out;
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double x = origin.x() + ux(rng);
      const double y = origin.y() + uy(rng);
      out.emplace_back(x, y, height(x, y) + dz(rng));
    }
    return out;
  }

  /// The plane at the truth cells' centres.
  [[nodiscard]] Grid<float> truth() const {
    GridGeometry g;
    g.origin = origin;
    g.resolution = resolution;
    g.cols = cols;
    g.rows = rows;
    Grid<float> t(g, 0.0F);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const Eigen::Vector2d p = g.cell_center({c, r});
        t(r, c) = static_cast<float>(height(p.x(), p.y()));
      }
    }
    return t;
  }

  /// Writes the dataset folder `dir` (absent or empty): dataset.yaml, clouds/part_<i>.xyz with
  /// point i going to part i % parts, and (with_truth) ground_truth.tif.
  void write(const std::filesystem::path& dir, int parts, bool with_truth = true) const {
    if (parts < 1) throw std::invalid_argument("WorldSurvey::write: parts must be >= 1");
    std::filesystem::create_directories(dir / "clouds");
    const std::vector<Eigen::Vector3d> pts = points();
    for (int part = 0; part < parts; ++part) {
      const std::filesystem::path file = dir / "clouds" / ("part_" + std::to_string(part) + ".xyz");
      std::FILE* out = std::fopen(file.string().c_str(), "wb");
      if (out == nullptr) throw std::runtime_error(file.string() + ": cannot write");
      for (std::size_t i = static_cast<std::size_t>(part); i < pts.size();
           i += static_cast<std::size_t>(parts)) {
        std::fprintf(out, "%.4f %.4f %.4f\n", pts[i].x(), pts[i].y(), pts[i].z());
      }
      if (std::fclose(out) != 0) throw std::runtime_error(file.string() + ": cannot write");
    }
    apps::DatasetDescription d;
    d.sensor.frame = apps::kWorldFrame;
    if (with_truth) {
      apps::write_raster_tif(dir / "ground_truth.tif", truth());
      apps::GroundTruthDescription gt;
      gt.origin = origin;
      gt.resolution = resolution;
      d.ground_truth = gt;
    }
    apps::write_dataset_yaml(dir / "dataset.yaml", d);
  }
};

}  // namespace undergrowth::testing
