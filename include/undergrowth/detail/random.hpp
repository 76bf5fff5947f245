// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Counter-based random streams and portable distributions for the sampler.
///
/// Every draw is a pure function of (seed, global cell column, row, sweep index, draw index), so
/// results do not depend on the thread count or on the order in which cells are visited. The
/// uniform and normal generators use only IEEE-754 +, -, *, / and sqrt (correctly rounded) and
/// std::frexp (exact), so they give the same bits on every conforming platform, unlike the
/// standard library's distributions (whose algorithms are unspecified) and std::log.

#include <cmath>
#include <cstdint>

namespace undergrowth::detail {

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
inline constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

/// Key of the stream of one cell in one sweep.
inline constexpr std::uint64_t stream_key(std::uint64_t seed,
                                          std::int64_t col,
                                          std::int64_t row,
                                          std::uint64_t sweep) noexcept {
  std::uint64_t k = mix64(seed ^ 0x5DEECE66DULL);
  k = mix64(k ^ static_cast<std::uint64_t>(col));
  k = mix64(k ^ (static_cast<std::uint64_t>(row) * 0xD1B54A32D192ED03ULL));
  return mix64(k ^ (sweep * 0x8CB92BA72F3D8DD7ULL));
}

/// Natural logarithm from basic arithmetic only (portable bit-for-bit); relative error below
/// 1e-15 for finite x > 0. Returns -infinity for 0 and NaN for negative or NaN input.
inline double portable_log(double x) noexcept {
  if (!(x > 0.0)) return x == 0.0 ? -HUGE_VAL : NAN;
  if (x == HUGE_VAL) return x;
  int e = 0;
  double m = std::frexp(x, &e);  // x = m * 2^e, m in [0.5, 1)
  if (m < 0.70710678118654752440) {
    m *= 2.0;
    --e;
  }
  // log(m) = 2 atanh(z), z = (m - 1) / (m + 1), |z| <= 0.1716: 2 (z + z^3/3 + ... + z^23/23).
  const double z = (m - 1.0) / (m + 1.0);
  const double z2 = z * z;
  double p = 1.0 / 23.0;
  for (int k = 21; k >= 1; k -= 2) p = p * z2 + 1.0 / static_cast<double>(k);
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // high bits of ln 2 (exact * e)
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * kLn2Hi + (2.0 * z * p + de * kLn2Lo);
}

/// One counter-based stream: draw i is mix64(key + i * golden) (SplitMix64 from `key`).
class CounterRng {
 public:
  explicit constexpr CounterRng(std::uint64_t key) noexcept : state_(key) {}

  /// Next 64 random bits.
  constexpr std::uint64_t next() noexcept {
    state_ += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }
  /// Uniform in the open interval (0, 1), 53-bit resolution.
  double uniform_open() noexcept { return (static_cast<double>(next() >> 11U) + 0.5) * 0x1.0p-53; }
  /// Standard normal (Marsaglia's polar method with portable_log).
  double normal() noexcept {
    for (;;) {
      const double u = static_cast<double>(next() >> 11U) * 0x1.0p-52 - 1.0;
      const double v = static_cast<double>(next() >> 11U) * 0x1.0p-52 - 1.0;
      const double s = u * u + v * v;
      if (s > 0.0 && s < 1.0) return u * std::sqrt(-2.0 * portable_log(s) / s);
    }
  }

 private:
  std::uint64_t state_;
};

}  // namespace undergrowth::detail
