// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The robust low heights behind the bounds of GroundGridParams::bound_quantile: a cell's low
/// bin (a low quantile of its points) and a neighbourhood's low (an order statistic of its
/// cells' lows).

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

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

/// (a, b) <- (min, max) without branches (vectorises: pminsw / pmaxsw for 16 bits; compare and
/// blend for 32 bits, where SSE2 has no packed min / max).
template <typename T>
inline void compare_exchange(T& a, T& b) noexcept {
  const T x = a;
  const T y = b;
  a = y < x ? y : x;
  b = y < x ? x : y;
}

/// The lowest and highest of the n values at v that are not INT32_MAX ("no data") into lo, hi
/// (kept as they are where every value is INT32_MAX). Vectorises.
inline void widen_data_range(const std::int32_t* v,
                             std::size_t n,
                             std::int32_t& lo,
                             std::int32_t& hi) noexcept {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  std::int32_t l = lo;
  std::int32_t h = hi;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t x = v[i];
    // INT32_MAX -> INT32_MIN (all bits flipped), which no maximum takes.
    const std::int32_t y = x ^ -static_cast<std::int32_t>(x == kMax);
    l = x < l ? x : l;
    h = y > h ? y : h;
  }
  lo = l;
  hi = h;
}

/// Per column i < n, the three values a[i], b[i], c[i] (INT32_MAX: "no data") sorted into
/// out[0][i] <= out[1][i] <= out[2][i] as T, and how many of them have data into out[3][i]. A
/// value v with data becomes v - base, "no data" the largest T (which sorts last): every value
/// with data must lie in [base, base + max(T) - 1] and |base| <= 2^30 for T narrower than
/// int32_t; base = 0 for int32_t. Vectorises.
template <typename T>
void sort_column_triples(const std::int32_t* a,
                         const std::int32_t* b,
                         const std::int32_t* c,
                         std::size_t n,
                         std::int32_t base,
                         const std::array<T*, 4>& out) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr T kNone = std::numeric_limits<T>::max();
  // Blocks through a local buffer: the compiler then knows that the outputs alias no input.
  constexpr std::size_t kBlock = 256;
  T block[4][kBlock];
  // Narrower T: v - base, and "no data" past every value with data (as unsigned, INT32_MAX - base
  // > max(T) for |base| <= 2^30), capped at kNone; arithmetic, as a selection here is turned
  // into branches, which stops the vectoriser.
  const auto narrow = [&](std::int32_t v) {
    if constexpr (std::is_same_v<T, std::int32_t>) {
      return v;
    } else {
      const std::uint32_t d = static_cast<std::uint32_t>(v) - static_cast<std::uint32_t>(base);
      const auto none = static_cast<std::uint32_t>(kNone);
      return static_cast<T>(d < none ? d : none);
    }
  };
  for (std::size_t first = 0; first < n; first += kBlock) {
    const std::size_t len = std::min(kBlock, n - first);
    for (std::size_t i = 0; i < len; ++i) {
      const std::int32_t u = a[first + i];
      const std::int32_t v = b[first + i];
      const std::int32_t w = c[first + i];
      block[3][i] = static_cast<T>((u != kMax ? 1 : 0) + (v != kMax ? 1 : 0) + (w != kMax ? 1 : 0));
      T x = narrow(u);
      T y = narrow(v);
      T z = narrow(w);
      compare_exchange(x, y);
      compare_exchange(y, z);
      compare_exchange(x, y);
      block[0][i] = x;
      block[1][i] = y;
      block[2][i] = z;
    }
    for (std::size_t k = 0; k < 4; ++k) std::copy(block[k], block[k] + len, out[k] + first);
  }
}

/// The five lowest of nine values, in order, into v[0..4] (v[5..8] are left in some order),
/// given three sorted triples v[0] <= v[1] <= v[2], v[3] <= v[4] <= v[5], v[6] <= v[7] <= v[8]:
/// 13 compare-exchanges (Floyd's 25-comparator 9-sorter after its triple stage, pruned to the
/// five lowest outputs; checked with the 0-1 principle on all 64 0-1 inputs of that form).
template <typename T>
inline void lowest5_of_sorted_triples(T (&v)[9]) noexcept {
  // Written out: a loop over a table of pairs is not unrolled before the vectoriser runs.
  compare_exchange(v[0], v[3]);
  compare_exchange(v[1], v[4]);
  compare_exchange(v[5], v[8]);
  compare_exchange(v[3], v[6]);
  compare_exchange(v[4], v[7]);
  compare_exchange(v[2], v[5]);
  compare_exchange(v[0], v[3]);
  compare_exchange(v[1], v[4]);
  compare_exchange(v[2], v[6]);
  compare_exchange(v[1], v[3]);
  compare_exchange(v[4], v[6]);
  compare_exchange(v[2], v[4]);
  compare_exchange(v[2], v[3]);
}

/// Per column i < n, into out[i]: of the nine values lo[k][i], mid[k][i], hi[k][i] (k = 0, 1, 2;
/// each of lo, mid, hi a column's three values sorted as sort_column_triples() leaves them,
/// [3][i] how many of them have data), the one of rank rank(m) (in [0, 4]) among the nine
/// sorted, m = lo[3][i] + mid[3][i] + hi[3][i], mapped back (v + base; "no data": INT32_MAX).
/// Branch-free: vectorises across columns.
template <typename T, typename Rank>
void rank_of_sorted_triples(const std::array<const T*, 4>& lo,
                            const std::array<const T*, 4>& mid,
                            const std::array<const T*, 4>& hi,
                            std::size_t n,
                            Rank rank,
                            std::int32_t base,
                            std::int32_t* out) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr T kNone = std::numeric_limits<T>::max();
  // Blocks through a local buffer: the compiler then knows that `out` aliases no input.
  constexpr std::size_t kBlock = 256;
  std::int32_t block[kBlock];
  for (std::size_t b = 0; b < n; b += kBlock) {
    const std::size_t len = std::min(kBlock, n - b);
    for (std::size_t i = 0; i < len; ++i) {
      const std::size_t j = b + i;
      T v[9] = {lo[0][j],  lo[1][j], lo[2][j], mid[0][j], mid[1][j],
                mid[2][j], hi[0][j], hi[1][j], hi[2][j]};
      const auto k = static_cast<T>(rank(static_cast<T>(lo[3][j] + mid[3][j] + hi[3][j])));
      lowest5_of_sorted_triples(v);
      T x = v[0];
      for (int r = 1; r < 5; ++r) {
        // x = v[k], as arithmetic: a comparison with k here is turned into branches on k,
        // which stops the vectoriser. take: all ones when r <= k (the sign of k - r).
        const auto take =
            static_cast<T>(static_cast<T>(static_cast<std::uint32_t>(k - r) >> 31U) - 1);
        x = static_cast<T>(x ^ ((x ^ v[r]) & take));
      }
      block[i] = x == kNone ? kMax : static_cast<std::int32_t>(x) + base;
    }
    std::copy(block, block + len, out + b);
  }
}

/// Rank of the neighbourhood low among m >= 1 cell lows (see neighbourhood_low_bin()).
/// Any integer type (the bounds' 3 x 3 fast path evaluates it in its lanes' narrow type).
template <typename Int>
constexpr Int neighbourhood_low_rank(Int m) noexcept {
  return static_cast<Int>(m == 1 ? 0 : (m + 3) / 4);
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
