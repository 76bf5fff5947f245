// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Fast evaluation of the cross-entropy sum of Eq. (3) for a sparse histogram of ABSOLUTE
/// heights binned on the lattice z = k * bin, shifted by a continuous ground height h.
///
/// With bin centres z_k = (k + 1/2) bin, the model's interpolation coordinate of z_k - h is
/// u = k - s with s = (h + min_offset) / bin (see HeightModel::log_density). Write
/// s = S + f (S integer, f in [0, 1)); then every bin of the cell interpolates between the same
/// two neighbouring table entries j = k - S and j - 1 with the same weight f:
///     log M(z_k - h) = (1 - f) L[j] + f L[j - 1] = a_j + f * b_j        (interior j)
/// At the table's edges log_density() is a step (edge bin within half a bin, floor beyond), so
/// three tables are kept, for f < 1/2, f == 1/2 and f > 1/2; j is clamped to [-1, B + 1], whose
/// end entries hold the floor (the tables are padded with floor entries so that the clamp is
/// skipped for cells whose bins all fall within the padding). Evaluation is then two loads and a
/// multiply-add per bin: no exp/log, and the result equals HeightModel::log_density() up to
/// rounding.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace undergrowth::detail {

/// Hint that `p` will be read soon (no effect where the compiler has no prefetch builtin).
inline void prefetch(const void* p) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

/// One non-empty bin of a cell's observation histogram.
struct HistogramEntry {
  std::int32_t bin = 0;     ///< Absolute bin k: heights in [k * bin, (k + 1) * bin).
  std::uint32_t count = 0;  ///< Points contributing (the entry is removed at 0).
  double weight = 0.0;      ///< Sum of their weights.
};

/// log M at a shift: a + f * b (a, b adjacent in memory: the SSE2 path loads them as a pair).
struct ShiftTableEntry {
  double a = 0.0;
  double b = 0.0;
};

/// log M of a model prepared for shifted lookups (see the file comment).
class ShiftTables {
 public:
  /// Copies the model's table. Returns true when anything differs from the previous copy
  /// (so cached data terms must be recomputed). Model: bin_size(), min_offset(), log_table(),
  /// log_floor().
  template <typename Model>
  bool assign(const Model& model) {
    if (matches(model)) return false;
    const std::vector<double>& table = model.log_table();
    const double floor = model.log_floor();
    table_ = table;
    floor_ = floor;
    min_offset_ = model.min_offset();
    bin_size_ = model.bin_size();
    inv_bin_ = 1.0 / bin_size_;
    build();
    return true;
  }

  /// True when the tables hold exactly this model's table (O(bins)).
  template <typename Model>
  [[nodiscard]] bool matches(const Model& model) const {
    return !table_.empty() && model.log_table() == table_ && model.log_floor() == floor_ &&
           model.min_offset() == min_offset_ && model.bin_size() == bin_size_;
  }

  [[nodiscard]] bool empty() const noexcept { return table_.empty(); }
  [[nodiscard]] double min_offset() const noexcept { return min_offset_; }
  [[nodiscard]] double bin_size() const noexcept { return bin_size_; }
  /// The largest log M value any shift can give: an upper bound of log M(z - h) for every z, h
  /// (every value is a convex combination of table entries or the floor), so
  /// sum_e w_e log M <= max_log * sum_e w_e.
  [[nodiscard]] double max_log() const noexcept { return max_log_; }

  /// sum_e w_e * log M(z_e - h) over the entries (z_e the bin centres) [nats * weight].
  /// kmin, kmax: the lowest and highest entry bin (only used to skip index clamping).
  [[nodiscard]] double cross_sum(const HistogramEntry* entries,
                                 std::size_t n,
                                 double h,
                                 std::int64_t kmin,
                                 std::int64_t kmax) const {
    const double s = (h + min_offset_) * inv_bin_;
    // floor(s) without a libm call (x86-64 baseline has no roundsd); exact for |s| < 2^62.
    auto shift = static_cast<std::int64_t>(s);
    if (static_cast<double>(shift) > s) --shift;
    const double f = s - static_cast<double>(shift);
    const ShiftTableEntry* t = tables_.data() +
                               static_cast<std::size_t>(f < 0.5 ? 0 : (f > 0.5 ? 2 : 1)) * stride_ +
                               static_cast<std::size_t>(kPad + 1);
    const std::int64_t jmax = static_cast<std::int64_t>(table_.size()) + 1;
    // (sum w a, sum w b) in two interleaved partial sums (fixed order: deterministic; the SSE2
    // path computes exactly the same IEEE operations per lane as the scalar one).
    std::size_t i = 0;
#if defined(__SSE2__)
    __m128d acc0 = _mm_setzero_pd();
    __m128d acc1 = _mm_setzero_pd();
    if (kmin - shift >= -(kPad + 1) && kmax - shift <= jmax + kPad) {  // inside the padding
      for (; i + 1 < n; i += 2) {
        const ShiftTableEntry* e0 = t + (static_cast<std::int64_t>(entries[i].bin) - shift);
        const ShiftTableEntry* e1 = t + (static_cast<std::int64_t>(entries[i + 1].bin) - shift);
        acc0 = _mm_add_pd(acc0, _mm_mul_pd(_mm_set1_pd(entries[i].weight), _mm_loadu_pd(&e0->a)));
        acc1 =
            _mm_add_pd(acc1, _mm_mul_pd(_mm_set1_pd(entries[i + 1].weight), _mm_loadu_pd(&e1->a)));
      }
    }
    for (; i < n; ++i) {
      std::int64_t j = static_cast<std::int64_t>(entries[i].bin) - shift;
      j = j < -1 ? -1 : (j > jmax ? jmax : j);
      acc0 = _mm_add_pd(acc0, _mm_mul_pd(_mm_set1_pd(entries[i].weight), _mm_loadu_pd(&t[j].a)));
    }
    alignas(16) double r0[2];
    alignas(16) double r1[2];
    _mm_store_pd(r0, acc0);
    _mm_store_pd(r1, acc1);
    const double a0 = r0[0];
    const double b0 = r0[1];
    const double a1 = r1[0];
    const double b1 = r1[1];
#else
    double a0 = 0.0;
    double a1 = 0.0;
    double b0 = 0.0;
    double b1 = 0.0;
    if (kmin - shift >= -(kPad + 1) && kmax - shift <= jmax + kPad) {  // inside the padding
      for (; i + 1 < n; i += 2) {
        const ShiftTableEntry& e0 = t[static_cast<std::int64_t>(entries[i].bin) - shift];
        const ShiftTableEntry& e1 = t[static_cast<std::int64_t>(entries[i + 1].bin) - shift];
        a0 += entries[i].weight * e0.a;
        b0 += entries[i].weight * e0.b;
        a1 += entries[i + 1].weight * e1.a;
        b1 += entries[i + 1].weight * e1.b;
      }
    }
    for (; i < n; ++i) {
      std::int64_t j = static_cast<std::int64_t>(entries[i].bin) - shift;
      j = j < -1 ? -1 : (j > jmax ? jmax : j);
      a0 += entries[i].weight * t[j].a;
      b0 += entries[i].weight * t[j].b;
    }
#endif
    return (a0 + a1) + f * (b0 + b1);
  }

  /// Same as above without the bin range (clamps every index).
  [[nodiscard]] double cross_sum(const HistogramEntry* entries, std::size_t n, double h) const {
    return cross_sum(entries, n, h, std::numeric_limits<std::int64_t>::min() / 2,
                     std::numeric_limits<std::int64_t>::max() / 2);
  }

 private:
  /// Floor entries on each side of a table, so that cells whose bins all fall inside need no
  /// index clamping.
  static constexpr std::int64_t kPad = 512;

  void build() {
    const std::size_t bins = table_.size();
    max_log_ = floor_;
    for (const double v : table_) max_log_ = v > max_log_ ? v : max_log_;
    const auto pad = static_cast<std::size_t>(kPad);
    stride_ = bins + 3 + 2 * pad;
    tables_.assign(3 * stride_, ShiftTableEntry{floor_, 0.0});
    for (int which = 0; which < 3; ++which) {  // 0: f < 1/2, 1: f == 1/2, 2: f > 1/2
      ShiftTableEntry* t = tables_.data() + static_cast<std::size_t>(which) * stride_ + pad + 1;
      // j = 0: u = -f in (-1, 0]: edge bin for u >= -1/2 (f <= 1/2), floor below.
      t[0] = which <= 1 ? ShiftTableEntry{table_[0], 0.0} : ShiftTableEntry{floor_, 0.0};
      for (std::size_t j = 1; j < bins; ++j) t[j] = {table_[j], table_[j - 1] - table_[j]};
      // j = B: u = B - f in (B - 1, B]: edge bin for u <= B - 1/2 (f >= 1/2), floor above.
      t[bins] = which >= 1 ? ShiftTableEntry{table_[bins - 1], 0.0} : ShiftTableEntry{floor_, 0.0};
    }
  }

  std::vector<double> table_;
  double floor_ = 0.0;
  double min_offset_ = 0.0;
  double bin_size_ = 1.0;
  double inv_bin_ = 1.0;
  double max_log_ = 0.0;
  std::size_t stride_ = 0;
  std::vector<ShiftTableEntry> tables_;
};

}  // namespace undergrowth::detail
