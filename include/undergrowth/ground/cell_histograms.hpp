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
/// points of the frame that leaves the horizon and adds the new ones. Cells whose histogram
/// changed are listed until update_dirty() recomputes their summaries (total weight n, c(n),
/// lowest and highest bin).
///
/// Entries of a cell are kept in insertion order (a removed entry takes the last one's place):
/// the data term sums them in that order, so maps do not depend on how the storage is laid out.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/random.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground_conditional.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/traits/point_source.hpp"

namespace undergrowth {

class CellHistograms {
 public:
  /// Histograms of `cells` storage slots, all empty. Uses bin_size, horizon_frames, weighting,
  /// tempering_count and threads of `params` (validated by the caller).
  CellHistograms(const GroundGridParams& params, std::size_t cells)
      : bin_size_(params.bin_size),
        weighting_(params.weighting),
        tempering_count_(params.tempering_count),
        hist_(cells),
        weight_(cells, 0.0),
        factor_(cells, 0.0),
        min_bin_(cells, kEmptyMin),
        max_bin_(cells, kEmptyMax),
        generation_(cells, 0U),
        dirty_flag_(cells, 0U),
        thread_dirty_(static_cast<std::size_t>(params.threads)) {
    if (params.horizon_frames > 0) ring_.resize(static_cast<std::size_t>(params.horizon_frames));
  }

  [[nodiscard]] std::size_t size() const noexcept { return hist_.size(); }

  /// Empties slot s (a cell entered the window); points of it still in the frame ring are
  /// ignored when they expire. A pending update_dirty() of s still runs (and finds it empty).
  void reset(std::size_t s) {
    hist_[s].clear();  // keeps its capacity: no reallocation when the slot fills again
    weight_[s] = 0.0;
    factor_[s] = 0.0;
    min_bin_[s] = kEmptyMin;
    max_bin_[s] = kEmptyMax;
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

  /// Recomputes n, c(n) and the bin range of every cell changed since the last call. Returns
  /// the changed slots (valid until the next add_frame() / update_dirty()); `changed_box` gets
  /// their global bounding rectangle (empty when none).
  const std::vector<std::uint32_t>& update_dirty(const RollingWindow& window,
                                                 detail::Workers& workers,
                                                 GlobalRect& changed_box);

  // ---- per slot ----------------------------------------------------------------------------
  [[nodiscard]] bool empty(std::size_t s) const noexcept { return hist_[s].empty(); }
  /// The cell's data for the conditional (summaries as of the last update_dirty()).
  [[nodiscard]] CellData data(std::size_t s) const noexcept {
    const std::vector<detail::HistogramEntry>& e = hist_[s];
    return {e.data(), e.size(), weight_[s], factor_[s], min_bin_[s], max_bin_[s]};
  }
  [[nodiscard]] const std::vector<detail::HistogramEntry>& entries(std::size_t s) const noexcept {
    return hist_[s];
  }
  /// Sum of the point weights of slot s (as of the last update_dirty()).
  [[nodiscard]] double weight(std::size_t s) const noexcept { return weight_[s]; }
  /// Lowest / highest non-empty bin of each slot; INT32_MAX / INT32_MIN for an empty one.
  [[nodiscard]] const std::vector<std::int32_t>& min_bins() const noexcept { return min_bin_; }
  [[nodiscard]] const std::vector<std::int32_t>& max_bins() const noexcept { return max_bin_; }
  /// Hint that slot s's entries will be read soon.
  void prefetch(std::size_t s) const noexcept { detail::prefetch(hist_[s].data()); }

  /// Bytes held (arrays, entries, frame ring and scratch), capacities included.
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  static constexpr std::uint32_t kNoSlot = 0xFFFFFFFFU;
  static constexpr std::int32_t kEmptyMin = std::numeric_limits<std::int32_t>::max();
  static constexpr std::int32_t kEmptyMax = std::numeric_limits<std::int32_t>::min();
  /// One binned point of a frame in the ring (its slot's generation detects a reset).
  struct FrameRecord {
    std::uint32_t slot;
    std::uint32_t generation;
    std::int32_t bin;
    float weight;
  };

  void add_point(std::size_t s, std::int32_t bin, float weight, std::vector<std::uint32_t>& dirty);
  void remove_point(std::size_t s,
                    std::int32_t bin,
                    float weight,
                    std::vector<std::uint32_t>& dirty);
  void mark_dirty(std::size_t s, std::vector<std::uint32_t>& dirty) {
    if (dirty_flag_[s] == 0U) {
      dirty_flag_[s] = 1U;
      dirty.push_back(static_cast<std::uint32_t>(s));
    }
  }

  double bin_size_;
  DataWeighting weighting_;
  double tempering_count_;

  std::vector<std::vector<detail::HistogramEntry>> hist_;
  std::vector<double> weight_;  ///< n.
  std::vector<double> factor_;  ///< c(n).
  std::vector<std::int32_t> min_bin_, max_bin_;
  std::vector<std::uint32_t> generation_;  ///< Bumped on reset (invalidates frame records).
  std::vector<std::uint8_t> dirty_flag_;   ///< Listed in dirty_ (or a participant's list).
  std::vector<std::uint32_t> dirty_;       ///< Slots changed since the last update_dirty().
  std::vector<std::uint32_t> changed_;     ///< The last update_dirty()'s slots.
  std::vector<std::vector<std::uint32_t>> thread_dirty_;

  std::vector<std::vector<FrameRecord>> ring_;  ///< horizon_frames frames (if > 0).
  std::size_t ring_head_ = 0;                   ///< Oldest frame.
  std::size_t ring_count_ = 0;

  // add_frame() scratch: per point slot / bin / weight, and the counting sort by slot.
  std::vector<std::uint32_t> point_slot_;
  std::vector<std::int32_t> point_bin_;
  std::vector<float> point_weight_;
  std::vector<std::uint32_t> slot_start_;
  std::vector<std::uint32_t> range_total_;  ///< Points per participant's slot range (prefix).
  std::vector<std::uint32_t> order_;
};

// ---- definitions ------------------------------------------------------------------------

inline void CellHistograms::add_point(std::size_t s,
                                      std::int32_t bin,
                                      float weight,
                                      std::vector<std::uint32_t>& dirty) {
  std::vector<detail::HistogramEntry>& entries = hist_[s];
  for (detail::HistogramEntry& e : entries) {
    if (e.bin == bin) {
      ++e.count;
      e.weight += static_cast<double>(weight);
      mark_dirty(s, dirty);
      return;
    }
  }
  entries.push_back({bin, 1U, static_cast<double>(weight)});
  mark_dirty(s, dirty);
}

inline void CellHistograms::remove_point(std::size_t s,
                                         std::int32_t bin,
                                         float weight,
                                         std::vector<std::uint32_t>& dirty) {
  std::vector<detail::HistogramEntry>& entries = hist_[s];
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].bin != bin) continue;
    if (--entries[i].count == 0U) {
      entries[i] = entries.back();
      entries.pop_back();
    } else {
      entries[i].weight -= static_cast<double>(weight);
    }
    mark_dirty(s, dirty);
    return;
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
  point_bin_.resize(n);
  point_weight_.resize(n);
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
    point_slot_[i] =
        static_cast<std::uint32_t>(window.row_slot_base(static_cast<std::size_t>(lr)) +
                                   window.col_slot_offset(static_cast<std::size_t>(lc)));
    point_bin_[i] = static_cast<std::int32_t>(detail::floor_to_int(zb));
    point_weight_[i] = static_cast<float>(w);
  });
  // 2. Stable counting sort by slot: cells are then filled in storage order (cache friendly)
  // and each participant owns a contiguous slot range. Each participant counts and scatters
  // only the points of its own slot range (reading every point's slot), so the sort runs in
  // parallel without merging and its output does not depend on the thread count.
  const std::size_t cells = hist_.size();
  slot_start_.resize(cells + 1);
  const auto parts = static_cast<std::size_t>(workers.size());
  range_total_.assign(parts + 1, 0U);
  workers.for_ranges(cells, [&](std::size_t s0, std::size_t s1, int t) {
    for (std::size_t s = s0; s < s1; ++s) slot_start_[s + 1] = 0U;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t s = point_slot_[i];
      if (s >= s0 && s < s1) ++slot_start_[s + 1];
    }
    std::uint32_t total = 0;  // exclusive prefix within the range, relative to its start
    for (std::size_t s = s0; s < s1; ++s) {
      const std::uint32_t k = slot_start_[s + 1];
      slot_start_[s + 1] = total;
      total += k;
    }
    range_total_[static_cast<std::size_t>(t) + 1] = total;
  });
  for (std::size_t t = 0; t < parts; ++t) range_total_[t + 1] += range_total_[t];
  const std::size_t binned = range_total_[parts];
  order_.resize(binned);
  workers.for_ranges(cells, [&](std::size_t s0, std::size_t s1, int t) {
    const std::uint32_t offset = range_total_[static_cast<std::size_t>(t)];
    // slot_start_[s + 1] holds the relative start of slot s: used as its cursor, it ends as the
    // relative end of s = the start of s + 1; then the range's starts are made absolute.
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t s = point_slot_[i];
      if (s >= s0 && s < s1) order_[offset + slot_start_[s + 1]++] = static_cast<std::uint32_t>(i);
    }
    for (std::size_t s = s0 + 1; s <= s1; ++s) slot_start_[s] += offset;
    if (t == 0) slot_start_[0] = 0U;
  });
  // 3. Expire the oldest frame (its records are in slot order), then add the new points; each
  // participant handles a contiguous range of slots, so every cell sees the same sequence of
  // operations for any thread count.
  const std::vector<FrameRecord>* expired = nullptr;
  std::vector<FrameRecord>* records = nullptr;
  if (!ring_.empty()) {
    if (ring_count_ == ring_.size()) {
      expired = &ring_[ring_head_];
      ring_head_ = (ring_head_ + 1) % ring_.size();
      --ring_count_;
    }
    records = &ring_[(ring_head_ + ring_count_) % ring_.size()];
    ++ring_count_;
  }
  // The frame that expires and the new one may share the vector (horizon 1): copy it first.
  std::vector<FrameRecord> expired_copy;
  if (expired != nullptr && expired == records) {
    expired_copy = *expired;
    expired = &expired_copy;
  }
  if (records != nullptr) records->resize(binned);
  workers.for_ranges(cells, [&](std::size_t s0, std::size_t s1, int t) {
    std::vector<std::uint32_t>& dirty = thread_dirty_[static_cast<std::size_t>(t)];
    dirty.clear();
    if (expired != nullptr) {
      const auto by_slot = [](const FrameRecord& r, std::size_t s) {
        return r.slot < s;
      };
      const auto b = std::lower_bound(expired->begin(), expired->end(), s0, by_slot);
      const auto e = std::lower_bound(b, expired->end(), s1, by_slot);
      for (auto r = b; r != e; ++r) {
        if (generation_[r->slot] == r->generation) remove_point(r->slot, r->bin, r->weight, dirty);
      }
    }
    for (std::size_t k = slot_start_[s0]; k < slot_start_[s1]; ++k) {
      const std::uint32_t i = order_[k];
      const std::uint32_t s = point_slot_[i];
      add_point(s, point_bin_[i], point_weight_[i], dirty);
      if (records != nullptr) (*records)[k] = {s, generation_[s], point_bin_[i], point_weight_[i]};
    }
  });
  for (const std::vector<std::uint32_t>& d : thread_dirty_)
    dirty_.insert(dirty_.end(), d.begin(), d.end());
  return binned;
}

inline const std::vector<std::uint32_t>& CellHistograms::update_dirty(const RollingWindow& window,
                                                                      detail::Workers& workers,
                                                                      GlobalRect& changed_box) {
  workers.for_each(dirty_.size(), [&](std::size_t k) {
    const std::uint32_t s = dirty_[k];
    double w = 0.0;
    std::int32_t lo = kEmptyMin;
    std::int32_t hi = kEmptyMax;
    for (const detail::HistogramEntry& e : hist_[s]) {
      w += e.weight;
      lo = std::min(lo, e.bin);
      hi = std::max(hi, e.bin);
    }
    weight_[s] = w;
    min_bin_[s] = lo;
    max_bin_[s] = hi;
    factor_[s] = hist_[s].empty() ? 0.0 : data_weight(weighting_, w, tempering_count_);
    dirty_flag_[s] = 0U;
  });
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
  std::size_t total = bytes(hist_) + bytes(weight_) + bytes(factor_) + bytes(min_bin_) +
                      bytes(max_bin_) + bytes(generation_) + bytes(dirty_flag_) + bytes(dirty_) +
                      bytes(changed_) + bytes(thread_dirty_) + bytes(ring_) + bytes(point_slot_) +
                      bytes(point_bin_) + bytes(point_weight_) + bytes(slot_start_) +
                      bytes(range_total_) + bytes(order_);
  for (const auto& d : thread_dirty_) total += bytes(d);
  for (const auto& e : hist_) total += bytes(e);
  for (const auto& f : ring_) total += bytes(f);
  return total;
}

}  // namespace undergrowth
