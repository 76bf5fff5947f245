// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Test-only helpers for the model-builder and estimator tests, on the synthetic terrain of
/// synthetic_terrain.hpp: vegetation heights drawn from a known distribution (with its exact
/// CDF), vehicle poses that sit on the terrain, and distances between a learned histogram and the
/// known distribution.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "support/synthetic_terrain.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::testing {

/// Base pose at world x, y with heading yaw: origin on the ground, base z along the terrain
/// normal at `pivot` metres ahead of the origin (the middle of the wheelbase), base x along the
/// heading projected onto the tangent plane.
inline Pose3 pose_on(
    const SyntheticTerrain& terrain, double x, double y, double yaw, double pivot = 0.0) {
  const Eigen::Vector2d h(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d g = terrain.gradient(x + pivot * h.x(), y + pivot * h.y());
  const Eigen::Vector3d n = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
  const Eigen::Vector3d heading(h.x(), h.y(), 0.0);
  const Eigen::Vector3d ex = (heading - heading.dot(n) * n).normalized();
  const Eigen::Vector3d ey = n.cross(ex);
  Pose3 T = Pose3::Identity();
  T.linear().col(0) = ex;
  T.linear().col(1) = ey;
  T.linear().col(2) = n;
  T.translation() = Eigen::Vector3d(x, y, terrain.ground(x, y));
  return T;
}

/// Heights of observed points above the true ground: with probability ground_fraction the ground
/// itself seen with Gaussian noise N(0, noise), otherwise a vegetation top at an Exp(canopy_mean)
/// height above it.
struct Vegetation {
  double ground_fraction = 0.4;
  double noise = 0.015;       ///< [m]
  double canopy_mean = 0.12;  ///< [m]

  template <typename Rng>
  double sample(Rng& rng) const {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (u(rng) < ground_fraction) return std::normal_distribution<double>(0.0, noise)(rng);
    return std::exponential_distribution<double>(1.0 / canopy_mean)(rng);
  }
  /// P(dz <= x).
  [[nodiscard]] double cdf(double x) const {
    const double normal = 0.5 * std::erfc(-x / (noise * std::sqrt(2.0)));
    const double canopy = x > 0.0 ? 1.0 - std::exp(-x / canopy_mean) : 0.0;
    return ground_fraction * normal + (1.0 - ground_fraction) * canopy;
  }
};

/// Kolmogorov-Smirnov distance between a histogram (bins of `bin_size` from `min_offset`) and
/// `v` conditioned on the histogram's range, evaluated at the bin edges.
template <typename Counts>
double ks_distance(const Counts& counts, double min_offset, double bin_size, const Vegetation& v) {
  double total = 0.0;
  for (const auto c : counts) total += static_cast<double>(c);
  const double max_offset = min_offset + bin_size * static_cast<double>(counts.size());
  const double f0 = v.cdf(min_offset);
  const double f1 = v.cdf(max_offset);
  double acc = 0.0;
  double worst = 0.0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    acc += static_cast<double>(counts[b]);
    const double edge = min_offset + bin_size * static_cast<double>(b + 1);
    const double expected = (v.cdf(edge) - f0) / (f1 - f0);
    worst = std::max(worst, std::abs(acc / total - expected));
  }
  return worst;
}

/// Total variation distance between the normalised histogram and `v`'s bin probabilities.
template <typename Counts>
double tv_distance(const Counts& counts, double min_offset, double bin_size, const Vegetation& v) {
  double total = 0.0;
  for (const auto c : counts) total += static_cast<double>(c);
  const double max_offset = min_offset + bin_size * static_cast<double>(counts.size());
  const double norm = v.cdf(max_offset) - v.cdf(min_offset);
  double sum = 0.0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    const double lo = min_offset + bin_size * static_cast<double>(b);
    const double p = (v.cdf(lo + bin_size) - v.cdf(lo)) / norm;
    sum += std::abs(static_cast<double>(counts[b]) / total - p);
  }
  return 0.5 * sum;
}

/// Points seen from base pose `T_world_base`: `count` points uniform over the base-frame
/// rectangle [x0, x1] x [y0, y1] (projected vertically onto the terrain), each at a height above
/// the true ground drawn from `vegetation_at(world_x)` (a const Vegetation&). World frame.
template <typename VegetationAt, typename Rng>
std::vector<Eigen::Vector3d> observe_field(const SyntheticTerrain& terrain,
                                           const VegetationAt& vegetation_at,
                                           const Pose3& T_world_base,
                                           std::size_t count,
                                           double x0,
                                           double x1,
                                           double y0,
                                           double y1,
                                           Rng& rng) {
  std::uniform_real_distribution<double> ux(x0, x1);
  std::uniform_real_distribution<double> uy(y0, y1);
  std::vector<Eigen::Vector3d> points;
  points.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d b(ux(rng), uy(rng), 0.0);
    const Eigen::Vector3d w = T_world_base * b;
    const Vegetation& v = vegetation_at(w.x());
    points.emplace_back(w.x(), w.y(), terrain.ground(w.x(), w.y()) + v.sample(rng));
  }
  return points;
}

/// observe_field() with the same vegetation everywhere.
template <typename Rng>
std::vector<Eigen::Vector3d> observe(const SyntheticTerrain& terrain,
                                     const Vegetation& vegetation,
                                     const Pose3& T_world_base,
                                     std::size_t count,
                                     double x0,
                                     double x1,
                                     double y0,
                                     double y1,
                                     Rng& rng) {
  return observe_field(
      terrain, [&](double) -> const Vegetation& { return vegetation; }, T_world_base, count, x0, x1,
      y0, y1, rng);
}

}  // namespace undergrowth::testing
