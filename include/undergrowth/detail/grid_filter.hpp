// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Separable box min / max filters over a row-major cols x rows array, truncated at the edges
/// (out[r][c] = op over in[r'][c'] with |r' - r| <= R, |c' - c| <= R inside the array). Each
/// 1-D pass of line_filter() is direct for R <= 2 and otherwise uses the van Herk / Gil-Werman
/// block scheme: O(1) comparisons per cell for any R. box_filter() does small R (the usual bound
/// and bridge radii) with whole-row passes that vectorise.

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

/// Largest radius box_filter() takes.
inline constexpr std::size_t kMaxBoxRadius = 16;

/// dst[j] = op(x[j], y[j]) for j < n (dst may equal neither x nor y).
template <typename T, typename Op>
void combine_lines(T* dst, const T* x, const T* y, std::size_t n, Op op) {
  for (std::size_t j = 0; j < n; ++j) dst[j] = op(x[j], y[j]);
}

/// One tile of box_filter(): rectangle [c0, c1) x [r0, r1), radii rv (rows), rh (columns) already
/// capped below the array's extent.
template <typename T, typename Op>
void box_filter_tile(const T* in,
                     T* out,
                     std::size_t cols,
                     std::size_t rows,
                     std::size_t c0,
                     std::size_t c1,
                     std::size_t r0,
                     std::size_t r1,
                     std::size_t rv,
                     std::size_t rh,
                     Op op,
                     std::vector<T>& buf) {
  // Input columns [x0, x1); padded rows p in [0, len) are input rows clamp(r0 - rv + p): as op is
  // idempotent, a window repeating the edge row equals the truncated one (likewise columns).
  const std::size_t x0 = c0 > rh ? c0 - rh : 0;
  const std::size_t x1 = std::min(c1 + rh, cols);
  const std::size_t nx = x1 - x0;
  const std::size_t n = r1 - r0;
  const std::size_t len = n + 2 * rv;
  const std::size_t w_out = c1 - c0;
  const std::size_t lh = w_out + 2 * rh;  // a padded row of the horizontal pass
  buf.resize(2 * len * nx + n * lh + 2 * lh);
  T* level[2] = {buf.data(), buf.data() + len * nx};
  T* v = level[1] + len * nx;  // vertical results, padded rows of lh
  T* h[2] = {v + n * lh, v + n * lh + lh};
  const std::size_t off = x0 + rh - c0;  // where column x0 lies in a padded row
  const auto in_row = [&](std::size_t p) {
    const auto y = static_cast<std::ptrdiff_t>(r0 + p) - static_cast<std::ptrdiff_t>(rv);
    const auto yc = std::clamp<std::ptrdiff_t>(y, 0, static_cast<std::ptrdiff_t>(rows) - 1);
    return in + static_cast<std::size_t>(yc) * cols + x0;
  };
  // Running op at doubling spans: after span s, row p holds op over padded rows [p, p + s);
  // a window of w = 2 r + 1 is then op(row p, row p + w - s) for the largest s <= w.
  const std::size_t wv = 2 * rv + 1;
  if (wv == 1) {
    for (std::size_t i = 0; i < n; ++i) std::copy(in_row(i), in_row(i) + nx, v + i * lh + off);
  } else {
    for (std::size_t p = 0; p + 1 < len; ++p) {
      combine_lines(level[0] + p * nx, in_row(p), in_row(p + 1), nx, op);
    }
    std::size_t span = 2;
    int cur = 0;
    for (; 2 * span <= wv; span *= 2, cur = 1 - cur) {
      for (std::size_t p = 0; p + 2 * span <= len; ++p) {
        combine_lines(level[1 - cur] + p * nx, level[cur] + p * nx, level[cur] + (p + span) * nx,
                      nx, op);
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      combine_lines(v + i * lh + off, level[cur] + i * nx, level[cur] + (i + wv - span) * nx, nx,
                    op);
    }
  }
  const std::size_t wh = 2 * rh + 1;
  for (std::size_t i = 0; i < n; ++i) {
    T* row = v + i * lh;
    std::fill(row, row + off, row[off]);  // clamped columns
    std::fill(row + off + nx, row + lh, row[off + nx - 1]);
    T* dst = out + (r0 + i) * cols + c0;
    if (wh == 1) {
      std::copy(row, row + w_out, dst);
      continue;
    }
    combine_lines(h[0], row, row + 1, lh - 1, op);
    std::size_t span = 2;
    int cur = 0;
    for (; 2 * span <= wh; span *= 2, cur = 1 - cur) {
      combine_lines(h[1 - cur], h[cur], h[cur] + span, lh + 1 - 2 * span, op);
    }
    combine_lines(dst, h[cur], h[cur] + (wh - span), w_out, op);
  }
}

/// 2-D box filter of a row-major cols x rows array, truncated at its edges, over the rectangle
/// [c0, c1) x [r0, r1) only: out[r * cols + c] = op over in[r' * cols + c'] with
/// |r' - r| <= radius, |c' - c| <= radius inside the array (as two line_filter() passes give);
/// reads `in` within the rectangle dilated by radius, writes no other cell of `out` (in and out
/// must not alias). radius <= kMaxBoxRadius; op idempotent (min, max). Each pass combines whole
/// rows at doubling spans (log2(2 radius + 1) + 1 passes a direction), which vectorises. `buf`
/// is scratch (bounded: tiles of at most 128 rows by 256 columns).
template <typename T, typename Op>
void box_filter(const T* in,
                T* out,
                std::size_t cols,
                std::size_t rows,
                std::size_t c0,
                std::size_t c1,
                std::size_t r0,
                std::size_t r1,
                std::size_t radius,
                Op op,
                std::vector<T>& buf) {
  if (c0 >= c1 || r0 >= r1) return;
  // A radius past the array's extent adds nothing.
  const std::size_t rv = std::min(radius, rows - 1);
  const std::size_t rh = std::min(radius, cols - 1);
  constexpr std::size_t kTileCols = 256;
  constexpr std::size_t kTileRows = 128;
  for (std::size_t cs = c0; cs < c1; cs += kTileCols) {
    for (std::size_t rs = r0; rs < r1; rs += kTileRows) {
      box_filter_tile(in, out, cols, rows, cs, std::min(cs + kTileCols, c1), rs,
                      std::min(rs + kTileRows, r1), rv, rh, op, buf);
    }
  }
}

}  // namespace undergrowth::detail
