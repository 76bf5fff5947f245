// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A small synthetic field for sampler tests and benchmarks: a smooth ground (plane + slope +
/// a gentle wave) observed through "canopy noise" whose distribution is known exactly, so the
/// height model can be that distribution and the estimate's error is measurable.
///
/// Offsets above the ground dz = z_point - ground(x, y) [m] are drawn from the mixture
///   ground_fraction      N(0, noise_sigma)                          visible ground
///   canopy_fraction      Exp(mean canopy_mean) + N(0, noise_sigma)  vegetation
///   the rest             U(outlier_low, outlier_high)               matching errors
/// Random numbers come from std::mt19937_64 (specified bit for bit) with our own conversions to
/// uniform and normal variates, so scenes do not depend on the standard library's distributions.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::bench {

struct SyntheticTerrainParams {
  double z0 = 0.3;                ///< Ground height at the origin [m].
  double slope_x = 0.04;          ///< dz/dx [-].
  double slope_y = -0.02;         ///< dz/dy [-].
  double wave_amplitude = 0.05;   ///< [m]
  double wave_length = 4.0;       ///< [m]
  double ground_fraction = 0.35;  ///< Share of points on the visible ground.
  double canopy_fraction = 0.6;   ///< Share of points on vegetation.
  double noise_sigma = 0.015;     ///< Stereo noise [m].
  double canopy_mean = 0.12;      ///< Mean vegetation height above ground [m].
  double outlier_low = -0.3;      ///< Outlier range relative to the ground [m].
  double outlier_high = 0.6;
};

/// A level ground at z = 0 (no slope, no wave), with the default canopy noise.
inline SyntheticTerrainParams flat_ground() {
  SyntheticTerrainParams p;
  p.z0 = 0.0;
  p.slope_x = 0.0;
  p.slope_y = 0.0;
  p.wave_amplitude = 0.0;
  return p;
}

class SyntheticTerrain {
 public:
  explicit SyntheticTerrain(const SyntheticTerrainParams& p = {}) : p_(p) {}

  [[nodiscard]] const SyntheticTerrainParams& params() const { return p_; }

  /// True ground height at world (x, y) [m].
  [[nodiscard]] double ground(double x, double y) const {
    constexpr double kTwoPi = 6.283185307179586;
    return p_.z0 + p_.slope_x * x + p_.slope_y * y +
           p_.wave_amplitude * std::sin(kTwoPi * x / p_.wave_length) *
               std::cos(kTwoPi * y / p_.wave_length);
  }

  /// Gradient (dz/dx, dz/dy) of ground() at world (x, y).
  [[nodiscard]] Eigen::Vector2d gradient(double x, double y) const {
    constexpr double kTwoPi = 6.283185307179586;
    const double k = kTwoPi / p_.wave_length;
    const double a = p_.wave_amplitude * k;
    return {p_.slope_x + a * std::cos(k * x) * std::cos(k * y),
            p_.slope_y - a * std::sin(k * x) * std::sin(k * y)};
  }

  /// Ground truth at the cell centres of `g`.
  [[nodiscard]] Grid<float> truth(const GridGeometry& g) const {
    Grid<float> out(g, 0.0F);
    for (int r = 0; r < g.rows; ++r) {
      for (int c = 0; c < g.cols; ++c) {
        const Position2 p = g.cell_center({c, r});
        out(r, c) = static_cast<float>(ground(p.x(), p.y()));
      }
    }
    return out;
  }

  /// One offset dz [m] from the known distribution.
  double draw_offset(std::mt19937_64& rng) const {
    const double u = uniform(rng);
    if (u < p_.ground_fraction) return p_.noise_sigma * normal(rng);
    if (u < p_.ground_fraction + p_.canopy_fraction) {
      return -p_.canopy_mean * std::log(1.0 - uniform(rng)) + p_.noise_sigma * normal(rng);
    }
    return p_.outlier_low + (p_.outlier_high - p_.outlier_low) * uniform(rng);
  }

  /// A height model trained on `samples` offsets (no prior).
  [[nodiscard]] HeightModel<double> model(std::size_t samples,
                                          std::mt19937_64& rng,
                                          HeightModelParams mp = {}) const {
    mp.prior_strength = 0.0;
    HeightModel<double> m(mp);
    std::vector<double> dz(samples);
    for (double& d : dz) d = draw_offset(rng);
    m.add_samples(dz, std::vector<double>(samples, 1.0));  // one table rebuild, same counts
    return m;
  }

  /// `n` world-frame points uniformly over the area of `g`, at ground + drawn offset.
  [[nodiscard]] std::vector<Eigen::Vector3d> frame(const GridGeometry& g,
                                                   std::size_t n,
                                                   std::mt19937_64& rng) const {
    std::vector<Eigen::Vector3d> pts(n);
    const double w = g.resolution * g.cols;
    const double h = g.resolution * g.rows;
    for (Eigen::Vector3d& p : pts) {
      const double x = g.origin.x() + w * uniform(rng);
      const double y = g.origin.y() + h * uniform(rng);
      p = Eigen::Vector3d(x, y, ground(x, y) + draw_offset(rng));
    }
    return pts;
  }

  /// Uniform in [0, 1) from 53 random bits.
  static double uniform(std::mt19937_64& rng) {
    return static_cast<double>(rng() >> 11U) * 0x1.0p-53;
  }
  /// Standard normal (Box-Muller on our uniforms).
  static double normal(std::mt19937_64& rng) {
    constexpr double kTwoPi = 6.283185307179586;
    const double u1 = 1.0 - uniform(rng);
    const double u2 = uniform(rng);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }

 private:
  SyntheticTerrainParams p_;
};

}  // namespace undergrowth::bench
