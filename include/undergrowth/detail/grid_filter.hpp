// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Separable box min / max filters over a row-major cols x rows array, truncated at the edges
/// (out[r][c] = op over in[r'][c'] with |r' - r| <= R, |c' - c| <= R inside the array). Each
/// 1-D pass is direct for R <= 2 and otherwise uses the van Herk / Gil-Werman block scheme:
/// O(1) comparisons per cell for any R.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace undergrowth::detail {

/// 1-D filter of n values read at in[i * in_stride], written at out[i * out_stride] (in and out
/// must not alias). `identity` is op's neutral element; g and h are scratch.
template <typename T, typename Op>
void line_filter(const T* in,
                 std::size_t in_stride,
                 T* out,
                 std::size_t out_stride,
                 std::size_t n,
                 std::size_t radius,
                 T identity,
                 Op op,
                 std::vector<T>& g,
                 std::vector<T>& h) {
  if (n == 0) return;
  // Padded sequence P[k] = in[k - R] for k in [R, R + n), identity elsewhere (kept in h).
  const std::size_t w = 2 * radius + 1;
  const std::size_t len = ((n + 2 * radius + w - 1) / w) * w;
  h.assign(len, identity);
  for (std::size_t i = 0; i < n; ++i) h[radius + i] = in[i * in_stride];
  if (radius <= 2) {  // direct: window i covers P[i .. i + 2R]
    for (std::size_t i = 0; i < n; ++i) {
      T v = h[i];
      for (std::size_t k = 1; k < w; ++k) v = op(v, h[i + k]);
      out[i * out_stride] = v;
    }
    return;
  }
  // van Herk / Gil-Werman: window i is the suffix of i's block of w (in h, computed in place)
  // joined with the prefix of (i + 2R)'s block (g).
  g.resize(len);
  for (std::size_t b = 0; b < len; b += w) {
    g[b] = h[b];
    for (std::size_t k = b + 1; k < b + w; ++k) g[k] = op(g[k - 1], h[k]);
    for (std::size_t k = b + w - 1; k-- > b;) h[k] = op(h[k + 1], h[k]);
  }
  for (std::size_t i = 0; i < n; ++i) out[i * out_stride] = op(h[i], g[i + 2 * radius]);
}

}  // namespace undergrowth::detail
