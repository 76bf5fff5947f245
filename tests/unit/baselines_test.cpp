// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/baselines.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "undergrowth/traits/eigen.hpp"

using undergrowth::BaselineAccumulator;
using undergrowth::GridGeometry;

namespace {
GridGeometry small_grid() {
  GridGeometry g;
  g.origin = undergrowth::Position2(-1.0, 2.0);
  g.resolution = 0.25;
  g.cols = 6;
  g.rows = 5;
  return g;
}
}  // namespace

TEST_CASE("Baselines equal a brute-force mean, median and minimum per cell", "[baselines]") {
  const GridGeometry g = small_grid();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(-1.2, 0.7);  // some points fall outside the grid
  std::uniform_real_distribution<double> y(1.9, 3.4);
  std::normal_distribution<double> z(0.3, 0.2);
  std::vector<Eigen::Vector3d> points(3000);
  for (auto& p : points) p = Eigen::Vector3d(x(rng), y(rng), z(rng));
  points[5].z() = std::numeric_limits<double>::quiet_NaN();  // dropped

  BaselineAccumulator acc(g);
  const std::size_t added = acc.insert(points);
  const undergrowth::BaselineMaps maps = acc.maps();

  std::size_t expected_added = 0;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      std::vector<double> zs;
      for (const auto& p : points) {
        const auto cell = g.cell_of(p.head<2>());
        if (p.allFinite() && cell && *cell == undergrowth::CellIndex{c, r}) zs.push_back(p.z());
      }
      expected_added += zs.size();
      INFO("cell row " << r << " col " << c << " with " << zs.size() << " points");
      CHECK(maps.count(r, c) == Approx(static_cast<double>(zs.size())));
      if (zs.empty()) {
        CHECK(std::isnan(maps.mean(r, c)));
        CHECK(std::isnan(maps.median(r, c)));
        CHECK(std::isnan(maps.minimum(r, c)));
        continue;
      }
      std::sort(zs.begin(), zs.end());
      double sum = 0.0;
      for (const double v : zs) sum += v;
      const std::size_t n = zs.size();
      const double median = n % 2 == 1 ? zs[n / 2] : 0.5 * (zs[n / 2 - 1] + zs[n / 2]);
      CHECK(maps.mean(r, c) == Approx(sum / static_cast<double>(n)).margin(1e-5));
      CHECK(maps.median(r, c) == Approx(median).margin(1e-6));
      CHECK(maps.minimum(r, c) == Approx(zs.front()).margin(1e-6));
    }
  }
  CHECK(added == expected_added);
  CHECK(added < points.size());
}

TEST_CASE("The median of an even count averages the two middle values", "[baselines]") {
  GridGeometry g;
  g.resolution = 1.0;
  g.cols = 1;
  g.rows = 1;
  BaselineAccumulator acc(g);
  acc.insert(std::vector<Eigen::Vector3f>{
      {0.5F, 0.5F, 4.F}, {0.5F, 0.5F, 1.F}, {0.5F, 0.5F, 2.F}, {0.5F, 0.5F, 10.F}});
  const auto maps = acc.maps();
  CHECK(maps.median(0, 0) == Approx(3.0));
  CHECK(maps.mean(0, 0) == Approx(4.25));
  CHECK(maps.minimum(0, 0) == Approx(1.0));
}
