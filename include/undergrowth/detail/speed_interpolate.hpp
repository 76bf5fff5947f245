// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Linear interpolation of a profile sampled along arc length (the speed limiter's per-wheel
/// profiles onto the base path; not API).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace undergrowth::detail {

/// Value of `v` (sampled at non-decreasing `s`) at `q` by linear interpolation, clamped at the
/// ends. NaN if a bracketing value is NaN; +inf if one is +inf (unless q is at the other sample).
inline double speed_interpolate(const std::vector<double>& s,
                                const std::vector<double>& v,
                                double q) {
  if (s.size() == 1 || q <= s.front()) return v.front();
  if (q >= s.back()) return v.back();
  const auto it = std::upper_bound(s.begin(), s.end(), q);
  const auto k = static_cast<std::size_t>(it - s.begin());  // s[k-1] <= q < s[k]
  const double span = s[k] - s[k - 1];
  const double t = span > 0.0 ? (q - s[k - 1]) / span : 0.0;
  if (t <= 0.0) return v[k - 1];
  if (std::isinf(v[k - 1]) || std::isinf(v[k])) return std::max(v[k - 1], v[k]);  // no 0 * inf
  return (1.0 - t) * v[k - 1] + t * v[k];
}

}  // namespace undergrowth::detail
