// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The one counter-based random layer of the project: the SplitMix64 mixer, key derivation,
/// counter streams and portable distributions. The sampler and the simulator (apps/sim/random.hpp
/// builds its distributions on CounterRng) both draw through it.
///
/// Every draw is a pure function of (seed, global cell column, row, sweep index, draw index), so
/// results do not depend on the thread count or on the order in which cells are visited. The
/// uniform and normal generators use only IEEE-754 +, -, *, / and sqrt (correctly rounded) and
/// std::frexp (exact), so they give the same bits on every conforming platform, unlike the
/// standard library's distributions (whose algorithms are unspecified) and std::log.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace undergrowth::detail {

/// The golden-ratio increment of SplitMix64: 2^64 / phi, odd.
inline constexpr std::uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ULL;

/// SplitMix64 (Steele, Lea, Flood 2014): the output for state z - kGoldenGamma, i.e. z advanced
/// by the golden gamma, then the bijective finaliser.
inline constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z += kGoldenGamma;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

/// Hash of a key and up to three signed integer coordinates (two mix64 rounds; the coordinates
/// enter through odd multipliers, so distinct small tuples do not collide). The simulator keys
/// everything it draws by it: a stalk of tile (i, j), the noise of pixel k of frame n.
inline constexpr std::uint64_t hash_key(std::uint64_t seed,
                                        std::int64_t a,
                                        std::int64_t b = 0,
                                        std::int64_t c = 0) noexcept {
  const std::uint64_t h = mix64(seed + static_cast<std::uint64_t>(a) * 0xD1B54A32D192ED03ULL);
  return mix64(h ^ (static_cast<std::uint64_t>(b) * kGoldenGamma +
                    static_cast<std::uint64_t>(c) * 0xC2B2AE3D27D4EB4FULL));
}

/// Uniform double in [0, 1) from the top 53 bits of `bits`.
inline constexpr double unit_interval(std::uint64_t bits) noexcept {
  return static_cast<double>(bits >> 11U) * 0x1.0p-53;
}

/// Key of a seed (precomputed once; row_key() and cell_key() derive the per-cell streams).
inline constexpr std::uint64_t seed_key(std::uint64_t seed) noexcept {
  return mix64(seed ^ 0x5DEECE66DULL);
}

/// Key shared by the cells of one lattice row in one sweep, from seed_key(seed).
inline constexpr std::uint64_t row_key(std::uint64_t key,
                                       std::int64_t row,
                                       std::uint64_t sweep) noexcept {
  return mix64(mix64(key ^ (static_cast<std::uint64_t>(row) * 0xD1B54A32D192ED03ULL)) ^
               (sweep * 0x8CB92BA72F3D8DD7ULL));
}

/// Key of the stream of one cell in one sweep, from row_key(): a bijection of the column for a
/// given row key, so the streams of a row are distinct.
inline constexpr std::uint64_t cell_key(std::uint64_t row_key, std::int64_t col) noexcept {
  return mix64(row_key ^ (static_cast<std::uint64_t>(col) * 0x9E6C63D0676A9A99ULL));
}

/// Natural logarithm from basic arithmetic only (portable bit-for-bit); relative error below
/// 1e-15 for finite x > 0. Returns -infinity for 0 and NaN for negative or NaN input.
inline double portable_log(double x) noexcept {
  static_assert(std::numeric_limits<double>::is_iec559, "IEEE-754 binary64 required");
  if (!(x > 0.0)) return x == 0.0 ? -std::numeric_limits<double>::infinity() : NAN;
  if (x == std::numeric_limits<double>::infinity()) return x;
  int e = 0;
  if (x < std::numeric_limits<double>::min()) {  // subnormal: scale into the normal range
    x *= 0x1.0p54;
    e = -54;
  }
  // x = m * 2^e with m in [sqrt(1/2), sqrt(2)), read from the bits (exact).
  std::uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  e += static_cast<int>((bits >> 52U) & 0x7FFU) - 1023;
  bits = (bits & 0x000FFFFFFFFFFFFFULL) | 0x3FF0000000000000ULL;  // m in [1, 2)
  double m = 0.0;
  std::memcpy(&m, &bits, sizeof m);
  if (m >= 1.41421356237309504880) {
    m *= 0.5;
    ++e;
  }
  // log(m) = 2 atanh(z), z = (m - 1) / (m + 1), |z| <= 0.1716: 2 (z + z^3/3 + ... + z^23/23).
  const double z = (m - 1.0) / (m + 1.0);
  const double z2 = z * z;
  double p = 1.0 / 23.0;  // Horner, written out (the compiler does not unroll at -O2)
  p = p * z2 + 1.0 / 21.0;
  p = p * z2 + 1.0 / 19.0;
  p = p * z2 + 1.0 / 17.0;
  p = p * z2 + 1.0 / 15.0;
  p = p * z2 + 1.0 / 13.0;
  p = p * z2 + 1.0 / 11.0;
  p = p * z2 + 1.0 / 9.0;
  p = p * z2 + 1.0 / 7.0;
  p = p * z2 + 1.0 / 5.0;
  p = p * z2 + 1.0 / 3.0;
  p = p * z2 + 1.0;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // high bits of ln 2 (exact * e)
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * kLn2Hi + (2.0 * z * p + de * kLn2Lo);
}

/// e^x from basic arithmetic and std::ldexp (exact scaling) only: portable bit-for-bit,
/// relative error below 1e-15. 0 below -745, +infinity above 709.8, NaN for NaN.
inline double portable_exp(double x) noexcept {
  if (x != x) return x;
  if (x < -745.2) return 0.0;
  if (x > 709.78) return std::numeric_limits<double>::infinity();
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  // k = nearest integer to x / ln 2 (|x / ln 2| < 1100: the int conversion is exact).
  const double t = x * kInvLn2;
  auto k = static_cast<int>(t);
  if (t - static_cast<double>(k) > 0.5) ++k;
  if (t - static_cast<double>(k) < -0.5) --k;
  const double kd = static_cast<double>(k);
  const double r = (x - kd * kLn2Hi) - kd * kLn2Lo;  // |r| <= 0.35
  double p = 1.0 / 6227020800.0;                     // Taylor to r^13 / 13!, Horner
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  return std::ldexp(p, k);
}

/// One counter-based stream (SplitMix64 from `key`): draw i = 0, 1, ... is
/// mix64(key + i * kGoldenGamma).
class CounterRng {
 public:
  explicit constexpr CounterRng(std::uint64_t key) noexcept : state_(key) {}

  /// Next 64 random bits.
  constexpr std::uint64_t next() noexcept {
    const std::uint64_t z = state_;
    state_ += kGoldenGamma;
    return mix64(z);
  }
  /// Uniform in the open interval (0, 1), 53-bit resolution.
  double uniform_open() noexcept { return (static_cast<double>(next() >> 11U) + 0.5) * 0x1.0p-53; }

 private:
  std::uint64_t state_;
};

/// Standard normal variates by the ziggurat method (Marsaglia and Tsang 2000), 128 layers, on
/// 64-bit draws: layer from the low 7 bits, position from the high 56 (independent bits). About
/// 98.8 % of draws cost one random word, a multiply and a compare. The tables are computed with
/// portable_exp/log, so the variates are the same on every platform. Immutable after
/// construction: one instance may serve several threads.
class NormalZiggurat {
 public:
  NormalZiggurat() {
    constexpr double kR = 3.442619855899;       // start of the tail
    constexpr double kV = 9.91256303526217e-3;  // area of each layer
    const auto f = [](double x) {
      return portable_exp(-0.5 * x * x);
    };
    x_[0] = kV / f(kR);
    x_[1] = kR;
    for (int i = 1; i < kLayers - 1; ++i) {
      x_[i + 1] = std::sqrt(-2.0 * portable_log(kV / x_[i] + f(x_[i])));
    }
    x_[kLayers] = 0.0;
    for (int i = 0; i <= kLayers; ++i) f_[i] = f(x_[i]);
    for (int i = 0; i < kLayers; ++i) {
      k_[i] = static_cast<std::int64_t>((x_[i + 1] / x_[i]) * 0x1.0p55);
      w_[i] = x_[i] * 0x1.0p-55;
    }
  }

  /// One N(0, 1) variate from `rng`.
  double operator()(CounterRng& rng) const noexcept {
    for (;;) {
      const std::uint64_t u = rng.next();
      const auto i = static_cast<int>(u & 0x7FU);
      const std::int64_t j = static_cast<std::int64_t>(u) >> 8;  // in [-2^55, 2^55)
      const double x = static_cast<double>(j) * w_[i];
      if ((j < 0 ? -j : j) < k_[i]) return x;  // inside the layer's rectangle core
      if (i == 0) {                            // the tail beyond kR (Marsaglia 1964)
        constexpr double kR = 3.442619855899;
        double a = 0.0;
        double b = 0.0;
        do {
          a = -portable_log(rng.uniform_open()) / kR;
          b = -portable_log(rng.uniform_open());
        } while (b + b < a * a);
        return j < 0 ? -(kR + a) : kR + a;
      }
      // The wedge between f(x_i) and f(x_{i+1}).
      const double y = f_[i] + rng.uniform_open() * (f_[i + 1] - f_[i]);
      if (y < portable_exp(-0.5 * x * x)) return x;
    }
  }

 private:
  static constexpr int kLayers = 128;
  double x_[kLayers + 1] = {};
  double f_[kLayers + 1] = {};
  double w_[kLayers] = {};
  std::int64_t k_[kLayers] = {};
};

/// Standard exponential variates Exp(1) by the ziggurat method (Marsaglia and Tsang 2000), 256
/// layers, on 64-bit draws (layer from the low 8 bits, position from the high 53). Portable and
/// immutable after construction, like NormalZiggurat.
class ExponentialZiggurat {
 public:
  ExponentialZiggurat() {
    const auto f = [](double x) {
      return portable_exp(-x);
    };
    x_[0] = kV / f(kR);
    x_[1] = kR;
    for (int i = 1; i < kLayers - 1; ++i) x_[i + 1] = -portable_log(kV / x_[i] + f(x_[i]));
    x_[kLayers] = 0.0;
    for (int i = 0; i <= kLayers; ++i) f_[i] = f(x_[i]);
    for (int i = 0; i < kLayers; ++i) {
      k_[i] = static_cast<std::uint64_t>((x_[i + 1] / x_[i]) * 0x1.0p53);
      w_[i] = x_[i] * 0x1.0p-53;
    }
  }

  /// One Exp(1) variate from `rng`.
  double operator()(CounterRng& rng) const noexcept {
    for (;;) {
      const std::uint64_t u = rng.next();
      const auto i = static_cast<int>(u & 0xFFU);
      const std::uint64_t j = u >> 11U;  // in [0, 2^53)
      const double x = static_cast<double>(j) * w_[i];
      if (j < k_[i]) return x;                                   // rectangle core
      if (i == 0) return kR - portable_log(rng.uniform_open());  // memoryless tail beyond kR
      const double y = f_[i] + rng.uniform_open() * (f_[i + 1] - f_[i]);
      if (y < portable_exp(-x)) return x;  // wedge
    }
  }

 private:
  static constexpr int kLayers = 256;
  static constexpr double kR = 7.69711747013104972;   // start of the tail
  static constexpr double kV = 3.949659822581572e-3;  // area of each layer
  double x_[kLayers + 1] = {};
  double f_[kLayers + 1] = {};
  double w_[kLayers] = {};
  std::uint64_t k_[kLayers] = {};
};

}  // namespace undergrowth::detail
