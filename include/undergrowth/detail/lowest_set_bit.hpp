// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The index of a word's lowest set bit, for walking bitmaps of cells.

#include <cstdint>

namespace undergrowth::detail {

/// The index (0 = least significant) of the lowest set bit of x; x must not be 0.
inline int lowest_set_bit(std::uint64_t x) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  return __builtin_ctzll(x);
#else
  int i = 0;
  for (; (x & 1U) == 0U; x >>= 1U) ++i;
  return i;
#endif
}

}  // namespace undergrowth::detail
