// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/wheel_track_correction.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

using undergrowth::apply_wheel_track_correction;
using undergrowth::Grid;
using undergrowth::GridGeometry;
using undergrowth::TrackCorrectionParams;
using undergrowth::wheel_track_correction;

namespace {

GridGeometry field(int cols, int rows) {
  GridGeometry g;
  g.origin = {-1.0, 2.0};
  g.resolution = 0.1;
  g.cols = cols;
  g.rows = rows;
  return g;
}

double cell_x(const GridGeometry& g, int c) {
  return g.origin.x() + (c + 0.5) * g.resolution;
}
double cell_y(const GridGeometry& g, int r) {
  return g.origin.y() + (r + 0.5) * g.resolution;
}

/// Contacts along rows of the field (a track every `spacing` m across, a contact every 5 cm
/// along), at height truth(x, y) + N(0, noise).
template <typename Truth>
std::vector<Eigen::Vector3d> tracks(
    const GridGeometry& g, double spacing, double noise, Truth truth, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<Eigen::Vector3d> out;
  const double x1 = g.origin.x() + g.cols * g.resolution;
  const double y1 = g.origin.y() + g.rows * g.resolution;
  for (double y = g.origin.y() + 0.25; y < y1; y += spacing) {
    for (double x = g.origin.x() + 0.01; x < x1; x += 0.05) {
      out.emplace_back(x, y, truth(x, y) + (noise > 0.0 ? n(rng) : 0.0));
    }
  }
  return out;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

TEST_CASE("The track correction equals the kernel regression it is defined as (brute force)",
          "[track_correction]") {
  const GridGeometry g = field(37, 29);
  Grid<float> height(g, 0.0F);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (float& h : height.data) h = static_cast<float>(u(rng));
  height(3, 4) = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3d> contacts;
  std::uniform_real_distribution<double> ux(g.origin.x() - 0.3, g.origin.x() + 3.9);
  std::uniform_real_distribution<double> uy(g.origin.y() - 0.3, g.origin.y() + 3.1);
  for (int i = 0; i < 60; ++i) contacts.emplace_back(ux(rng), uy(rng), u(rng));
  contacts.emplace_back(std::numeric_limits<double>::quiet_NaN(), 2.5, 0.0);  // ignored
  const TrackCorrectionParams params{0.35, 3.0};
  const Grid<float> corr = wheel_track_correction(height, contacts, params);

  // Each contact's error at its cell centre; the sums over the square of +-ceil(3 sigma) cells.
  const double s = params.sigma / g.resolution;
  const int radius = static_cast<int>(std::ceil(3.0 * s));
  struct Check {
    int r, c;
    double e;
  };
  std::vector<Check> checks;
  for (const Eigen::Vector3d& p : contacts) {
    if (!p.allFinite()) continue;
    const auto cell = g.cell_of({p.x(), p.y()});
    if (!cell || !std::isfinite(height(cell->row, cell->col))) continue;
    checks.push_back({cell->row, cell->col, height(cell->row, cell->col) - p.z()});
  }
  REQUIRE(checks.size() > 30);
  int compared = 0;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      double num = 0.0;
      double den = 0.0;
      for (const Check& k : checks) {
        const int dr = k.r - r;
        const int dc = k.c - c;
        if (std::abs(dr) > radius || std::abs(dc) > radius) continue;
        const double w = std::exp(-0.5 * (dr * dr + dc * dc) / (s * s));
        num += w * k.e;
        den += w;
      }
      if (!std::isfinite(height(r, c)) || den == 0.0) {
        CHECK(std::isnan(corr(r, c)));
        continue;
      }
      CHECK(corr(r, c) == Approx(num / (den + params.shrinkage)).margin(1e-6));
      ++compared;
    }
  }
  CHECK(compared > 500);
}

TEST_CASE("The wheels' tracks take most of a smooth bias out of a map", "[track_correction]") {
  // A map off the truth by a canopy-like bias that varies over many metres (a sigma of 1 m keeps
  // 93 % of a 16 m wave); tracks every 1.2 m whose
  // contacts miss the truth by 23 mm (the contact plane's own error on the simulated fields).
  const GridGeometry g = field(100, 100);
  const auto truth = [](double x, double y) {
    return 0.05 * std::sin(0.7 * x) + 0.02 * y;
  };
  const auto bias = [](double x, double y) {
    return 0.04 +
           0.05 * std::sin(2.0 * 3.14159265 * x / 16.0) * std::cos(2.0 * 3.14159265 * y / 18.0);
  };
  Grid<float> height(g, 0.0F);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      height(r, c) =
          static_cast<float>(truth(cell_x(g, c), cell_y(g, r)) + bias(cell_x(g, c), cell_y(g, r)));
    }
  }
  const std::vector<Eigen::Vector3d> contacts = tracks(g, 1.2, 0.023, truth, 11);
  Grid<float> corrected = height;
  apply_wheel_track_correction(corrected, contacts, TrackCorrectionParams{});
  std::vector<double> before;
  std::vector<double> after;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const double t = truth(cell_x(g, c), cell_y(g, r));
      before.push_back(height(r, c) - t);
      after.push_back(corrected(r, c) - t);
    }
  }
  INFO("RMSE before " << rms(before) << " m, after " << rms(after) << " m");
  CHECK(rms(before) > 0.03);
  CHECK(rms(after) < 0.35 * rms(before));
}

TEST_CASE("Noisy contacts on a right map move it little", "[track_correction]") {
  const GridGeometry g = field(80, 80);
  const auto truth = [](double x, double y) {
    return 0.1 * std::cos(0.5 * x + 0.3 * y);
  };
  Grid<float> height(g, 0.0F);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c)
      height(r, c) = static_cast<float>(truth(cell_x(g, c), cell_y(g, r)));
  }
  const Grid<float> corr =
      wheel_track_correction(height, tracks(g, 1.2, 0.023, truth, 5), TrackCorrectionParams{});
  std::vector<double> v;
  for (const float x : corr.data) {
    if (std::isfinite(x)) v.push_back(x);
  }
  REQUIRE(v.size() > 6000);
  INFO("RMS correction " << rms(v) << " m");
  CHECK(rms(v) < 0.004);  // against 23 mm per contact
}

TEST_CASE("Without contacts, or where the map has no height, nothing is corrected",
          "[track_correction]") {
  const GridGeometry g = field(20, 10);
  Grid<float> height(g, 0.25F);
  height(2, 3) = std::numeric_limits<float>::quiet_NaN();
  Grid<float> same = height;
  apply_wheel_track_correction(same, {}, TrackCorrectionParams{});
  for (std::size_t i = 0; i < same.data.size(); ++i) {
    if (std::isnan(height.data[i])) {
      CHECK(std::isnan(same.data[i]));
    } else {
      CHECK(same.data[i] == height.data[i]);
    }
  }
  // A contact on the cell without a height, one outside the raster: ignored.
  const std::vector<Eigen::Vector3d> contacts = {{cell_x(g, 3), cell_y(g, 2), 0.0},
                                                 {50.0, 50.0, 0.0}};
  const Grid<float> corr = wheel_track_correction(height, contacts, TrackCorrectionParams{});
  for (const float x : corr.data) CHECK(std::isnan(x));
}

TEST_CASE("The track correction rejects invalid parameters", "[track_correction]") {
  const GridGeometry g = field(4, 4);
  const Grid<float> height(g, 0.0F);
  CHECK_THROWS_AS(wheel_track_correction(height, {}, TrackCorrectionParams{0.0, 20.0}),
                  std::invalid_argument);
  CHECK_THROWS_AS(wheel_track_correction(height, {}, TrackCorrectionParams{1.0, -1.0}),
                  std::invalid_argument);
  CHECK_THROWS_AS(wheel_track_correction(height, {}, TrackCorrectionParams{std::nan(""), 20.0}),
                  std::invalid_argument);
}
