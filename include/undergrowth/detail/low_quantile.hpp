// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The robust low heights behind the bounds of GroundGridParams::bound_quantile: a cell's low
/// bin (a low quantile of its points) and a neighbourhood's low (an order statistic of its
/// cells' lows).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace undergrowth::detail {

/// Points of one bin.
struct BinCount {
  std::int32_t bin = 0;
  std::uint32_t count = 0;
};

/// A cell's low bin: the lowest bin b such that more than max(fraction * n, 1) of the cell's
/// n points lie at or below b, so neither a single point nor a `fraction` of them (outliers far
/// below the ground) sets it; the highest bin when no bin qualifies (n = 1). Sorts [first, last)
/// by bin; the result does not depend on their order. INT32_MAX for an empty range.
inline std::int32_t cell_low_bin(BinCount* first, BinCount* last, double fraction) {
  if (first == last) return std::numeric_limits<std::int32_t>::max();
  std::sort(first, last, [](const BinCount& a, const BinCount& b) {
    return a.bin < b.bin || (a.bin == b.bin && a.count < b.count);
  });
  double n = 0.0;
  for (const BinCount* it = first; it != last; ++it) n += it->count;
  const double skip = std::max(fraction * n, 1.0);
  double below = 0.0;
  for (const BinCount* it = first; it != last;) {
    const std::int32_t bin = it->bin;
    for (; it != last && it->bin == bin; ++it) below += it->count;
    if (below > skip) return bin;
  }
  return (last - 1)->bin;
}

/// Sorts the N values of each of n neighbourhoods side by side (value k of neighbourhood i at
/// planes[k * stride + i], stride >= n) without branches: odd-even transposition, N rounds of
/// compare-exchanges applied element-wise, which the compiler vectorises across neighbourhoods
/// (for the 3 x 3 neighbourhoods of the bounds, where a data-dependent sort mispredicts most of
/// its branches).
template <std::size_t N>
void sort_planes(std::int32_t* planes, std::size_t stride, std::size_t n) noexcept {
  for (std::size_t round = 0; round < N; ++round) {
    for (std::size_t k = round % 2; k + 1 < N; k += 2) {
      std::int32_t* a = planes + k * stride;
      std::int32_t* b = a + stride;
      for (std::size_t i = 0; i < n; ++i) {
        const std::int32_t x = a[i];
        const std::int32_t y = b[i];
        a[i] = x < y ? x : y;
        b[i] = x < y ? y : x;
      }
    }
  }
}

/// Rank of the neighbourhood low among m >= 1 cell lows (see neighbourhood_low_bin()).
constexpr std::size_t neighbourhood_low_rank(std::size_t m) noexcept {
  return m == 1 ? 0 : (m + 3) / 4;
}

/// A neighbourhood's low from the low bins of its m >= 1 cells with data: the lowest for m = 1,
/// else the (1 + ceil(m / 4))-th lowest, so the lowest quarter of them (cells whose low is an
/// outlier, such as a cell holding nothing but one stray return) is ignored. Reorders
/// [first, last). INT32_MAX for an empty range.
inline std::int32_t neighbourhood_low_bin(std::int32_t* first, std::int32_t* last) {
  if (first == last) return std::numeric_limits<std::int32_t>::max();
  std::int32_t* nth = first + neighbourhood_low_rank(static_cast<std::size_t>(last - first));
  std::nth_element(first, nth, last);
  return *nth;
}

}  // namespace undergrowth::detail
