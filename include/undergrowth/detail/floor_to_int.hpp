// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// floor() to an integer without a libm call, for the binning of points into cells and bins.

#include <cstdint>

namespace undergrowth::detail {

/// floor(x) as an integer without a libm call (the x86-64 baseline has no SSE4.1 roundsd);
/// exact for |x| < 2^62.
inline std::int64_t floor_to_int(double x) noexcept {
  auto i = static_cast<std::int64_t>(x);
  return static_cast<double>(i) > x ? i - 1 : i;
}

}  // namespace undergrowth::detail
