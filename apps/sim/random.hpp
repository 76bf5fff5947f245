// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The simulator's distributions, on the core's counter-based random layer
/// (undergrowth/detail/random.hpp: mix64, hash_key, unit_interval, CounterRng). Every random
/// quantity is a pure function of (seed, a few integer coordinates): a stalk of tile (i, j), the
/// noise of pixel k of frame n (keys from detail::hash_key). This makes the field independent of
/// its extent and of the order in which things are built, and makes frames independent of thread
/// scheduling. The distributions are implemented here on raw 64-bit output (not <random>'s, which
/// differ between standard libraries), so a seed gives the same field with any standard library;
/// only libm rounding of log/cos can differ.

#include <cmath>
#include <cstdint>

#include "undergrowth/detail/random.hpp"

namespace undergrowth::sim {

using undergrowth::detail::hash_key;
using undergrowth::detail::mix64;
using undergrowth::detail::unit_interval;

/// x such that P(N(0, 1) > x) = p, by bisection to double precision (called a few times per
/// field, not per ray).
inline double upper_normal_quantile(double p) {
  double lo = -10.0;
  double hi = 10.0;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

/// Random draws for the simulator from one counter stream (detail::CounterRng) keyed by a hash
/// key: draw i of the 64-bit words is mix64(key + (i + 1) * kGoldenGamma). Not a std engine on
/// purpose: see the file comment. Copyable; each copy continues independently.
class Stream {
 public:
  explicit Stream(std::uint64_t key) noexcept : rng_(key + undergrowth::detail::kGoldenGamma) {}

  std::uint64_t next() noexcept { return rng_.next(); }
  /// Uniform in [0, 1).
  double uniform() noexcept { return unit_interval(next()); }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  /// True with probability p.
  bool bernoulli(double p) noexcept { return uniform() < p; }
  /// Standard normal by Box-Muller; the pair's second value is kept for the next call.
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 6.283185307179586 * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }
  double normal(double mean, double sigma) noexcept { return mean + sigma * normal(); }
  /// Poisson(lambda): Knuth's product method below 30, rounded normal approximation above.
  int poisson(double lambda) noexcept {
    if (!(lambda > 0.0)) return 0;
    if (lambda < 30.0) {
      const double limit = std::exp(-lambda);
      int k = 0;
      double p = uniform();
      while (p > limit) {
        ++k;
        p *= uniform();
      }
      return k;
    }
    const double v = std::floor(lambda + std::sqrt(lambda) * normal() + 0.5);
    return v < 0.0 ? 0 : static_cast<int>(v);
  }

 private:
  undergrowth::detail::CounterRng rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// Smooth 2-D value noise: uniform lattice values in [-1, 1] at spacing `spacing`, blended with
/// the quintic fade 6t^5 - 15t^4 + 10t^3 (C2). Zero mean; correlation length ~ spacing. The
/// standard deviation of the blended field is kValueNoiseStd times that of the lattice values
/// (1/sqrt(3)), averaged over positions.
class ValueNoise {
 public:
  /// Variance ratio var(blended)/var(lattice), averaged over positions: per axis it is the
  /// integral over [0, 1] of (1-s)^2 + s^2 dt with s the quintic fade, exactly 181/231; the 2-D
  /// weights are products, so the 2-D ratio is the square.
  static constexpr double kBlendVarianceRatio2d = (181.0 / 231.0) * (181.0 / 231.0);

  ValueNoise(std::uint64_t seed, double spacing) noexcept
      : seed_(mix64(seed)), inv_spacing_(1.0 / spacing) {}

  /// Field value at world (x, y); in [-1, 1]; std over the plane = sqrt(kBlendVarianceRatio2d/3).
  [[nodiscard]] double operator()(double x, double y) const noexcept {
    const double u = x * inv_spacing_;
    const double v = y * inv_spacing_;
    const double fu = std::floor(u);
    const double fv = std::floor(v);
    const auto i = static_cast<std::int64_t>(fu);
    const auto j = static_cast<std::int64_t>(fv);
    const double su = fade(u - fu);
    const double sv = fade(v - fv);
    const double v00 = lattice(i, j);
    const double v10 = lattice(i + 1, j);
    const double v01 = lattice(i, j + 1);
    const double v11 = lattice(i + 1, j + 1);
    return (1.0 - sv) * ((1.0 - su) * v00 + su * v10) + sv * ((1.0 - su) * v01 + su * v11);
  }

  /// Standard deviation of operator() over the plane.
  [[nodiscard]] static double standard_deviation() noexcept {
    return std::sqrt(kBlendVarianceRatio2d / 3.0);
  }

 private:
  static double fade(double t) noexcept { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
  [[nodiscard]] double lattice(std::int64_t i, std::int64_t j) const noexcept {
    return 2.0 * unit_interval(mix64(seed_ + static_cast<std::uint64_t>(i) * 0xd1b54a32d192ed03ULL +
                                     static_cast<std::uint64_t>(j) * 0x9e3779b97f4a7c15ULL)) -
           1.0;
  }

  std::uint64_t seed_;
  double inv_spacing_;
};

/// Smooth 1-D value noise (same construction as ValueNoise), in [-1, 1].
class ValueNoise1d {
 public:
  static constexpr std::uint64_t kMul = 0xd1b54a32d192ed03ULL;
  ValueNoise1d(std::uint64_t seed, double spacing) noexcept
      : seed_(mix64(seed)), inv_spacing_(1.0 / spacing) {}
  [[nodiscard]] double operator()(double s) const noexcept {
    const double u = s * inv_spacing_;
    const double fu = std::floor(u);
    const auto i = static_cast<std::int64_t>(fu);
    const double t = u - fu;
    const double w = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    const double a = 2.0 * unit_interval(mix64(seed_ + static_cast<std::uint64_t>(i) * kMul)) - 1.0;
    const double b =
        2.0 * unit_interval(mix64(seed_ + static_cast<std::uint64_t>(i + 1) * kMul)) - 1.0;
    return (1.0 - w) * a + w * b;
  }

 private:
  std::uint64_t seed_;
  double inv_spacing_;
};

}  // namespace undergrowth::sim
