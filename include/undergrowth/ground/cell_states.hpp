// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// CellStates: each window cell's state (see CellState) and its height bounds [lo, hi], with the
/// regional refresh that keeps them current as data arrives, expires and scrolls.
///
/// Bounds of a cell with observations: [low bin - bound_below, highest bin + 1 + bound_above]
/// (bin edges, world z [m]) over the cells within bound_radius (Chebyshev, inside the window);
/// of a cell without: the same over bridge_radius. A cell without data of its own is bridged only
/// when it has data within bridge_radius, and, with GroundGridParams::bridge_between_data, when it
/// lies in a gap at most 2 bridge_radius - 1 cells wide between data on two opposite sides, along
/// its row, column or a diagonal (see bridge_steps()): filled in between data, never extrapolated
/// past the edge of the data. The low bin is the lowest bin when
/// bound_quantile is 0 (the paper's bounds); otherwise the robust low of
/// GroundGridParams::bound_quantile: detail::neighbourhood_low_bin() of the cells' own low bins
/// (CellHistograms::low_bins()). A cell's bounds and state depend only on the own data of the
/// cells within R = max(bound_radius, bridge_radius, or 2 bridge_radius with bridge_between_data),
/// so refresh() recomputes only the changed
/// cells' rectangles dilated by R (the same result as recomputing all), and of those only the
/// part within R of the live box (cells with data or a state, see live_): elsewhere nothing can
/// change, which keeps a scroll of a large window in proportion to the area that has data.
///
/// State transitions (refresh() applies them to the chains: a frozen cell keeps its estimate,
/// a pending or unknown one loses its state, a sampled one is clamped into its bounds):
/// - own data            -> observed (if it was observed, or frozen after being observed), else
///                          pending;
/// - data within radius  -> frozen if it was observed; bridged if bridged, or frozen without
///                          ever being observed; else pending;
/// - nothing             -> frozen if it has a state, else unknown.
/// A sampled cell whose state or sample average falls outside its new bounds is clamped into
/// them, and its average restarts.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "undergrowth/detail/grid_filter.hpp"
#include "undergrowth/detail/low_quantile.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground/cell_chains.hpp"
#include "undergrowth/ground/cell_histograms.hpp"
#include "undergrowth/ground_grid_params.hpp"

namespace undergrowth {

/// State of one cell.
/// - observed: the cell has observations; sampled, bounds from the observations within
///   bound_radius.
/// - bridged: no observations of its own (never, since it entered the window) but observations
///   within bridge_radius (on two opposite sides with bridge_between_data): sampled from prior +
///   smoothing only, so fully obscured patches are bridged from the surrounding ground.
/// - frozen: all of its data (own, or within the radius for a bridged cell) expired or left the
///   window: keeps its last estimate and stays a neighbour, but is not resampled.
/// - unknown: no data within bridge_radius and no state: NaN.
/// - pending: new (entering the window, or a cell's first own observations), waiting for its
///   brute-force initialisation.
enum class CellState : std::uint8_t { kUnknown, kPending, kObserved, kBridged, kFrozen };

class CellStates {
 public:
  /// States of `cells` slots, all unknown. Uses bin_size, bound_below / above, bound_radius,
  /// bridge_radius and threads of `params` (validated by the caller).
  CellStates(const GroundGridParams& params, std::size_t cells)
      : params_(params),
        robust_(params.bound_quantile > 0.0),
        lo_(cells, kNaN),
        hi_(cells, kNaN),
        state_(cells, CellState::kUnknown),
        ever_observed_(cells, 0U),
        canopy_(cells, 0U),
        bridge_var_(cells, 0.0F),
        scratch_(static_cast<std::size_t>(params.threads)) {}

  [[nodiscard]] CellState state(std::size_t s) const noexcept { return state_[s]; }
  /// Observed, bridged or frozen: the cell has a height (and is a neighbour in Eq. 4).
  [[nodiscard]] bool has_state(std::size_t s) const noexcept {
    const CellState st = state_[s];
    return st == CellState::kObserved || st == CellState::kBridged || st == CellState::kFrozen;
  }
  /// Observed or bridged: the sweeps resample the cell.
  [[nodiscard]] bool sampled(std::size_t s) const noexcept {
    const CellState st = state_[s];
    return st == CellState::kObserved || st == CellState::kBridged;
  }
  [[nodiscard]] double lo(std::size_t s) const noexcept { return lo_[s]; }
  /// With GroundGridParams::canopy_rise > 0: the cell's own low lies more than canopy_rise above
  /// the median own low of the cells with data around it (reference_lows(); a clump or a patch of
  /// tall canopy whose ground is not seen): its data term gets the weight canopy_weight / n
  /// (1 / n by default), and with canopy_weight < 1 its lower bound comes from that median.
  [[nodiscard]] bool canopy(std::size_t s) const noexcept { return canopy_[s] != 0U; }
  /// A bridged cell's variance from the gap [m^2]: Eq. (4)'s random walk across it, sigma_g^2
  /// times bridge_steps() (the Gibbs chain, tied to its neighbours, explores little of it); 0 for
  /// a measured cell. A frozen cell keeps the value it had.
  [[nodiscard]] double bridge_variance(std::size_t s) const noexcept { return bridge_var_[s]; }
  [[nodiscard]] double hi(std::size_t s) const noexcept { return hi_[s]; }

  /// Pending slots after the last refresh(), in slot order.
  [[nodiscard]] const std::vector<std::uint32_t>& pending() const noexcept { return pending_; }
  /// Replaces the pending list (the initialisation keeps the cells it could not reach).
  void set_pending(std::vector<std::uint32_t> pending) { pending_ = std::move(pending); }
  /// Marks an initialised pending cell as sampled: observed with own data, else bridged.
  void set_initialised(std::size_t s, bool has_own_data) noexcept {
    state_[s] = has_own_data ? CellState::kObserved : CellState::kBridged;
  }

  /// Slot s was emptied (a cell entered the window): unknown, no bounds.
  void reset(std::size_t s) noexcept {
    lo_[s] = kNaN;
    hi_[s] = kNaN;
    state_[s] = CellState::kUnknown;
    ever_observed_[s] = 0U;
    canopy_[s] = 0U;
    bridge_var_[s] = 0.0F;
  }

  /// Records that the own data of the cells in `g` changed.
  void mark_changed(const GlobalRect& g);
  /// Records the cells that entered and left when the window moved from `before` to `after`
  /// (its first cells): the symmetric difference of the two windows.
  void mark_moved(const GlobalCell& before, const GlobalCell& after);

  /// Recomputes bounds and states of every cell within R of a changed one (see the file comment)
  /// and applies the transitions to `chains`. No-op when nothing changed.
  void refresh(const CellHistograms& hist,
               const RollingWindow& window,
               CellChains& chains,
               detail::Workers& workers);

  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  /// A rectangle of LOCAL cells [c0, c1) x [r0, r1).
  struct LocalRect {
    std::size_t c0 = 0, c1 = 0, r0 = 0, r1 = 0;
    [[nodiscard]] std::size_t size() const noexcept { return (c1 - c0) * (r1 - r0); }
  };
  /// ranks_3x3() buffers, values as T (see detail::sort_column_triples()).
  template <typename T>
  struct Triples {
    std::vector<T> planes;  ///< 4 x columns reached.
    std::vector<T> none;    ///< "No data", never written.
    std::vector<T> zero;    ///< 0, never written.
  };
  /// Per-participant scratch: newly pending slots and the filter buffers.
  struct Scratch {
    std::vector<std::uint32_t> list;
    std::vector<std::int32_t> g, h;  ///< line_filter().
    std::vector<std::int32_t> box;   ///< detail::box_filter().
    std::vector<std::int32_t> lows;
    std::vector<std::int32_t> none;  ///< ranks_3x3(): INT32_MAX (no data), never written.
    /// data_ranges(): per row from range_row, the range of the values with data.
    std::vector<std::int32_t> row_lo, row_hi;
    std::size_t range_row = 0;
    std::vector<std::int32_t> ranks;  ///< ranks_3x3(): the result, one per column.
    Triples<std::int16_t> narrow;     ///< ranks_3x3() where the values fit 16 bits.
    Triples<std::int32_t> wide;
    template <typename T>
    Triples<T>& triples() noexcept {
      if constexpr (std::is_same_v<T, std::int16_t>) {
        return narrow;
      } else {
        return wide;
      }
    }
  };

  /// `reference` (within q): where the reference lows may have changed. With `list`, appends
  /// the newly pending slots to `pending`.
  void refresh_region(const LocalRect& q,
                      const LocalRect& reference,
                      const CellHistograms& hist,
                      const RollingWindow& window,
                      CellChains& chains,
                      detail::Workers& workers,
                      bool list,
                      std::vector<std::uint32_t>& pending);
  /// Classifies local row r, columns [c0, c1), from the filtered bin ranges (local order);
  /// with `list`, appends newly pending slots to `pending`.
  void classify_row(std::size_t r,
                    std::size_t c0,
                    std::size_t c1,
                    const CellHistograms& hist,
                    const RollingWindow& window,
                    CellChains& chains,
                    bool list,
                    std::vector<std::uint32_t>& pending);

  /// Records a rectangle to recompute (mark_changed(), and the edges of a move).
  void add_changed(const GlobalRect& g);
  /// The bounding rectangle (global) of the window's cells with data or a state other than
  /// unknown (see live_).
  [[nodiscard]] GlobalRect live_cells(const CellHistograms& hist,
                                      const RollingWindow& window) const;
  /// R of the file comment: how far a cell's own data reaches other cells' bounds and states.
  [[nodiscard]] std::int64_t influence_radius() const noexcept {
    const std::int64_t bridge = (params_.bridge_between_data ? 2 : 1) * params_.bridge_radius;
    return std::max<std::int64_t>(params_.bound_radius, bridge);
  }
  /// How far local (r, c), without data of its own, is from the data that bridge it, in cells,
  /// as the variance factor of Eq. (4)'s random walk: with bridge_between_data, the smallest
  /// d1 d2 / (d1 + d2) over its row, column and diagonals of the steps d1, d2 to the nearest cells
  /// with data on the two sides, counting only lines with d1 + d2 <= 2 bridge_radius (a
  /// Brownian bridge; infinity: the cell is not between data); without, the fewest steps to data
  /// along those lines (bridge_radius when none is on them). Reads local_min_, valid within
  /// 2 bridge_radius of the refreshed region.
  [[nodiscard]] double bridge_steps(std::size_t r, std::size_t c) const noexcept;
  /// canopy_rise > 0: for every cell of q with data of its own, into reference_low_ (per slot),
  /// the median (element m / 2 of the m sorted) own low of the cells with data at row and
  /// column offsets -b, 0, b (b = bridge_radius: the cell and 8 around it, about as far apart
  /// as a clump is wide); the cell's own when none of the others has data.
  void reference_lows(const LocalRect& q, const RollingWindow& window, detail::Workers& workers);
  /// Robust bounds: the low bin of every cell of q into robust_low_ (local order), from the
  /// cells with data within bound_radius for a cell with data, within bridge_radius for one
  /// without (INT32_MAX when there are none). Needs min_b_ over q and local_low_ over q dilated
  /// by the radius.
  void robust_lows(const LocalRect& q, detail::Workers& workers);
  /// For local row r, columns [c0, c1): into sc.ranks[c - c0], of the nine values of `src`
  /// (local order) at rows r - step, r, r + step and columns c - step, c, c + step (INT32_MAX,
  /// "no data", outside the window; it sorts last), the one of rank rank(m) in the sorted nine,
  /// m being how many of them are not INT32_MAX (rank(m) in [0, 4]). Sorts each column's three
  /// once (shared by the three cells that read it), then detail::rank_of_sorted_triples(); in
  /// 16 bits (twice the lanes, and SSE2 has 16-bit min / max) where the row's values allow.
  template <typename Rank>
  void ranks_3x3(const std::vector<std::int32_t>& src,
                 std::size_t r,
                 std::size_t c0,
                 std::size_t c1,
                 std::size_t step,
                 Rank rank,
                 Scratch& sc) const;
  /// Before ranks_3x3() over rows [r0, r1) of the same columns [c0, c1) and step: the range of
  /// the values with data in each row it reads.
  void data_ranges(const std::vector<std::int32_t>& src,
                   std::size_t r0,
                   std::size_t r1,
                   std::size_t c0,
                   std::size_t c1,
                   std::size_t step,
                   Scratch& sc) const;
  /// ranks_3x3() with the values as T, less `base`.
  template <typename T, typename Rank>
  void ranks_3x3_as(const std::vector<std::int32_t>& src,
                    std::size_t r,
                    std::size_t c0,
                    std::size_t c1,
                    std::size_t step,
                    Rank rank,
                    std::int32_t base,
                    Scratch& sc) const;

  GroundGridParams params_;
  bool robust_ = false;     ///< bound_quantile > 0.
  std::vector<double> lo_;  ///< Bounds [m] (NaN for an unknown cell).
  std::vector<double> hi_;
  std::vector<CellState> state_;
  std::vector<std::uint8_t> ever_observed_;  ///< Had own data since it entered the window.
  std::vector<std::uint8_t> canopy_;         ///< See canopy().
  std::vector<float> bridge_var_;            ///< See bridge_variance().
  /// reference_lows(), per slot (kept between refreshes: a cell's value changes only when own
  /// lows within bridge_radius do).
  std::vector<std::int32_t> reference_low_;
  std::vector<std::uint32_t> pending_;  ///< Pending slots, slot order.

  bool dirty_ = true;  ///< Something changed since the last refresh().
  /// Cells whose own data changed since the last refresh() (global rectangles).
  std::vector<GlobalRect> changed_;
  bool changed_all_ = true;  ///< Recompute every cell (first refresh, big jumps, many changes).
  /// Holds every cell that had data or a state other than unknown when it was last taken
  /// (live_cells()), and every cell whose own data changed since (global; kept within R of the
  /// window). Beyond R of it a cell has no data near and is unknown or frozen with nothing to
  /// change, so refresh() skips it. Stale after a full refresh: taken anew (O(cells)) by the
  /// next regional one only, so a window refreshed whole every time never pays for it.
  GlobalRect live_;
  bool live_stale_ = true;

  // refresh() scratch (local order, rows x cols) and per-participant buffers.
  std::vector<LocalRect> regions_;
  std::vector<LocalRect> reference_regions_;  ///< refresh(): see there.
  std::vector<std::uint32_t> pending_next_;
  std::vector<std::int32_t> local_min_, local_max_, min_a_, max_a_, min_b_, max_b_, tmp_;
  std::vector<std::int32_t> robust_low_;  ///< Robust bounds: each cell's low bin.
  std::vector<std::int32_t> local_low_;   ///< Robust bounds: each cell's own low bin.
  std::vector<Scratch> scratch_;
};

// ---- definitions ------------------------------------------------------------------------

inline void CellStates::mark_changed(const GlobalRect& g) {
  live_ = live_.united(g);
  add_changed(g);
}

inline void CellStates::add_changed(const GlobalRect& g) {
  dirty_ = true;
  if (changed_all_ || g.empty()) return;
  constexpr std::size_t kMaxRects = 16;  // beyond: one full refresh is simpler and as fast
  if (changed_.size() >= kMaxRects) {
    changed_all_ = true;
    changed_.clear();
    return;
  }
  changed_.push_back(g);
}

inline void CellStates::mark_moved(const GlobalCell& before, const GlobalCell& after) {
  dirty_ = true;
  const std::int64_t cols = params_.cols;
  const std::int64_t rows = params_.rows;
  const std::int64_t dx = after.col - before.col;
  const std::int64_t dy = after.row - before.row;
  if (std::abs(dx) >= cols || std::abs(dy) >= rows) {
    changed_all_ = true;
    return;
  }
  for (int k = 0; k < 2; ++k) {
    const GlobalCell& f = k == 0 ? before : after;  // this window
    const GlobalCell& o = k == 0 ? after : before;  // the other one
    if (dx != 0) {                                  // f's columns outside o
      const std::int64_t c0 = f.col < o.col ? f.col : o.col + cols;
      const std::int64_t c1 = f.col < o.col ? o.col : f.col + cols;
      add_changed({c0, c1, f.row, f.row + rows});
    }
    if (dy != 0) {  // f's rows outside o
      const std::int64_t r0 = f.row < o.row ? f.row : o.row + rows;
      const std::int64_t r1 = f.row < o.row ? o.row : f.row + rows;
      add_changed({f.col, f.col + cols, r0, r1});
    }
  }
  // Cells further than R outside the window can no longer reach one inside.
  live_ = live_.intersected(
      GlobalRect{after.col, after.col + cols, after.row, after.row + rows}.dilated(
          influence_radius()));
}

inline void CellStates::refresh(const CellHistograms& hist,
                                const RollingWindow& window,
                                CellChains& chains,
                                detail::Workers& workers) {
  if (!dirty_) return;
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const std::size_t n = cols * rows;
  for (std::vector<std::int32_t>* v :
       {&local_min_, &local_max_, &min_a_, &max_a_, &min_b_, &max_b_, &tmp_}) {
    v->resize(n);
  }
  if (robust_) {
    robust_low_.resize(n);
    local_low_.resize(n);
  }
  if (params_.canopy_rise > 0.0 && reference_low_.size() != state_.size()) {
    reference_low_.assign(state_.size(), 0);
  }
  const std::int64_t radius = influence_radius();
  std::vector<LocalRect>& regions = regions_;
  regions.clear();
  // Per region, where the canopy rule's reference lows can have changed: the changed cells
  // dilated by bridge_radius (they read own lows that far), a part of the region.
  std::vector<LocalRect>& cores = reference_regions_;
  cores.clear();
  const std::int64_t ref_radius = params_.bridge_radius;
  std::size_t area = 0;
  if (!changed_all_) {
    if (live_stale_) {
      live_ = live_cells(hist, window);
      live_stale_ = false;
    }
    const GlobalCell f = window.first_cell();
    const GlobalRect in_window{f.col, f.col + params_.cols, f.row, f.row + params_.rows};
    const GlobalRect reach = live_.dilated(radius).intersected(in_window);
    const auto local = [&](const GlobalRect& g) {  // g within the window, or empty
      if (g.empty()) return LocalRect{};
      return LocalRect{
          static_cast<std::size_t>(g.c0 - f.col), static_cast<std::size_t>(g.c1 - f.col),
          static_cast<std::size_t>(g.r0 - f.row), static_cast<std::size_t>(g.r1 - f.row)};
    };
    for (const GlobalRect& g : changed_) {
      const GlobalRect region = g.dilated(radius).intersected(reach);
      if (region.empty()) continue;
      cores.push_back(local(g.dilated(ref_radius).intersected(region)));
      regions.push_back(local(region));
      area += regions.back().size();
    }
  }
  if (changed_all_ || area >= n / 2) {
    regions.assign(1, LocalRect{0, cols, 0, rows});
    cores.assign(1, LocalRect{0, cols, 0, rows});
  }
  std::vector<std::uint32_t>& pending = pending_next_;
  pending.clear();
  const bool all = regions.size() == 1 && regions.front().size() == n;
  if (all) {
    pending_.clear();  // every cell is reclassified
  } else {
    for (const std::uint32_t sl : pending_) {  // keep the still-pending ones from before
      if (state_[sl] == CellState::kPending) pending.push_back(sl);
    }
  }
  for (std::size_t k = 0; k < regions.size(); ++k) {
    refresh_region(regions[k], cores[k], hist, window, chains, workers, !all, pending);
  }
  if (all) live_stale_ = true;
  // A cell in several regions is listed once; the order does not matter (initialisation is a
  // Jacobi pass per stage), so the slot order is used.
  if (all) {  // every cell was classified, none listed: list the pending ones in slot order
    pending.resize(n);
    std::size_t m = 0;
    for (std::size_t s = 0; s < n; ++s) {
      pending[m] = static_cast<std::uint32_t>(s);
      m += state_[s] == CellState::kPending ? 1U : 0U;
    }
    pending.resize(m);
  } else {
    std::sort(pending.begin(), pending.end());
    pending.erase(std::unique(pending.begin(), pending.end()), pending.end());
  }
  pending_.swap(pending);
  changed_.clear();
  changed_all_ = false;
  dirty_ = false;
}

inline GlobalRect CellStates::live_cells(const CellHistograms& hist,
                                         const RollingWindow& window) const {
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const GlobalCell f = window.first_cell();
  GlobalRect box;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t base = window.row_slot_base(r);
    const auto live = [&](std::size_t c) {
      const std::size_t s = base + window.col_slot_offset(c);
      return state_[s] != CellState::kUnknown || !hist.empty(s);
    };
    std::size_t first = 0;
    while (first < cols && !live(first)) ++first;
    if (first == cols) continue;
    std::size_t last = cols - 1;
    while (!live(last)) --last;
    const auto row = static_cast<std::int64_t>(r);
    box = box.united({f.col + static_cast<std::int64_t>(first),
                      f.col + static_cast<std::int64_t>(last) + 1, f.row + row, f.row + row + 1});
  }
  return box;
}

inline void CellStates::refresh_region(const LocalRect& q,
                                       const LocalRect& reference,
                                       const CellHistograms& hist,
                                       const RollingWindow& window,
                                       CellChains& chains,
                                       detail::Workers& workers,
                                       bool list,
                                       std::vector<std::uint32_t>& pending) {
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  const auto radius = static_cast<std::size_t>(influence_radius());
  // Input region: q dilated by the radius, within the window (whose edges are real edges).
  const std::size_t ic0 = q.c0 > radius ? q.c0 - radius : 0;
  const std::size_t ic1 = std::min(q.c1 + radius, cols);
  const std::size_t ir0 = q.r0 > radius ? q.r0 - radius : 0;
  const std::size_t ir1 = std::min(q.r1 + radius, rows);
  const std::vector<std::int32_t>& own_min = hist.min_bins();
  const std::vector<std::int32_t>& own_max = hist.max_bins();
  const std::vector<std::int32_t>& own_low = hist.low_bins();
  workers.for_each(ir1 - ir0, [&](std::size_t k) {
    const std::size_t r = ir0 + k;
    const std::size_t base = window.row_slot_base(r);
    // Runs of columns with consecutive slots (a row's slots wrap around at most once).
    for (std::size_t c = ic0; c < ic1;) {
      const std::size_t s = base + window.col_slot_offset(c);
      std::size_t e = c + 1;
      while (e < ic1 && window.col_slot_offset(e) == window.col_slot_offset(c) + (e - c)) ++e;
      const std::size_t li = r * cols + c;
      std::copy(own_min.begin() + s, own_min.begin() + s + (e - c), local_min_.begin() + li);
      std::copy(own_max.begin() + s, own_max.begin() + s + (e - c), local_max_.begin() + li);
      if (robust_) {
        std::copy(own_low.begin() + s, own_low.begin() + s + (e - c), local_low_.begin() + li);
      }
      c = e;
    }
  });
  const auto min_op = [](std::int32_t a, std::int32_t b) {
    return a < b ? a : b;
  };
  const auto max_op = [](std::int32_t a, std::int32_t b) {
    return a > b ? a : b;
  };
  // Box filters into `out`, valid over q. Small radii: detail::box_filter() over each
  // participant's rows of q. Else separable: the row pass over the input rows and columns into
  // tmp_ (valid in q's columns), then the column pass over q's columns (valid in q's rows).
  const auto filter = [&](const std::vector<std::int32_t>& in, std::size_t r_filter,
                          std::int32_t identity, auto op, std::vector<std::int32_t>& out) {
    if (r_filter <= detail::kMaxBoxRadius) {
      workers.for_ranges(q.r1 - q.r0, [&](std::size_t b, std::size_t e, int t) {
        detail::box_filter(in.data(), out.data(), cols, rows, q.c0, q.c1, q.r0 + b, q.r0 + e,
                           r_filter, op, scratch_[static_cast<std::size_t>(t)].box);
      });
      return;
    }
    workers.for_ranges(ir1 - ir0, [&](std::size_t b, std::size_t e, int t) {
      Scratch& sc = scratch_[static_cast<std::size_t>(t)];
      for (std::size_t r = ir0 + b; r < ir0 + e; ++r) {
        detail::line_filter(in.data() + r * cols + ic0, 1, tmp_.data() + r * cols + ic0, 1,
                            ic1 - ic0, r_filter, identity, op, sc.g, sc.h);
      }
    });
    workers.for_ranges(q.c1 - q.c0, [&](std::size_t b, std::size_t e, int t) {
      Scratch& sc = scratch_[static_cast<std::size_t>(t)];
      for (std::size_t c = q.c0 + b; c < q.c0 + e; ++c) {
        detail::line_filter(tmp_.data() + ir0 * cols + c, cols, out.data() + ir0 * cols + c, cols,
                            ir1 - ir0, r_filter, identity, op, sc.g, sc.h);
      }
    });
  };
  const auto ra = static_cast<std::size_t>(params_.bound_radius);
  const auto rb = static_cast<std::size_t>(params_.bridge_radius);
  filter(local_min_, rb, kMax, min_op, min_b_);  // also tells which cells have data nearby
  filter(local_max_, ra, kMin, max_op, max_a_);
  filter(local_max_, rb, kMin, max_op, max_b_);
  if (params_.canopy_rise > 0.0 && reference.size() > 0) reference_lows(reference, window, workers);
  if (robust_) {
    robust_lows(q, workers);
  } else {
    filter(local_min_, ra, kMax, min_op, min_a_);
  }

  workers.for_ranges(q.r1 - q.r0, [&](std::size_t b, std::size_t e, int t) {
    std::vector<std::uint32_t>& pending_list = scratch_[static_cast<std::size_t>(t)].list;
    pending_list.clear();
    for (std::size_t r = q.r0 + b; r < q.r0 + e; ++r) {
      classify_row(r, q.c0, q.c1, hist, window, chains, list, pending_list);
    }
  });
  for (const Scratch& sc : scratch_) pending.insert(pending.end(), sc.list.begin(), sc.list.end());
}

inline void CellStates::classify_row(std::size_t r,
                                     std::size_t c0,
                                     std::size_t c1,
                                     const CellHistograms& hist,
                                     const RollingWindow& window,
                                     CellChains& chains,
                                     bool list,
                                     std::vector<std::uint32_t>& pending) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const auto cols = static_cast<std::size_t>(params_.cols);
  const std::size_t base = window.row_slot_base(r);
  // Locals: the stores below (bytes among them) could otherwise alias every member, which the
  // compiler would then reload cell by cell.
  const double bin = params_.bin_size;
  const double below = params_.bound_below;
  const double above = params_.bound_above;
  const double rise = params_.canopy_rise;
  const bool relax_canopy = params_.canopy_weight < 1.0;
  const double sigma_g2 = params_.sigma_g * params_.sigma_g;
  const bool robust = robust_;
  const std::int32_t* const min_b = min_b_.data() + r * cols;
  const std::int32_t* const max_b = max_b_.data() + r * cols;
  const std::int32_t* const max_a = max_a_.data() + r * cols;
  // The own-data low: robust, or the minimum over bound_radius (min_a_ is not filtered then).
  const std::int32_t* const low_a = (robust ? robust_low_.data() : min_a_.data()) + r * cols;
  const std::int32_t* const low_b = (robust ? robust_low_.data() : min_b_.data()) + r * cols;
  const std::int32_t* const own_lows = robust ? hist.low_bins().data() : hist.min_bins().data();
  const std::int32_t* const reference = reference_low_.data();
  CellState* const state = state_.data();
  std::uint8_t* const ever_observed = ever_observed_.data();
  std::uint8_t* const canopy = canopy_.data();
  float* const bridge_var = bridge_var_.data();
  double* const lo_s = lo_.data();
  double* const hi_s = hi_.data();
  double* const h = chains.h.data();
  double* const mean = chains.mean.data();
  std::uint8_t* const data_valid = chains.data_valid.data();
  const std::uint32_t* const samples = chains.samples.data();
  for (std::size_t c = c0; c < c1; ++c) {
    const std::size_t s = base + window.col_slot_offset(c);
    const bool own = !hist.empty(s);
    // Data within bridge_radius (two-sided with bridge_between_data) for a cell without its own.
    const double steps = own || min_b[c] == kMax ? 0.0 : bridge_steps(r, c);
    const bool support = min_b[c] != kMax && steps < kInf;
    const CellState st = state[s];
    const bool ever = ever_observed[s] != 0U;
    double lo = lo_s[s];
    double hi = hi_s[s];
    if (own && rise > 0.0) {
      const std::uint8_t flag =
          static_cast<double>(own_lows[s] - reference[s]) * bin > rise ? 1U : 0U;
      if (flag != canopy[s]) {
        canopy[s] = flag;
        data_valid[s] = 0U;
      }
    }
    if (own) {
      lo = static_cast<double>(low_a[c]) * bin - below;
      hi = static_cast<double>(max_a[c] + 1) * bin + above;
      // A canopy cell with less than the paper's weight: bounded below by the ground around it
      // (the canopy rule's reference low), not by its own low, which is the canopy's.
      if (canopy[s] != 0U && relax_canopy) {
        lo = std::min(lo, static_cast<double>(reference[s]) * bin - below);
      }
    } else if (support) {
      lo = static_cast<double>(low_b[c]) * bin - below;
      hi = static_cast<double>(max_b[c] + 1) * bin + above;
    }
    CellState next = CellState::kUnknown;
    if (own) {
      next = (st == CellState::kObserved || (st == CellState::kFrozen && ever))
                 ? CellState::kObserved
                 : CellState::kPending;
      ever_observed[s] = 1U;
    } else if (support) {
      if (st == CellState::kObserved) {
        next = CellState::kFrozen;  // its own data expired
      } else if (st == CellState::kBridged) {
        next = CellState::kBridged;
      } else if (st == CellState::kFrozen) {
        next = ever ? CellState::kFrozen : CellState::kBridged;
      } else {
        next = CellState::kPending;
      }
    } else {
      const bool had_state = st == CellState::kObserved || st == CellState::kBridged ||
                             st == CellState::kFrozen;  // has_state(s)
      next = had_state ? CellState::kFrozen : CellState::kUnknown;
    }

    if (next == CellState::kObserved || next == CellState::kBridged ||
        next == CellState::kPending) {  // a frozen cell keeps its value
      bridge_var[s] = own ? 0.0F : static_cast<float>(sigma_g2 * steps);
    }
    if (next == CellState::kFrozen) {
      if (st != CellState::kFrozen && samples[s] > 0U) h[s] = mean[s];
    } else if (next == CellState::kObserved || next == CellState::kBridged) {
      lo_s[s] = lo;
      hi_s[s] = hi;
      if (h[s] < lo || h[s] > hi) {
        h[s] = std::clamp(h[s], lo, hi);
        data_valid[s] = 0U;
      }
      // An average outside the bounds (samples from before the bounds rose past them, e.g. from
      // an outlier that a cell's first sparse data could not yet outvote) is not an estimate.
      if (samples[s] > 0U && (mean[s] < lo || mean[s] > hi)) chains.clear_samples(s);
    } else if (next == CellState::kPending) {
      lo_s[s] = lo;
      hi_s[s] = hi;
      h[s] = kNaN;
      data_valid[s] = 0U;
      if (list) pending.push_back(static_cast<std::uint32_t>(s));
    } else {
      h[s] = kNaN;
      lo_s[s] = kNaN;
      hi_s[s] = kNaN;
    }
    state[s] = next;
  }
}

inline double CellStates::bridge_steps(std::size_t r, std::size_t c) const noexcept {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  const auto rows = static_cast<std::ptrdiff_t>(params_.rows);
  const auto cols = static_cast<std::ptrdiff_t>(params_.cols);
  const bool between = params_.bridge_between_data;
  const std::ptrdiff_t reach =
      (between ? 2 : 1) * static_cast<std::ptrdiff_t>(params_.bridge_radius);
  const auto rr = static_cast<std::ptrdiff_t>(r);
  const auto cc = static_cast<std::ptrdiff_t>(c);
  // Steps to the nearest cell with data along (dr, dc), at most `limit`; limit + 1: none.
  const auto nearest = [&](std::ptrdiff_t dr, std::ptrdiff_t dc, std::ptrdiff_t limit) {
    for (std::ptrdiff_t k = 1; k <= limit; ++k) {
      const std::ptrdiff_t y = rr + k * dr;
      const std::ptrdiff_t x = cc + k * dc;
      if (y < 0 || y >= rows || x < 0 || x >= cols) break;
      if (local_min_[static_cast<std::size_t>(y * cols + x)] != kMax) return k;
    }
    return limit + 1;
  };
  constexpr std::ptrdiff_t kDirections[4][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}};
  double best = std::numeric_limits<double>::infinity();
  for (const auto& d : kDirections) {
    if (between) {  // both sides, at most `reach` steps apart
      const std::ptrdiff_t ahead = nearest(d[0], d[1], reach - 1);
      if (ahead >= reach) continue;
      const std::ptrdiff_t behind = nearest(-d[0], -d[1], reach - ahead);
      if (ahead + behind > reach) continue;
      best =
          std::min(best, static_cast<double>(ahead * behind) / static_cast<double>(ahead + behind));
    } else {  // either side, within bridge_radius
      for (const std::ptrdiff_t sign : {1, -1}) {
        const std::ptrdiff_t k = nearest(sign * d[0], sign * d[1], reach);
        if (k <= reach) best = std::min(best, static_cast<double>(k));
      }
    }
  }
  // One-sided, with data within bridge_radius off every ray: the radius.
  if (!between && !(best < std::numeric_limits<double>::infinity())) {
    best = static_cast<double>(params_.bridge_radius);
  }
  return best;
}

inline void CellStates::data_ranges(const std::vector<std::int32_t>& src,
                                    std::size_t r0,
                                    std::size_t r1,
                                    std::size_t c0,
                                    std::size_t c1,
                                    std::size_t step,
                                    Scratch& sc) const {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const std::size_t x0 = c0 > step ? c0 - step : 0;
  const std::size_t x1 = std::min(c1 + step, cols);
  const std::size_t y0 = r0 > step ? r0 - step : 0;
  const std::size_t y1 = std::min(r1 + step, rows);
  sc.range_row = y0;
  sc.row_lo.assign(y1 - y0, kMax);
  sc.row_hi.assign(y1 - y0, kMin);
  for (std::size_t y = y0; y < y1; ++y) {
    detail::widen_data_range(src.data() + y * cols + x0, x1 - x0, sc.row_lo[y - y0],
                             sc.row_hi[y - y0]);
  }
}

template <typename Rank>
void CellStates::ranks_3x3(const std::vector<std::int32_t>& src,
                           std::size_t r,
                           std::size_t c0,
                           std::size_t c1,
                           std::size_t step,
                           Rank rank,
                           Scratch& sc) const {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  const auto rows = static_cast<std::size_t>(params_.rows);
  // The range of the values with data that the nine reach (rows r - step, r, r + step).
  std::int32_t lo = kMax;
  std::int32_t hi = kMin;
  for (const std::size_t y : {r - step, r, r + step}) {
    if (y >= rows) continue;  // outside the window (wrapped below 0 or past the end)
    lo = std::min(lo, sc.row_lo[y - sc.range_row]);
    hi = std::max(hi, sc.row_hi[y - sc.range_row]);
  }
  constexpr std::int64_t kLimit = std::int64_t{1} << 30;
  if (lo > hi) {  // no data
    ranks_3x3_as<std::int16_t>(src, r, c0, c1, step, rank, 0, sc);
  } else if (lo >= -kLimit && hi <= kLimit &&
             std::int64_t{hi} - lo < std::numeric_limits<std::int16_t>::max()) {
    ranks_3x3_as<std::int16_t>(src, r, c0, c1, step, rank, lo, sc);
  } else {
    ranks_3x3_as<std::int32_t>(src, r, c0, c1, step, rank, 0, sc);
  }
}

template <typename T, typename Rank>
void CellStates::ranks_3x3_as(const std::vector<std::int32_t>& src,
                              std::size_t r,
                              std::size_t c0,
                              std::size_t c1,
                              std::size_t step,
                              Rank rank,
                              std::int32_t base,
                              Scratch& sc) const {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr T kNone = std::numeric_limits<T>::max();
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const std::size_t w = c1 - c0;
  // Columns with the sorted three (and how many have data) at planes[k * len + j], k = 0, 1, 2
  // (3: the count), j = column - first: [c0 - step, c1 + step) when step < cols (no data outside
  // the window), else [c0, c1) (the side columns are all outside).
  const bool sides = step < cols;
  const std::size_t pad = sides ? step : 0;
  const std::size_t len = w + 2 * pad;
  const std::size_t x0 = c0 > pad ? c0 - pad : 0;  // columns [x0, x1) are in the window
  const std::size_t x1 = std::min(c1 + pad, cols);
  const std::size_t j0 = x0 + pad - c0;  // where column x0 lies
  const std::size_t nx = x1 - x0;
  Triples<T>& tr = sc.triples<T>();
  if (sc.none.size() < len) sc.none.assign(len, kMax);
  if (tr.none.size() < len) {
    tr.none.assign(len, kNone);
    tr.zero.assign(len, 0);
  }
  tr.planes.resize(4 * len);
  sc.ranks.resize(w);
  T* t = tr.planes.data();
  const std::array<T*, 4> planes = {t, t + len, t + 2 * len, t + 3 * len};
  for (std::size_t k = 0; k < 4; ++k) {
    const T none = k < 3 ? kNone : 0;
    std::fill(planes[k], planes[k] + j0, none);
    std::fill(planes[k] + j0 + nx, planes[k] + len, none);
  }
  const auto row = [&](bool inside, std::size_t y) {
    return inside ? src.data() + y * cols + x0 : sc.none.data();
  };
  detail::sort_column_triples<T>(row(r >= step, r - step), row(true, r),
                                 row(r + step < rows, r + step), nx, base,
                                 {planes[0] + j0, planes[1] + j0, planes[2] + j0, planes[3] + j0});
  using Columns = std::array<const T*, 4>;
  const auto columns = [&](std::size_t j) {
    return Columns{planes[0] + j, planes[1] + j, planes[2] + j, planes[3] + j};
  };
  const Columns none = {tr.none.data(), tr.none.data(), tr.none.data(), tr.zero.data()};
  detail::rank_of_sorted_triples<T>(sides ? columns(0) : none, columns(pad),
                                    sides ? columns(2 * pad) : none, w, rank, base,
                                    sc.ranks.data());
}

inline void CellStates::reference_lows(const LocalRect& q,
                                       const RollingWindow& window,
                                       detail::Workers& workers) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  const auto cols = static_cast<std::size_t>(params_.cols);
  // A cell's own low (local order): its robust low (bound_quantile > 0) or its lowest bin.
  const std::vector<std::int32_t>& low = robust_ ? local_low_ : local_min_;
  const auto radius = static_cast<std::size_t>(params_.bridge_radius);
  workers.for_ranges(q.r1 - q.r0, [&](std::size_t b, std::size_t e, int t) {
    Scratch& sc = scratch_[static_cast<std::size_t>(t)];
    const std::size_t w = q.c1 - q.c0;
    if (radius > 0) data_ranges(low, q.r0 + b, q.r0 + e, q.c0, q.c1, radius, sc);
    for (std::size_t r = q.r0 + b; r < q.r0 + e; ++r) {
      const std::size_t base = window.row_slot_base(r);
      // The 3 x 3 cells at row and column offsets -b, 0, b (within the window): the cell and 8
      // around it at bridge_radius, as wide as a clump or a patch; the cell alone for b = 0.
      if (radius > 0) {
        ranks_3x3(
            low, r, q.c0, q.c1, radius, [](auto m) { return m / 2; }, sc);
      }
      const std::int32_t* const own = low.data() + r * cols + q.c0;
      const std::int32_t* const value = radius == 0 ? own : sc.ranks.data();
      std::int32_t* const reference = reference_low_.data();
      for (std::size_t k = 0; k < w; ++k) {  // cells with data of their own (no branch)
        std::int32_t& dst = reference[base + window.col_slot_offset(q.c0 + k)];
        dst = own[k] == kMax ? dst : value[k];
      }
    }
  });
}

inline void CellStates::robust_lows(const LocalRect& q, detail::Workers& workers) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const bool unit = params_.bound_radius == 1;  // the 3 x 3 of cells with data: ranks_3x3()
  workers.for_ranges(q.r1 - q.r0, [&](std::size_t b, std::size_t e, int t) {
    Scratch& sc = scratch_[static_cast<std::size_t>(t)];
    std::vector<std::int32_t>& lows = sc.lows;
    const std::size_t w = q.c1 - q.c0;
    if (unit) data_ranges(local_low_, q.r0 + b, q.r0 + e, q.c0, q.c1, 1, sc);
    for (std::size_t r = q.r0 + b; r < q.r0 + e; ++r) {
      if (unit) {
        // The robust low's rank (0 for m = 0, then unused).
        const auto rank = [](auto m) {
          return detail::neighbourhood_low_rank(m);
        };
        ranks_3x3(local_low_, r, q.c0, q.c1, 1, rank, sc);
      }
      const std::int32_t* const own_low = local_low_.data() + r * cols;
      const std::int32_t* const near = min_b_.data() + r * cols;
      std::int32_t* const out = robust_low_.data() + r * cols;
      // Without data of its own or within bridge_radius: unknown; with, and bound_radius 1: the
      // 3 x 3 rank (no branch).
      if (unit) {
        const std::int32_t* const ranks = sc.ranks.data();
        for (std::size_t k = 0; k < w; ++k) {
          out[q.c0 + k] = own_low[q.c0 + k] != kMax ? ranks[k] : kMax;
        }
      } else {
        std::fill(out + q.c0, out + q.c1, kMax);
      }
      for (std::size_t k = 0; k < w; ++k) {  // the rest: by brute force
        const std::size_t c = q.c0 + k;
        const bool own = own_low[c] != kMax;
        if (own ? unit : near[c] == kMax) continue;
        const std::size_t li = r * cols + c;
        const auto radius =
            static_cast<std::size_t>(own ? params_.bound_radius : params_.bridge_radius);
        const std::size_t cc0 = c > radius ? c - radius : 0;
        const std::size_t cc1 = std::min(c + radius + 1, cols);
        lows.resize((2 * radius + 1) * (2 * radius + 1));
        std::size_t m = 0;
        for (std::size_t rr = r > radius ? r - radius : 0; rr < std::min(r + radius + 1, rows);
             ++rr) {
          const std::int32_t* row = local_low_.data() + rr * cols;
          for (std::size_t cc = cc0; cc < cc1; ++cc) {
            const std::int32_t v = row[cc];
            lows[m] = v;
            m += v != kMax ? 1U : 0U;
          }
        }
        robust_low_[li] = detail::neighbourhood_low_bin(lows.data(), lows.data() + m);
      }
    }
  });
}

inline std::size_t CellStates::memory_bytes() const noexcept {
  const auto bytes = [](const auto& v) {
    return v.capacity() * sizeof(v[0]);
  };
  std::size_t total =
      bytes(lo_) + bytes(hi_) + bytes(state_) + bytes(ever_observed_) + bytes(pending_) +
      bytes(changed_) + bytes(regions_) + bytes(reference_regions_) + bytes(pending_next_) +
      bytes(local_min_) + bytes(local_max_) + bytes(min_a_) + bytes(max_a_) + bytes(min_b_) +
      bytes(max_b_) + bytes(tmp_) + bytes(scratch_) + bytes(robust_low_) + bytes(local_low_) +
      bytes(canopy_) + bytes(reference_low_) + bytes(bridge_var_);
  for (const Scratch& sc : scratch_) {
    total += bytes(sc.list) + bytes(sc.g) + bytes(sc.h) + bytes(sc.box) + bytes(sc.lows) +
             bytes(sc.none) + bytes(sc.row_lo) + bytes(sc.row_hi) + bytes(sc.ranks) +
             bytes(sc.narrow.planes) + bytes(sc.narrow.none) + bytes(sc.narrow.zero) +
             bytes(sc.wide.planes) + bytes(sc.wide.none) + bytes(sc.wide.zero);
  }
  return total;
}

}  // namespace undergrowth
