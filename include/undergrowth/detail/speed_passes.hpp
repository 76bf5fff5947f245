// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Acceleration / deceleration limits on a speed profile along arc length (not API).
///
/// Constant acceleration a over a distance d changes v^2 by at most 2 a d, so an achievable profile
/// has v_{i+1}^2 <= v_i^2 + 2 accel d_i and v_{i+1}^2 >= v_i^2 - 2 decel d_i. Both passes only
/// lower values. The backward pass makes every limit ahead reachable by braking at `decel`; the
/// forward pass then limits the rise to `accel`. The forward pass keeps the backward pass's
/// property (if v_{i+1} is lowered to sqrt(v_i^2 + 2 accel d_i) it is >= v_i), so the result
/// satisfies both inequalities.

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <vector>

namespace undergrowth::detail {

/// v[i] = min(v[i], sqrt(v[i+1]^2 + 2 decel (s[i+1] - s[i]))), from the end backwards.
/// `s` non-decreasing, same size as `v`; v >= 0.
inline void speed_backward_pass(const std::vector<double>& s,
                                std::vector<double>& v,
                                double decel) {
  assert(s.size() == v.size());
  for (std::size_t i = v.size(); i-- > 1;) {
    const double reach = std::sqrt(v[i] * v[i] + 2.0 * decel * (s[i] - s[i - 1]));
    v[i - 1] = std::min(v[i - 1], reach);
  }
}

/// v[0] = min(v[0], v0); then v[i+1] = min(v[i+1], sqrt(v[i]^2 + 2 accel (s[i+1] - s[i]))).
inline void speed_forward_pass(const std::vector<double>& s,
                               std::vector<double>& v,
                               double accel,
                               double v0) {
  assert(s.size() == v.size());
  if (v.empty()) return;
  v[0] = std::min(v[0], v0);
  for (std::size_t i = 0; i + 1 < v.size(); ++i) {
    const double reach = std::sqrt(v[i] * v[i] + 2.0 * accel * (s[i + 1] - s[i]));
    v[i + 1] = std::min(v[i + 1], reach);
  }
}

}  // namespace undergrowth::detail
