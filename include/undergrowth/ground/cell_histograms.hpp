// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// CellHistograms: the observations O_i of every window cell (paper section 3.2, the data of
/// Eq. 3) as sparse histograms of ABSOLUTE point heights on the lattice z = k * bin_size, with
/// the frame ring that expires points after horizon_frames frames.
///
/// add_frame() bins a frame of world points into window cells (RollingWindow's slot convention),
/// sorts them by slot (a stable counting sort, each participant owning a contiguous slot range,
/// so every cell sees the same operations in the same order for any thread count), removes the
/// points of the frame that leaves the horizon and adds the new ones. A cell whose histogram
/// changed gets its summaries (total weight n, c(n), lowest and highest bin, and with robust
/// bounds the low bin of detail::cell_low_bin()) recomputed right after its update, while its
/// blocks are in cache, and is listed until update_dirty() hands the list out.
///
/// Entries of a cell are kept in insertion order (a removed entry takes the last one's place):
/// the data term sums them in that order, so maps do not depend on how the storage is laid out.
/// Each cell keeps its room for entries (only the count changes when points expire) and a bin
/// index; a cell's update has two forms, branch-free for the few points per cell and frame of a
/// sparse cloud, branching for many (update_cell()).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/detail/floor_to_int.hpp"
#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/low_quantile.hpp"
#include "undergrowth/detail/lowest_set_bit.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground_conditional.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/traits/point_source.hpp"

namespace undergrowth {

class CellHistograms {
 public:
  /// Histograms of `cells` storage slots, all empty. Uses bin_size, horizon_frames, weighting,
  /// tempering_count, bound_quantile and threads of `params` (validated by the caller).
  CellHistograms(const GroundGridParams& params, std::size_t cells)
      : bin_size_(params.bin_size),
        weighting_(params.weighting),
        tempering_count_(params.tempering_count),
        hist_(cells),
        entry_count_(cells, 0U),
        weight_(cells, 0.0),
        factor_(cells, 0.0),
        min_bin_(cells, kEmptyMin),
        max_bin_(cells, kEmptyMax),
        generation_(cells, 0U),
        dirty_flag_(cells, 0U),
        total_(cells, 0.0),
        points_(cells, 0U),
        run_min_(cells, kEmptyMin),
        run_max_(cells, kEmptyMax),
        exactness_(cells, 0U),
        scratch_(static_cast<std::size_t>(params.threads)),
        index_(cells) {
    low_quantile_ = params.bound_quantile;
    if (low_quantile_ > 0.0) low_bin_.assign(cells, kEmptyMin);
    if (params.horizon_frames > 0) ring_.resize(static_cast<std::size_t>(params.horizon_frames));
  }

  [[nodiscard]] std::size_t size() const noexcept { return hist_.size(); }

  /// Empties slot s (a cell entered the window); points of it still in the frame ring are
  /// ignored when they expire. Its summaries are those of an empty cell; if listed as changed it
  /// stays listed.
  void reset(std::size_t s) {
    entry_count_[s] = 0U;  // keeps its room: no reallocation when the slot fills again
    weight_[s] = 0.0;
    factor_[s] = 0.0;
    min_bin_[s] = kEmptyMin;
    max_bin_[s] = kEmptyMax;
    total_[s] = 0.0;
    points_[s] = 0U;
    run_min_[s] = kEmptyMin;
    run_max_[s] = kEmptyMax;
    exactness_[s] = 0U;
    if (!low_bin_.empty()) low_bin_[s] = kEmptyMin;
    index_[s].clear();
    ++generation_[s];
  }

  /// Adds one frame of WORLD-frame points (any traits::PointSource; weights honoured, stored in
  /// single precision) to the cells of `window` and expires the frame that leaves the horizon.
  /// Points outside the window, non-finite, with a weight that is not finite and > 0, or higher
  /// than +-2^30 bins are ignored. Returns the number of points binned. The source's point() and
  /// weight() are called from every participant of `workers` at once.
  template <typename Source>
  std::size_t add_frame(const Source& world_points,
                        const RollingWindow& window,
                        detail::Workers& workers);

  /// The slots changed since the last call (add_frame() has already brought their n, c(n), bin
  /// range and low bin up to date), valid until the next add_frame() / update_dirty();
  /// `changed_box` gets their global bounding rectangle (empty when none).
  const std::vector<std::uint32_t>& update_dirty(const RollingWindow& window,
                                                 detail::Workers& workers,
                                                 GlobalRect& changed_box);

  // ---- per slot ----------------------------------------------------------------------------
  /// A slot's entries (read-only, in storage order), valid until the next add_frame() / reset().
  struct Entries {
    const detail::HistogramEntry* first = nullptr;
    std::size_t count = 0;
    [[nodiscard]] const detail::HistogramEntry* begin() const noexcept { return first; }
    [[nodiscard]] const detail::HistogramEntry* end() const noexcept { return first + count; }
    [[nodiscard]] std::size_t size() const noexcept { return count; }
    [[nodiscard]] bool empty() const noexcept { return count == 0; }
    const detail::HistogramEntry& operator[](std::size_t i) const noexcept { return first[i]; }
  };

  [[nodiscard]] bool empty(std::size_t s) const noexcept { return entry_count_[s] == 0U; }
  /// The cell's data for the conditional (summaries as of the last add_frame() or reset()).
  [[nodiscard]] CellData data(std::size_t s) const noexcept {
    return {hist_[s].data(), entry_count_[s], weight_[s], factor_[s], min_bin_[s], max_bin_[s]};
  }
  [[nodiscard]] Entries entries(std::size_t s) const noexcept {
    return {hist_[s].data(), entry_count_[s]};
  }
  /// Sum of the point weights of slot s (as of the last add_frame() or reset()).
  [[nodiscard]] double weight(std::size_t s) const noexcept { return weight_[s]; }
  /// Lowest / highest non-empty bin of each slot; INT32_MAX / INT32_MIN for an empty one.
  [[nodiscard]] const std::vector<std::int32_t>& min_bins() const noexcept { return min_bin_; }
  [[nodiscard]] const std::vector<std::int32_t>& max_bins() const noexcept { return max_bin_; }
  /// With bound_quantile > 0, each slot's low bin (detail::cell_low_bin() of its points, with
  /// fraction bound_quantile); INT32_MAX for an empty one. Empty when bound_quantile is 0.
  [[nodiscard]] const std::vector<std::int32_t>& low_bins() const noexcept { return low_bin_; }
  /// The lowest bin of slot s at or below which more than max(q * n, 1) of its n points lie
  /// (detail::cell_low_bin()'s rule; q = 0.5: the median bin), INT32_MAX for an empty slot.
  /// q in [0, 1); `scratch` is reused.
  [[nodiscard]] std::int32_t quantile_bin(std::size_t s,
                                          double q,
                                          std::vector<detail::BinCount>& scratch) const {
    return low_bin_of(s, q, scratch);
  }
  /// Hint that slot s's entries will be read soon.
  void prefetch(std::size_t s) const noexcept { detail::prefetch(hist_[s].data()); }

  /// Bytes held (arrays, entries, frame ring and scratch), capacities included.
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  static constexpr std::uint32_t kNoSlot = 0xFFFFFFFFU;
  static constexpr std::int32_t kEmptyMin = std::numeric_limits<std::int32_t>::max();
  static constexpr std::int32_t kEmptyMax = std::numeric_limits<std::int32_t>::min();
  /// One binned point: its bin and weight.
  struct BinnedPoint {
    std::int32_t bin;
    float weight;
  };
  /// The points of one slot in a frame, from points[begin] up to the next run's begin (the
  /// slot's generation detects a reset since).
  struct SlotRun {
    std::uint32_t slot;
    std::uint32_t generation;
    std::uint32_t begin;
  };
  /// A frame's binned points sorted by slot, and one run per slot with points, in slot order:
  /// the runs tile the points.
  struct Frame {
    std::vector<BinnedPoint> points;
    std::vector<SlotRun> runs;
    /// One past the last point of runs[k].
    [[nodiscard]] std::size_t run_end(std::size_t k) const noexcept {
      return k + 1 < runs.size() ? runs[k + 1].begin : points.size();
    }
  };

  /// Per-participant scratch: the slots it changed, and the bins of a cell being summarised.
  /// Each on cache lines of its own: the participants grow their vectors at the same time.
  struct alignas(64) Scratch {
    std::vector<std::uint32_t> dirty;
    std::vector<detail::BinCount> bins;
    std::vector<SlotRun> runs;           ///< add_frame(): the runs of the participant's slot range.
    std::vector<std::uint32_t> touched;  ///< add_frame(): its slots with new points, in order.
  };
  static constexpr std::uint32_t kNone = 0xFFFFFFFFU;
  /// A cell's entry index: position of the entry of bin base + j at pos[j] (kNoEntry when
  /// none), over a span of at most kMaxSpan bins; entries outside the span (rare: outliers far
  /// from the cell's other heights) are found by a linear search.
  struct BinIndex {
    std::int32_t base = 0;
    std::uint32_t span = 0;  ///< pos.size(), kept beside it (read on every lookup).
    std::vector<std::uint16_t> pos;
    void clear() noexcept {
      pos.clear();  // keeps its capacity
      span = 0;
    }
  };
  static constexpr std::uint16_t kNoEntry = 0xFFFFU;
  static constexpr std::int64_t kMaxSpan = 512;
  static constexpr std::int64_t kSpanMargin = 8;  ///< Bins added on each side when the span grows.

  /// Entry position of `bin` among the `size` entries at `entries` of slot s (kNone when absent);
  /// grows the index to cover `bin` when the span allows (rebuilt from those entries).
  std::uint32_t find_entry(std::size_t s,
                           std::int32_t bin,
                           const detail::HistogramEntry* entries,
                           std::size_t size);
  /// The index cell of `bin` in slot s, or nullptr outside its span.
  std::uint16_t* index_of(std::size_t s, std::int32_t bin) noexcept {
    BinIndex& x = index_[s];
    // One unsigned compare: bins below the base wrap around to huge offsets.
    const auto j = static_cast<std::uint64_t>(static_cast<std::int64_t>(bin) - x.base);
    return j < x.span ? x.pos.data() + j : nullptr;
  }

  /// Recomputes the summaries of slot s (n, c(n), bin range, low bin); `bins` is scratch.
  void update_summaries(std::uint32_t s, std::vector<detail::BinCount>& bins);
  /// detail::cell_low_bin() of slot s's entries (needs its min / max bin current): a walk up the
  /// bin index from the lowest bin when every entry lies in the index span (the common case);
  /// otherwise one pass over the entries first, sorting only those outside the span. `bins` is
  /// scratch.
  [[nodiscard]] std::int32_t low_bin_of(std::size_t s,
                                        double quantile,
                                        std::vector<detail::BinCount>& bins) const;

  /// Prefetches slot s's entries and bin index whole (up to kPrefetchLines cache lines each):
  /// its update touches them in no particular order.
  void prefetch_blocks(std::size_t s) const noexcept {
    constexpr std::size_t kLine = 64;
    constexpr std::size_t kPrefetchLines = 16;
    const auto* e = reinterpret_cast<const char*>(hist_[s].data());
    const std::size_t e_bytes = entry_count_[s] * sizeof(detail::HistogramEntry);
    for (std::size_t b = 0; b < std::min(e_bytes, kPrefetchLines * kLine); b += kLine) {
      detail::prefetch(e + b);
    }
    const auto* x = reinterpret_cast<const char*>(index_[s].pos.data());
    const std::size_t x_bytes = index_[s].pos.size() * sizeof(std::uint16_t);
    for (std::size_t b = 0; b < std::min(x_bytes, kPrefetchLines * kLine); b += kLine) {
      detail::prefetch(x + b);
    }
  }

  void mark_dirty(std::size_t s, std::vector<std::uint32_t>& dirty) {
    if (dirty_flag_[s] == 0U) {
      dirty_flag_[s] = 1U;
      dirty.push_back(static_cast<std::uint32_t>(s));
    }
  }

  /// Applies to slot s the removal of `n_out` expired points (none if the slot was reset since
  /// they were added, at generation `out_generation`) and then the addition of `n_in` points, in
  /// that order: entries found through the dense index, appended when new, swapped with the
  /// last when emptied (the same result as a linear search).
  /// kFewPoints: the branch-free form, for few points per cell and frame (see there).
  template <bool kFewPoints>
  void update_cell(std::size_t s,
                   const BinnedPoint* out,
                   std::size_t n_out,
                   std::uint32_t out_generation,
                   const BinnedPoint* in,
                   std::size_t n_in,
                   Scratch& sc);

  double bin_size_;
  DataWeighting weighting_;
  double tempering_count_;

  /// Per slot, the room for its entries; the first entry_count_[s] are live (a slot's room only
  /// grows, so refilling a slot does not allocate).
  std::vector<std::vector<detail::HistogramEntry>> hist_;
  std::vector<std::uint32_t> entry_count_;
  std::vector<double> weight_;  ///< n.
  std::vector<double> factor_;  ///< c(n).
  std::vector<std::int32_t> min_bin_, max_bin_;
  std::vector<std::uint32_t> generation_;  ///< Bumped on reset (invalidates frame records).
  std::vector<std::uint8_t> dirty_flag_;   ///< Listed in dirty_ (or a participant's list).
  // Running summaries kept by update_cell(), published by update_summaries(). While every weight a
  // cell received is an integer <= 2^24 (kExact unset below), every entry weight and every sum
  // of them is an exact integer, so the running total equals the sum in any order:
  // update_summaries() then takes it in O(1) instead of summing the entries (same bits).
  std::vector<double> total_;
  std::vector<std::uint64_t> points_;  ///< The sum of the entries' counts.
  std::vector<std::int32_t> run_min_, run_max_;
  std::vector<std::uint8_t> exactness_;             ///< kInexact | kRescanRange bits.
  static constexpr std::uint8_t kInexact = 1U;      ///< A non-integer (or huge) weight was added.
  static constexpr std::uint8_t kRescanRange = 2U;  ///< An extreme bin emptied: rescan min/max.
  double low_quantile_ = 0.0;                       ///< GroundGridParams::bound_quantile.
  std::vector<std::int32_t> low_bin_;   ///< Per slot, when low_quantile_ > 0 (see low_bins()).
  std::vector<std::uint32_t> dirty_;    ///< Slots changed since the last update_dirty().
  std::vector<std::uint32_t> changed_;  ///< The last update_dirty()'s slots.
  std::vector<Scratch> scratch_;
  std::vector<BinIndex> index_;  ///< Per slot.

  std::vector<Frame> ring_;    ///< horizon_frames frames (if > 0).
  std::size_t ring_head_ = 0;  ///< Oldest frame.
  std::size_t ring_count_ = 0;
  Frame expired_;  ///< add_frame(): the frame leaving the horizon (swapped out of the ring).
  Frame unkept_;   ///< add_frame() with horizon_frames 0: the new frame (not kept).

  // add_frame() scratch: per point slot / bin and weight, and the counting sort by slot: per
  // slot its count of new points and its start (read only for touched slots), and a bitmap of
  // the touched slots. slot_count_ and touched_bits_ are all zero outside add_frame().
  std::vector<std::uint32_t> point_slot_;
  std::vector<BinnedPoint> point_data_;
  std::vector<std::uint32_t> slot_count_;
  std::vector<std::uint32_t> slot_start_;
  std::vector<std::uint64_t> touched_bits_;
  std::vector<std::uint32_t> range_total_;  ///< Points per participant's slot range (prefix).
};

// ---- definitions ------------------------------------------------------------------------

inline std::uint32_t CellHistograms::find_entry(std::size_t s,
                                                std::int32_t bin,
                                                const detail::HistogramEntry* entries,
                                                std::size_t size) {
  if (const std::uint16_t* p = index_of(s, bin)) return *p == kNoEntry ? kNone : *p;
  // Outside the span: grow it to cover `bin` if it stays within kMaxSpan, and rebuild.
  BinIndex& x = index_[s];
  const std::int64_t b = bin;
  const std::int64_t lo =
      x.pos.empty() ? b - kSpanMargin : std::min<std::int64_t>(x.base, b - kSpanMargin);
  const std::int64_t hi =
      x.pos.empty() ? b + kSpanMargin + 1
                    : std::max<std::int64_t>(x.base + static_cast<std::int64_t>(x.pos.size()),
                                             b + kSpanMargin + 1);
  if (hi - lo <= kMaxSpan && size < kNoEntry && lo > std::numeric_limits<std::int32_t>::min() / 2 &&
      hi < std::numeric_limits<std::int32_t>::max() / 2) {
    x.base = static_cast<std::int32_t>(lo);
    x.pos.assign(static_cast<std::size_t>(hi - lo), kNoEntry);
    x.span = static_cast<std::uint32_t>(hi - lo);
    std::uint32_t found = kNone;
    for (std::size_t i = 0; i < size; ++i) {
      if (std::uint16_t* p = index_of(s, entries[i].bin)) *p = static_cast<std::uint16_t>(i);
      if (entries[i].bin == bin) found = static_cast<std::uint32_t>(i);
    }
    return found;
  }
  for (std::size_t i = 0; i < size; ++i) {
    if (entries[i].bin == bin) return static_cast<std::uint32_t>(i);
  }
  return kNone;
}

template <bool kFewPoints>
void CellHistograms::update_cell(std::size_t s,
                                 const BinnedPoint* out,
                                 std::size_t n_out,
                                 std::uint32_t out_generation,
                                 const BinnedPoint* in,
                                 std::size_t n_in,
                                 Scratch& sc) {
  if (generation_[s] != out_generation) n_out = 0;  // the cell was reset since
  // hist_[s] is the slot's room; its first entry_count_[s] entries are live (a slot's room is
  // kept, so it grows rarely: doubled when an added point finds it full).
  std::vector<detail::HistogramEntry>& room = hist_[s];
  std::size_t size = entry_count_[s];
  detail::HistogramEntry* ent = room.data();
  // Invariant of index_[s]: every entry whose bin is inside the span has its position there.
  // The index in locals (reloaded when find_entry() rebuilds it), so that the stores below need
  // not reload it; index_at() is index_of() on them.
  BinIndex& x = index_[s];
  std::uint16_t* pos = x.pos.data();
  std::int64_t base = x.base;
  std::uint64_t span = x.span;
  const auto reload = [&] {
    pos = x.pos.data();
    base = x.base;
    span = x.span;
  };
  const auto index_at = [&](std::int32_t bin) -> std::uint16_t* {
    const auto j = static_cast<std::uint64_t>(static_cast<std::int64_t>(bin) - base);
    return j < span ? pos + j : nullptr;
  };
  const auto lookup = [&](std::int32_t bin) -> std::uint32_t {
    if (const std::uint16_t* p = index_at(bin)) return *p == kNoEntry ? kNone : *p;
    const std::uint32_t found = find_entry(s, bin, ent, size);
    reload();
    return found;
  };
  const auto make_room = [&] {  // room for one more entry
    if (size == room.size()) {
      room.resize(std::max<std::size_t>(2 * room.size(), 1U));
      ent = room.data();
    }
  };
  // The running summaries in locals (stored back once: the same operations in the same order).
  double total = total_[s];
  std::uint64_t points = points_[s];
  std::int32_t run_min = run_min_[s];
  std::int32_t run_max = run_max_[s];
  std::uint32_t exactness = exactness_[s];
  bool changed = false;
  // With few points per cell and frame, whether a bin empties or is new is unpredictable, so
  // both loops then choose by arithmetic instead of branches: an emptied entry is overwritten by
  // the last one (itself when it is the last); a new bin is written provisionally one past the
  // end. With many, bins mostly exist and stay, and the loops branch on that. Either way the
  // arrangement is that of "swap with the last and pop; append when new".
  for (std::size_t k = 0; k < n_out; ++k) {
    const std::int32_t bin = out[k].bin;
    const auto w = static_cast<double>(out[k].weight);
    const std::uint32_t i = lookup(bin);
    if (i == kNone) continue;  // not there (cannot happen within one generation)
    changed = true;
    total -= w;
    --points;
    detail::HistogramEntry& e = ent[i];
    const std::uint32_t count = e.count - 1U;
    e.count = count;
    e.weight -= w;  // discarded when the entry empties
    if constexpr (!kFewPoints) {
      if (count != 0U) continue;
    }
    const std::size_t emptied = count == 0U ? 1U : 0U;
    const std::size_t last = size - 1;
    const detail::HistogramEntry moved = ent[i + (last - i) * emptied];  // e when not emptied
    ent[i] = moved;
    size -= emptied;
    const std::size_t extreme = (bin == run_min) | (bin == run_max);
    exactness |= static_cast<std::uint32_t>((emptied & extreme) * kRescanRange);
    // The entry now at i (if any) points to i; then the removed bin points to none when it
    // emptied (when i was the last both are the same bin).
    if (std::uint16_t* p = index_at(moved.bin); p != nullptr && i < size) {
      *p = static_cast<std::uint16_t>(i);
    }
    if (std::uint16_t* p = index_at(bin)) {
      *p = static_cast<std::uint16_t>(*p | (kNoEntry * emptied));
    }
  }
  changed = changed || n_in > 0;
  for (std::size_t k = 0; k < n_in; ++k) {
    const std::int32_t bin = in[k].bin;
    const auto w = static_cast<double>(in[k].weight);
    // Integral and <= 2^24 (w > 0 here; the cast is taken only within range; no libm floor).
    if (!(w <= 16777216.0 && w == static_cast<double>(static_cast<std::int32_t>(w)))) {
      exactness |= kInexact;
    }
    total += w;
    ++points;
    run_min = std::min(run_min, bin);
    run_max = std::max(run_max, bin);
    const std::uint32_t found = lookup(bin);
    make_room();
    if constexpr (!kFewPoints) {
      if (found != kNone) {
        ++ent[found].count;
        ent[found].weight += w;
        continue;
      }
    }
    const std::size_t is_new = found == kNone ? 1U : 0U;
    const std::size_t i = found + (size - found) * is_new;  // size when new (modular)
    ent[size] = {bin, 0U, 0.0};  // provisional: kept only when the bin is new
    ++ent[i].count;
    ent[i].weight += w;  // 0 + w = w for a new bin
    size += is_new;
    if (i >= kNoEntry) {
      x.clear();  // positions no longer fit: linear search from now on
      reload();
      continue;
    }
    if (std::uint16_t* p = index_at(bin)) *p = static_cast<std::uint16_t>(i);
  }
  entry_count_[s] = static_cast<std::uint32_t>(size);
  total_[s] = total;
  points_[s] = points;
  run_min_[s] = run_min;
  run_max_[s] = run_max;
  exactness_[s] = static_cast<std::uint8_t>(exactness);
  if (changed) {
    mark_dirty(s, sc.dirty);
    update_summaries(static_cast<std::uint32_t>(s), sc.bins);  // its blocks are in cache now
  }
}

template <typename Source>
std::size_t CellHistograms::add_frame(const Source& world_points,
                                      const RollingWindow& window,
                                      detail::Workers& workers) {
  traits::require_point_source<Source>();
  // 1. Slot, bin and weight of every point (in parallel over points: the source is only read).
  const std::size_t n = traits::size(world_points);
  if (n >= kNoSlot) throw std::invalid_argument("GroundGrid::add_frame: too many points");
  point_slot_.resize(n);
  point_data_.resize(n);
  const double bin = bin_size_;
  const std::int64_t cols = window.cols();
  const std::int64_t rows = window.rows();
  constexpr double kMaxBin = 1073741824.0;  // 2^30: heights beyond +-2^30 bins are dropped
  workers.for_each(n, [&](std::size_t i) {
    point_slot_[i] = kNoSlot;
    const Eigen::Vector3d p = traits::point(world_points, i);
    if (!p.allFinite()) return;
    const double w = traits::weight(world_points, i);
    if (!(w > 0.0) || !std::isfinite(w)) return;
    std::int64_t lc = 0;
    std::int64_t lr = 0;
    if (!window.local_cell_of(p.x(), p.y(), lc, lr)) return;
    if (lc < 0 || lr < 0 || lc >= cols || lr >= rows) return;
    const double zb = p.z() / bin;
    if (!(std::abs(zb) < kMaxBin)) return;
    const std::int64_t zbin = detail::floor_to_int(zb);
    point_slot_[i] =
        static_cast<std::uint32_t>(window.row_slot_base(static_cast<std::size_t>(lr)) +
                                   window.col_slot_offset(static_cast<std::size_t>(lc)));
    point_data_[i] = {static_cast<std::int32_t>(zbin), static_cast<float>(w)};
  });
  // 2. Stable counting sort by slot, over the slots the frame touches (for a frame of few
  // points O(points + touched slots + cells / 64): a large window costs in proportion to the
  // area seen). Cells are then filled in storage order. Each participant owns a contiguous slot
  // range (whole cache lines of the touched-slot bitmap, so that none shares one) and counts
  // and scatters only the points of that range (reading every point's slot), so the sort runs
  // in parallel without merging and its output does not depend on the thread count.
  const std::size_t cells = hist_.size();
  if (slot_count_.size() != cells) {
    slot_count_.assign(cells, 0U);
    slot_start_.resize(cells);
    touched_bits_.assign((cells + 63) / 64, 0U);
  }
  const auto parts = static_cast<std::size_t>(workers.size());
  constexpr std::size_t kLineSlots = 512;  // slots per cache line of the bitmap (8 words)
  const auto slot_range = [&](int t) {
    const detail::Range lines =
        detail::split_range((cells + kLineSlots - 1) / kLineSlots, workers.size(), t);
    return detail::Range{std::min(kLineSlots * lines.begin, cells),
                         std::min(kLineSlots * lines.end, cells)};
  };
  range_total_.assign(parts + 1, 0U);
  // Few points for the window (fewer than one per 8 slots): the touched slots are read off a
  // bitmap (one word per 64 slots); else off the counts themselves. The same list either way.
  const bool sparse = 8 * n < cells;
  workers.run([&](int t) {
    const detail::Range range = slot_range(t);
    Scratch& sc = scratch_[static_cast<std::size_t>(t)];
    sc.touched.clear();
    if (sparse) {
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t s = point_slot_[i];
        if (s >= range.begin && s < range.end && slot_count_[s]++ == 0U) {  // never kNoSlot
          touched_bits_[s / 64] |= std::uint64_t{1} << (s % 64);
        }
      }
      for (std::size_t w = range.begin / 64; w < (range.end + 63) / 64; ++w) {
        for (std::uint64_t bits = touched_bits_[w]; bits != 0U; bits &= bits - 1U) {
          sc.touched.push_back(static_cast<std::uint32_t>(64 * w + detail::lowest_set_bit(bits)));
        }
        touched_bits_[w] = 0U;
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t s = point_slot_[i];
        if (s >= range.begin && s < range.end) ++slot_count_[s];
      }
      for (std::size_t s = range.begin; s < range.end; ++s) {
        if (slot_count_[s] != 0U) sc.touched.push_back(static_cast<std::uint32_t>(s));
      }
    }
    // Each touched slot's start, relative to the range's first point.
    std::uint32_t total = 0;
    for (const std::uint32_t s : sc.touched) {
      slot_start_[s] = total;
      total += slot_count_[s];
    }
    range_total_[static_cast<std::size_t>(t) + 1] = total;
  });
  for (std::size_t t = 0; t < parts; ++t) range_total_[t + 1] += range_total_[t];
  const std::size_t binned = range_total_[parts];
  // The frame that leaves the horizon is swapped out of the ring, and the new one takes its
  // place (or that of the next free frame): no copies, for any horizon.
  bool expiring = false;
  Frame* frame = &unkept_;
  if (!ring_.empty()) {
    if (ring_count_ == ring_.size()) {
      std::swap(expired_, ring_[ring_head_]);
      expiring = true;
      ring_head_ = (ring_head_ + 1) % ring_.size();
      --ring_count_;
    }
    frame = &ring_[(ring_head_ + ring_count_) % ring_.size()];
    ++ring_count_;
  }
  frame->points.resize(binned);
  workers.run([&](int t) {
    const detail::Range range = slot_range(t);
    const std::uint32_t offset = range_total_[static_cast<std::size_t>(t)];
    // slot_start_[s], the relative start of slot s, used as its cursor, ends as its relative end.
    BinnedPoint* sorted = frame->points.data() + offset;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t s = point_slot_[i];
      if (s >= range.begin && s < range.end) sorted[slot_start_[s]++] = point_data_[i];
    }
  });
  // 3. Expire the oldest frame, then add the new points; each participant handles its slot
  // range, the slots that lose or gain points in slot order (the expired frame's runs merged
  // with the touched slots), so every cell sees the same sequence of operations for any thread
  // count. Each participant lists the runs of its slots; they are joined in slot order after.
  workers.run([&](int t) {
    const detail::Range range = slot_range(t);
    const std::uint32_t offset = range_total_[static_cast<std::size_t>(t)];
    Scratch& sc = scratch_[static_cast<std::size_t>(t)];
    sc.dirty.clear();
    sc.runs.clear();
    const SlotRun* out = nullptr;
    const SlotRun* out_end = nullptr;
    if (expiring) {
      const auto by_slot = [](const SlotRun& r, std::size_t s) {
        return r.slot < s;
      };
      const auto b =
          std::lower_bound(expired_.runs.begin(), expired_.runs.end(), range.begin, by_slot);
      const auto e = std::lower_bound(b, expired_.runs.end(), range.end, by_slot);
      out = expired_.runs.data() + (b - expired_.runs.begin());
      out_end = expired_.runs.data() + (e - expired_.runs.begin());
    }
    const std::uint32_t* in = sc.touched.data();
    const std::uint32_t* in_end = in + sc.touched.size();
    constexpr std::ptrdiff_t kAhead = 4;  // slots of each list whose blocks are prefetched ahead
    while (in != in_end || out != out_end) {
      const std::uint32_t s_in = in != in_end ? *in : kNoSlot;
      const std::uint32_t s_out = out != out_end ? out->slot : kNoSlot;
      const std::uint32_t s = std::min(s_in, s_out);
      const BinnedPoint* out_points = nullptr;
      std::size_t n_out = 0;
      std::uint32_t out_generation = 0U;
      if (s == s_out) {
        if (out_end - out > kAhead) prefetch_blocks(out[kAhead].slot);
        const auto run = static_cast<std::size_t>(out - expired_.runs.data());
        out_points = expired_.points.data() + out->begin;
        n_out = expired_.run_end(run) - out->begin;
        out_generation = out->generation;
        ++out;
      }
      std::uint32_t k0 = 0;
      std::uint32_t n_in = 0;
      if (s == s_in) {
        if (in_end - in > kAhead) prefetch_blocks(in[kAhead]);
        n_in = slot_count_[s];
        slot_count_[s] = 0U;  // all zero again once the frame is added
        k0 = offset + slot_start_[s] - n_in;
        ++in;
      }
      const BinnedPoint* in_points = frame->points.data() + k0;
      constexpr std::size_t kFew = 16;  // points in and out below which bins change unpredictably
      if (n_out + n_in < kFew) {
        update_cell<true>(s, out_points, n_out, out_generation, in_points, n_in, sc);
      } else {
        update_cell<false>(s, out_points, n_out, out_generation, in_points, n_in, sc);
      }
      if (n_in > 0) sc.runs.push_back({s, generation_[s], k0});
    }
  });
  frame->runs.clear();
  for (const Scratch& sc : scratch_) {
    frame->runs.insert(frame->runs.end(), sc.runs.begin(), sc.runs.end());
  }
  for (const Scratch& sc : scratch_) dirty_.insert(dirty_.end(), sc.dirty.begin(), sc.dirty.end());
  return binned;
}

inline void CellHistograms::update_summaries(std::uint32_t s, std::vector<detail::BinCount>& bins) {
  const Entries entries = this->entries(s);
  if (entries.empty()) {  // every point expired: start afresh
    total_[s] = 0.0;
    points_[s] = 0U;
    run_min_[s] = kEmptyMin;
    run_max_[s] = kEmptyMax;
    exactness_[s] = 0U;
  }
  if ((exactness_[s] & kRescanRange) != 0U || (exactness_[s] & kInexact) != 0U) {
    double w = 0.0;
    std::int32_t lo = kEmptyMin;
    std::int32_t hi = kEmptyMax;
    for (const detail::HistogramEntry& e : entries) {
      w += e.weight;
      lo = std::min(lo, e.bin);
      hi = std::max(hi, e.bin);
    }
    run_min_[s] = lo;
    run_max_[s] = hi;
    exactness_[s] = static_cast<std::uint8_t>(exactness_[s] & ~kRescanRange);
    if ((exactness_[s] & kInexact) != 0U) total_[s] = w;  // the sum in entry order
  }
  weight_[s] = total_[s];
  min_bin_[s] = run_min_[s];
  max_bin_[s] = run_max_[s];
  factor_[s] = entries.empty() ? 0.0 : data_weight(weighting_, total_[s], tempering_count_);
  if (!low_bin_.empty()) {
    bins.clear();
    low_bin_[s] = low_bin_of(s, low_quantile_, bins);
  }
}

inline std::int32_t CellHistograms::low_bin_of(std::size_t s,
                                               double quantile,
                                               std::vector<detail::BinCount>& bins) const {
  const Entries entries = this->entries(s);
  const BinIndex& x = index_[s];
  bins.clear();
  if (entries.empty()) return kEmptyMin;
  if (x.pos.empty()) {
    for (const detail::HistogramEntry& e : entries) bins.push_back({e.bin, e.count});
    return detail::cell_low_bin(bins.data(), bins.data() + bins.size(), quantile);
  }
  const std::int64_t span_end =
      static_cast<std::int64_t>(x.base) + static_cast<std::int64_t>(x.pos.size());
  if (min_bin_[s] >= x.base && max_bin_[s] < span_end) {  // every entry in the span: walk it
    const double skip = std::max(quantile * static_cast<double>(points_[s]), 1.0);
    double below = 0.0;
    // Empty index cells add 0 (a select, not a branch: they alternate unpredictably).
    for (auto j = static_cast<std::size_t>(min_bin_[s] - x.base); j < x.pos.size(); ++j) {
      const std::uint16_t p = x.pos[j];
      const bool has = p != kNoEntry;
      below += has ? entries[has ? p : 0U].count : 0U;
      if (below > skip) return static_cast<std::int32_t>(x.base + static_cast<std::int64_t>(j));
    }
    return max_bin_[s];
  }
  double n = 0.0;
  for (const detail::HistogramEntry& e : entries) {
    n += e.count;
    if (e.bin < x.base || e.bin >= span_end) bins.push_back({e.bin, e.count});
  }
  const double skip = std::max(quantile * n, 1.0);
  std::sort(bins.begin(), bins.end(),
            [](const detail::BinCount& a, const detail::BinCount& b) { return a.bin < b.bin; });
  double below = 0.0;
  std::size_t k = 0;
  const auto take_outside = [&] {  // adds the next outside bin; true when it qualifies
    const std::int32_t bin = bins[k].bin;
    for (; k < bins.size() && bins[k].bin == bin; ++k) below += bins[k].count;
    return below > skip;
  };
  while (k < bins.size() && bins[k].bin < x.base) {
    const std::int32_t bin = bins[k].bin;
    if (take_outside()) return bin;
  }
  for (std::size_t j = 0; j < x.pos.size(); ++j) {
    if (x.pos[j] == kNoEntry) continue;
    below += entries[x.pos[j]].count;
    if (below > skip) return static_cast<std::int32_t>(x.base + static_cast<std::int64_t>(j));
  }
  while (k < bins.size()) {
    const std::int32_t bin = bins[k].bin;
    if (take_outside()) return bin;
  }
  return max_bin_[s];  // no bin qualifies (n = 1): the highest
}

inline const std::vector<std::uint32_t>& CellHistograms::update_dirty(const RollingWindow& window,
                                                                      detail::Workers& workers,
                                                                      GlobalRect& changed_box) {
  (void)workers;  // add_frame() computed the summaries, cell by cell
  for (const std::uint32_t s : dirty_) dirty_flag_[s] = 0U;
  changed_box = GlobalRect{};
  if (!dirty_.empty()) {
    changed_box = {
        std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min(),
        std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min()};
    for (const std::uint32_t s : dirty_) {
      const GlobalCell g = window.cell_in_slot(s);
      changed_box.c0 = std::min(changed_box.c0, g.col);
      changed_box.c1 = std::max(changed_box.c1, g.col + 1);
      changed_box.r0 = std::min(changed_box.r0, g.row);
      changed_box.r1 = std::max(changed_box.r1, g.row + 1);
    }
  }
  changed_.swap(dirty_);
  dirty_.clear();
  return changed_;
}

inline std::size_t CellHistograms::memory_bytes() const noexcept {
  const auto bytes = [](const auto& v) {
    return v.capacity() * sizeof(v[0]);
  };
  std::size_t total = bytes(hist_) + bytes(entry_count_) + bytes(weight_) + bytes(factor_) +
                      bytes(min_bin_) + bytes(max_bin_) + bytes(generation_) + bytes(dirty_flag_) +
                      bytes(dirty_) + bytes(changed_) + bytes(scratch_) + bytes(ring_) +
                      bytes(point_slot_) + bytes(point_data_) + bytes(slot_count_) +
                      bytes(slot_start_) + bytes(touched_bits_) + bytes(range_total_) +
                      bytes(total_) + bytes(points_) + bytes(run_min_) + bytes(run_max_) +
                      bytes(exactness_) + bytes(low_bin_);
  for (const Scratch& sc : scratch_) {
    total += bytes(sc.dirty) + bytes(sc.bins) + bytes(sc.runs) + bytes(sc.touched);
  }
  total += bytes(index_);
  for (const BinIndex& x : index_) total += bytes(x.pos);
  for (const auto& e : hist_) total += bytes(e);
  for (const Frame* f : {&expired_, &unkept_}) total += bytes(f->points) + bytes(f->runs);
  for (const Frame& f : ring_) total += bytes(f.points) + bytes(f.runs);
  return total;
}

}  // namespace undergrowth

// add_frame() for std::vector<Eigen::Vector3d> (the grid's and the tests' common cloud) is
// compiled into the undergrowth library (src/core): link undergrowth::undergrowth, or define
// UNDERGROWTH_HEADER_ONLY to instantiate it from this header instead.
#ifndef UNDERGROWTH_HEADER_ONLY
#include "undergrowth/traits/eigen.hpp"
namespace undergrowth {
extern template std::size_t CellHistograms::add_frame(const std::vector<Eigen::Vector3d>&,
                                                      const RollingWindow&,
                                                      detail::Workers&);
}  // namespace undergrowth
#endif
