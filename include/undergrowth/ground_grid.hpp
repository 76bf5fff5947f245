// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GroundGrid: the ground height map of paper section 3.2, inferred by Metropolis-within-Gibbs.
///
/// Each cell i has a height h_i (world z [m]) sampled from its conditional (Eq. 1):
///     log P(h_i | h_Ni, O_i) = -lambda_g h_i                                  Eq. (2), prior
///                              + c(n_i) sum_b O_ib log M(z_b - h_i)           Eq. (3), data
///                              - (h_i - mean_8(h_N))^2 / (2 sigma_g^2)        Eq. (4), smoothing
/// up to an h-independent constant, for h_i in [lo_i, hi_i] (-infinity outside), where O_i is
/// the cell's histogram of ABSOLUTE point heights on the lattice z = k * bin_size (bin centres
/// z_b), n_i its total weight and c(n) = 1/n for the paper's normalised form (the cross-entropy
/// part of -KL(O_i || M(. - h_i)); see DataWeighting for the others).
///
/// mean_8 is the mean over the 8-connected neighbours that have a state (inside the window);
/// a cell with none has no smoothing term. Cells of one colour of the 2x2 colouring of the
/// GLOBAL lattice are conditionally independent, so each colour is swept in parallel; every
/// random draw comes from a counter-based stream keyed by (seed, global cell, sweep index), so
/// maps are bit-identical for any thread count and any visiting order.
///
/// Cell states (see CellState):
/// - observed: the cell has observations; bounds from the observations within bound_radius.
/// - bridged: no observations of its own (never, since it entered the window) but observations
///   within bridge_radius: sampled from prior + smoothing only, bounded by the data in that
///   radius, so fully obscured patches are bridged from the surrounding ground.
/// - frozen: all of its data (own, or within the radius for a bridged cell) expired or left the
///   window: keeps its last estimate and stays a neighbour, but is not resampled.
/// - unknown: no data within bridge_radius and no state: NaN.
/// New cells (entering the window, or a cell's first own observations) are pending until
/// initialise_new_cells() sets them by brute force (argmax of the conditional on a grid).
///
/// The estimate is the average of periodic samples (GroundGridParams::sample_period,
/// average_window), its uncertainty their standard deviation.
///
/// Cost (see `undergrowth bench`): an MH step evaluates the O(bins) data term only when the
/// cheap prior + smoothing change, plus an upper bound of the data term's change, could still
/// accept (exact early rejection: the same decisions as evaluating it every time). Sweeps visit
/// only the bounding box of the sampled cells, and bounds and states are recomputed only around
/// the cells whose data changed and the window's moving edges, so an update costs in proportion
/// to the observed area, not to the window (plus O(cells / 8) for the box scan).
///
/// Typical update: center_on(vehicle_xy); add_frame(points); initialise_new_cells(model);
/// resample(model); then height() / height_std().
///
/// Thread-safety: const queries may run concurrently; everything else needs exclusive access.
/// The grid owns its worker threads (params.threads - 1 of them); it is movable, not copyable.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/detail/grid_filter.hpp"
#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/random.hpp"
#include "undergrowth/detail/thread_pool.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth {

/// State of one cell (see the file comment).
enum class CellState : std::uint8_t { kUnknown, kPending, kObserved, kBridged, kFrozen };

/// One non-empty bin of a cell's observation histogram, for inspection and tests.
struct ObservationBin {
  std::int64_t bin = 0;  ///< Heights in [bin * bin_size, (bin + 1) * bin_size) [m].
  double weight = 0.0;   ///< Sum of point weights.
};

/// Height bounds of a cell [m].
struct HeightBounds {
  double lo = std::numeric_limits<double>::quiet_NaN();
  double hi = std::numeric_limits<double>::quiet_NaN();
};

/// The sampled ground height map. Model: HeightModel<double> or HeightModel<float> (anything
/// with bin_size(), min_offset(), log_table(), log_floor()).
template <typename Model = HeightModel<double>>
class GroundGrid {
 public:
  /// The window starts at global cell (0, 0) of the lattice anchored at `anchor` (world x, y
  /// [m]); call center_on() to place it.
  /// @throws std::invalid_argument for invalid params or anchor.
  explicit GroundGrid(const GroundGridParams& params, const Position2& anchor = Position2::Zero());
  GroundGrid(GroundGrid&&) noexcept = default;
  GroundGrid& operator=(GroundGrid&&) noexcept = default;
  GroundGrid(const GroundGrid&) = delete;
  GroundGrid& operator=(const GroundGrid&) = delete;
  ~GroundGrid() = default;

  [[nodiscard]] const GroundGridParams& params() const noexcept { return params_; }
  [[nodiscard]] const RollingWindow& window() const noexcept { return window_; }
  /// Geometry of the current window (world frame); the maps below use it.
  [[nodiscard]] GridGeometry geometry() const noexcept { return window_.geometry(); }

  /// Scrolls the window so that world position `xy` [m] is in its central cell. Cells that stay
  /// keep their state (no copying); cells that enter are reset (unknown, no observations).
  void center_on(const Position2& xy);

  /// Adds one frame of WORLD-frame points (any traits::PointSource; weights honoured, stored in
  /// single precision) to the histograms of the window's cells, then expires the frame that
  /// falls out of the horizon and updates bounds and cell states. Points outside the window,
  /// non-finite, or with a weight that is not > 0 are ignored. Returns the number of points
  /// binned. O(points + cells). With params().threads > 1 the source's traits::point() and
  /// weight() are called from several threads at once (they must be safe for concurrent const
  /// reads, as every adaptor in undergrowth/traits is). Results do not depend on the thread count.
  template <typename Source>
  std::size_t add_frame(const Source& world_points);

  /// Initialises every pending cell by brute force: the argmax of its conditional over the
  /// lattice grid of heights within its bounds (GroundGridParams::init_subdivisions). Cells
  /// with observations go first (smoothing over neighbours that already had a state), then
  /// bridged cells, ring by ring outwards from initialised ones. Returns cells initialised.
  /// @throws std::invalid_argument when model.bin_size() != params().bin_size.
  std::size_t initialise_new_cells(const Model& model);

  /// Metropolis-within-Gibbs sweeps (params: sweeps_per_update or budget_ms), initialising any
  /// pending cells first. Returns the number of sweeps done.
  /// @throws std::invalid_argument when model.bin_size() != params().bin_size.
  std::size_t resample(const Model& model);

  /// Estimated ground height [m] (window geometry); NaN where unknown.
  [[nodiscard]] Grid<float> height() const;
  /// Std of the averaged samples [m]; NaN where unknown or with fewer than 2 samples.
  [[nodiscard]] Grid<float> height_std() const;
  /// Sum of the point weights in each cell's histogram (0 where none).
  [[nodiscard]] Grid<float> observation_count() const;

  /// The unnormalised log conditional of storage slot `slot` at height h [m] given the current
  /// neighbour states (see the file comment): -infinity outside the cell's bounds, NaN for a
  /// cell without bounds (unknown). Uses the same fast path as the sampler. For tests.
  [[nodiscard]] double conditional_log_prob(std::size_t slot, double h, const Model& model) const;

  // ---- inspection (tests, diagnostics) ---------------------------------------------------
  [[nodiscard]] CellState cell_state(std::size_t slot) const { return state_[slot]; }
  /// Current MH state of the cell [m] (NaN without a state).
  [[nodiscard]] double sample(std::size_t slot) const { return h_[slot]; }
  [[nodiscard]] HeightBounds bounds(std::size_t slot) const { return {lo_[slot], hi_[slot]}; }
  /// Number of averaged samples of the cell (since its initialisation).
  [[nodiscard]] std::size_t num_samples(std::size_t slot) const { return nsamp_[slot]; }
  [[nodiscard]] std::vector<ObservationBin> histogram(std::size_t slot) const;
  /// Sweeps done since construction (the sweep index of the random streams).
  [[nodiscard]] std::uint64_t sweeps() const noexcept { return sweeps_; }
  /// Frames added since construction.
  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_added_; }
  /// Bytes held by the grid's state (arrays, histograms, frame ring), capacities included.
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  enum Flag : std::uint8_t { kEverObserved = 1U, kBaseValid = 2U, kDirty = 4U };
  static constexpr std::uint32_t kNoSlot = 0xFFFFFFFFU;
  struct FrameRecord {
    std::uint32_t slot;
    std::uint32_t generation;
    std::int32_t bin;
    float weight;
  };

  [[nodiscard]] bool has_state(std::size_t s) const noexcept {
    const CellState st = state_[s];
    return st == CellState::kObserved || st == CellState::kBridged || st == CellState::kFrozen;
  }
  [[nodiscard]] bool sampled(std::size_t s) const noexcept {
    const CellState st = state_[s];
    return st == CellState::kObserved || st == CellState::kBridged;
  }
  [[nodiscard]] std::size_t slot_local(int r, int c) const noexcept {
    return row_base_[static_cast<std::size_t>(r)] + col_slot_[static_cast<std::size_t>(c)];
  }
  [[nodiscard]] CellIndex local_of_slot(std::size_t slot) const noexcept {
    const GlobalCell g = window_.cell_in_slot(slot);
    const GlobalCell f = window_.first_cell();
    return {static_cast<int>(g.col - f.col), static_cast<int>(g.row - f.row)};
  }

  void update_maps();
  void reset_slot(std::size_t s);
  void add_point(std::size_t s, std::int32_t bin, float weight, std::vector<std::uint32_t>& dirty);
  void remove_point(std::size_t s,
                    std::int32_t bin,
                    float weight,
                    std::vector<std::uint32_t>& dirty);
  void mark_dirty(std::size_t s, std::vector<std::uint32_t>& dirty);
  /// Classifies local row r, columns [c0, c1), from the filtered bounds (local order, row
  /// stride cols); appends newly pending slots.
  void classify_row(std::size_t r,
                    std::size_t c0,
                    std::size_t c1,
                    std::size_t cols,
                    double bin,
                    std::vector<std::uint32_t>& pending);
  /// A rectangle of GLOBAL cells [c0, c1) x [r0, r1).
  struct GlobalRect {
    std::int64_t c0 = 0, c1 = 0, r0 = 0, r1 = 0;
  };
  /// A rectangle of LOCAL cells [c0, c1) x [r0, r1).
  struct LocalRect {
    std::size_t c0 = 0, c1 = 0, r0 = 0, r1 = 0;
    [[nodiscard]] std::size_t size() const noexcept { return (c1 - c0) * (r1 - r0); }
  };
  /// Records that the own data of the cells in `g` changed (or that they entered / left).
  void mark_changed(const GlobalRect& g);
  /// Recomputes bounds and states of the cells in `q` (local) from own_min_ / own_max_.
  void refresh_region(const LocalRect& q, std::vector<std::uint32_t>& pending);
  void update_dirty_cells();
  void refresh_structure();
  void prepare_model(const Model& model);
  void compute_bases();
  void sweep_once();
  void accumulate_samples();
  std::size_t initialise_pending();

  /// Mean of the neighbours with a state; false when there is none.
  bool neighbour_mean(int r, int c, double& mean) const noexcept;
  /// Data term at h (Eq. 3 with the weighting c(n)); 0 for a cell without observations.
  [[nodiscard]] double data_term(std::size_t s, double h, const detail::ShiftTables& t) const {
    const std::vector<detail::HistogramEntry>& e = hist_[s];
    return e.empty() ? 0.0
                     : factor_[s] * t.cross_sum(e.data(), e.size(), h, own_min_[s], own_max_[s]);
  }
  /// An upper bound of data_term(s, h) over all h: c(n) n max log M, plus a margin for rounding.
  [[nodiscard]] double data_cap(std::size_t s) const noexcept {
    const double cap = factor_[s] * weight_[s] * tables_.max_log();
    return cap + 1e-9 * (cap < 0.0 ? -cap : cap) + 1e-12;
  }
  /// Prior + data term at h (Eq. 2 + 3).
  [[nodiscard]] double prior_data(std::size_t s, double h, const detail::ShiftTables& t) const {
    return -params_.lambda_g * h + data_term(s, h, t);
  }
  /// Brute-force argmax over the lattice grid in the cell's bounds.
  [[nodiscard]] double brute_force(std::size_t s, int r, int c) const;
  /// One MH step of slot s (global column gc; row_key from detail::row_key()), working on the
  /// padded local copy hl_ at index i.
  void mh_step(std::size_t s, std::size_t i, std::int64_t gc, std::uint64_t row_key);
  /// Sets active_ to the local bounding box of the sampled cells (O(cells / 8) per row scan).
  void update_active_box();
  void gather_local();
  void scatter_local();

  template <typename F>
  void parallel(F&& fn) {
    if (pool_) {
      pool_->run(std::forward<F>(fn));
    } else {
      fn(0);
    }
  }
  [[nodiscard]] int participants() const noexcept { return pool_ ? pool_->size() : 1; }

  GroundGridParams params_;
  RollingWindow window_;
  Position2 anchor_;
  std::unique_ptr<detail::ThreadPool> pool_;
  detail::ShiftTables tables_;
  double inv_two_sigma2_ = 0.0;

  // Per storage slot (structure of arrays).
  std::vector<double> h_;   ///< Current MH state [m]; NaN without a state.
  std::vector<double> lo_;  ///< Bounds [m].
  std::vector<double> hi_;
  std::vector<double> base_;    ///< data_term(h_) when kBaseValid.
  std::vector<double> factor_;  ///< Data weighting c(n).
  std::vector<double> weight_;  ///< n: sum of histogram weights.
  std::vector<double> mean_;    ///< Averaged samples.
  std::vector<double> var_;
  std::vector<std::uint32_t> nsamp_;
  std::vector<std::uint32_t> generation_;  ///< Bumped on reset (invalidates frame records).
  std::vector<std::int32_t> own_min_;      ///< Lowest / highest non-empty bin (if any).
  std::vector<std::int32_t> own_max_;
  std::vector<CellState> state_;
  std::vector<std::uint8_t> flags_;
  std::vector<std::vector<detail::HistogramEntry>> hist_;

  // Window position -> slots.
  std::vector<std::size_t> row_base_;  ///< Local row -> slot of its column 0 offset.
  std::vector<std::size_t> col_slot_;  ///< Local column -> slot offset.

  std::vector<std::uint32_t> dirty_;    ///< Slots whose histogram changed.
  std::vector<std::uint32_t> pending_;  ///< Pending slots, local row-major order.
  bool structure_dirty_ = true;
  /// Cells whose own data changed since the last refresh_structure() (global rectangles); the
  /// bounds and states of those within max(bound_radius, bridge_radius) are recomputed.
  std::vector<GlobalRect> changed_;
  bool changed_all_ = true;  ///< Recompute every cell (first refresh, big jumps, many changes).
  std::vector<LocalRect> regions_;           ///< refresh_structure() scratch.
  std::vector<std::uint32_t> pending_next_;  ///< refresh_structure() scratch (swapped).

  std::vector<std::vector<FrameRecord>> ring_;  ///< horizon_frames frames (if > 0).
  std::size_t ring_head_ = 0;                   ///< Oldest frame.
  std::size_t ring_count_ = 0;

  // Scratch for refresh_structure() (local order).
  std::vector<std::int32_t> local_min_, local_max_, min_a_, max_a_, min_b_, max_b_, tmp_;
  /// Per-participant scratch: a slot list (dirty or pending) and filter buffers.
  struct ThreadScratch {
    std::vector<std::uint32_t> list;
    std::vector<std::int32_t> g, h;
  };
  std::vector<ThreadScratch> scratch_;
  // Scratch for add_frame(): per point slot / bin / weight, and the counting sort by slot.
  std::vector<std::uint32_t> point_slot_;
  std::vector<std::int32_t> point_bin_;
  std::vector<float> point_weight_;
  std::vector<std::uint32_t> slot_start_;
  std::vector<std::uint32_t> range_total_;
  std::vector<int> row_first_, row_last_;  ///< update_active_box() scratch.  ///< Points per
                                           ///< participant's slot range (prefix).
  std::vector<std::uint32_t> order_;
  std::vector<double> init_result_;
  /// States in local order, padded by a NaN border: (rows + 2) x (cols + 2), read and written by
  /// the sweeps (neighbours at fixed offsets), copied from / to h_ around them.
  std::vector<double> hl_;
  /// Local rows [r0, r1) and columns [c0, c1) holding every sampled cell: the sweeps, the
  /// sample averaging and the copies to / from hl_ (box plus a 1-cell margin) visit only these, so
  /// an update costs in proportion to the observed area, not to the window.
  struct Box {
    int r0 = 0, r1 = 0, c0 = 0, c1 = 0;
  } active_;

  std::uint64_t sweeps_ = 0;
  std::uint64_t frames_added_ = 0;
  double sweep_ms_estimate_ = 0.0;
  std::uint64_t seed_key_ = 0;
  detail::NormalZiggurat normal_;
  detail::ExponentialZiggurat exponential_;
};

// ---- definitions ------------------------------------------------------------------------

template <typename Model>
GroundGrid<Model>::GroundGrid(const GroundGridParams& params, const Position2& anchor)
    : params_((params.validate(), params)),
      window_(params.resolution, params.cols, params.rows, anchor),
      anchor_(anchor) {
  const std::size_t n = window_.size();
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  h_.assign(n, kNaN);
  lo_.assign(n, kNaN);
  hi_.assign(n, kNaN);
  base_.assign(n, 0.0);
  factor_.assign(n, 0.0);
  weight_.assign(n, 0.0);
  mean_.assign(n, 0.0);
  var_.assign(n, 0.0);
  nsamp_.assign(n, 0U);
  generation_.assign(n, 0U);
  own_min_.assign(n, std::numeric_limits<std::int32_t>::max());
  own_max_.assign(n, std::numeric_limits<std::int32_t>::min());
  state_.assign(n, CellState::kUnknown);
  flags_.assign(n, 0U);
  hist_.resize(n);
  if (params_.threads > 1) pool_ = std::make_unique<detail::ThreadPool>(params_.threads);
  scratch_.resize(static_cast<std::size_t>(params_.threads));
  if (params_.horizon_frames > 0) ring_.resize(static_cast<std::size_t>(params_.horizon_frames));
  inv_two_sigma2_ = 1.0 / (2.0 * params_.sigma_g * params_.sigma_g);
  seed_key_ = detail::seed_key(params_.seed);
  window_.move_to({0, 0});
  update_maps();
}

template <typename Model>
void GroundGrid<Model>::update_maps() {
  const GlobalCell f = window_.first_cell();
  const std::int64_t cols = params_.cols;
  const std::int64_t rows = params_.rows;
  const auto pmod = [](std::int64_t a, std::int64_t m) {
    return ((a % m) + m) % m;
  };
  row_base_.resize(static_cast<std::size_t>(rows));
  col_slot_.resize(static_cast<std::size_t>(cols));
  for (std::int64_t r = 0; r < rows; ++r) {
    row_base_[static_cast<std::size_t>(r)] = static_cast<std::size_t>(pmod(f.row + r, rows) * cols);
  }
  for (std::int64_t c = 0; c < cols; ++c) {
    col_slot_[static_cast<std::size_t>(c)] = static_cast<std::size_t>(pmod(f.col + c, cols));
  }
}

template <typename Model>
void GroundGrid<Model>::center_on(const Position2& xy) {
  if (!xy.allFinite()) throw std::invalid_argument("GroundGrid::center_on: non-finite position");
  const GlobalCell before = window_.first_cell();
  const std::vector<std::size_t> entered = window_.center_on(xy);
  for (const std::size_t s : entered) reset_slot(s);
  if (!entered.empty()) {
    structure_dirty_ = true;
    // The cells that entered and those that left: the symmetric difference of the two windows,
    // as a column band and a row band of each (overlapping at the corners).
    const GlobalCell after = window_.first_cell();
    const std::int64_t cols = params_.cols;
    const std::int64_t rows = params_.rows;
    const std::int64_t dx = after.col - before.col;
    const std::int64_t dy = after.row - before.row;
    if (std::abs(dx) >= cols || std::abs(dy) >= rows) {
      changed_all_ = true;
    } else {
      for (int k = 0; k < 2; ++k) {
        const GlobalCell& f = k == 0 ? before : after;  // this window
        const GlobalCell& o = k == 0 ? after : before;  // the other one
        if (dx != 0) {                                  // f's columns outside o
          const std::int64_t c0 = f.col < o.col ? f.col : o.col + cols;
          const std::int64_t c1 = f.col < o.col ? o.col : f.col + cols;
          mark_changed({c0, c1, f.row, f.row + rows});
        }
        if (dy != 0) {  // f's rows outside o
          const std::int64_t r0 = f.row < o.row ? f.row : o.row + rows;
          const std::int64_t r1 = f.row < o.row ? o.row : f.row + rows;
          mark_changed({f.col, f.col + cols, r0, r1});
        }
      }
    }
  }
  update_maps();
}

template <typename Model>
void GroundGrid<Model>::reset_slot(std::size_t s) {
  hist_[s].clear();  // keeps its capacity: no reallocation when the slot fills again
  weight_[s] = 0.0;
  factor_[s] = 0.0;
  own_min_[s] = std::numeric_limits<std::int32_t>::max();
  own_max_[s] = std::numeric_limits<std::int32_t>::min();
  h_[s] = std::numeric_limits<double>::quiet_NaN();
  lo_[s] = std::numeric_limits<double>::quiet_NaN();
  hi_[s] = std::numeric_limits<double>::quiet_NaN();
  mean_[s] = 0.0;
  var_[s] = 0.0;
  nsamp_[s] = 0U;
  state_[s] = CellState::kUnknown;
  flags_[s] = static_cast<std::uint8_t>(flags_[s] & kDirty);  // may still be listed in dirty_
  ++generation_[s];
}

template <typename Model>
void GroundGrid<Model>::mark_dirty(std::size_t s, std::vector<std::uint32_t>& dirty) {
  if ((flags_[s] & kDirty) == 0) {
    flags_[s] = static_cast<std::uint8_t>(flags_[s] | kDirty);
    dirty.push_back(static_cast<std::uint32_t>(s));
  }
}

template <typename Model>
void GroundGrid<Model>::add_point(std::size_t s,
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

template <typename Model>
void GroundGrid<Model>::remove_point(std::size_t s,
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

template <typename Model>
template <typename Source>
std::size_t GroundGrid<Model>::add_frame(const Source& world_points) {
  traits::require_point_source<Source>();
  // 1. Slot, bin and weight of every point (in parallel over points: the source is only read).
  const std::size_t n = traits::size(world_points);
  if (n >= kNoSlot) throw std::invalid_argument("GroundGrid::add_frame: too many points");
  point_slot_.resize(n);
  point_bin_.resize(n);
  point_weight_.resize(n);
  const double bin = params_.bin_size;
  const double res = params_.resolution;
  const GlobalCell first = window_.first_cell();
  constexpr double kMaxBin = 1073741824.0;  // 2^30: heights beyond +-2^30 bins are dropped
  parallel([&](int t) {
    const detail::Range range = detail::split_range(n, participants(), t);
    for (std::size_t i = range.begin; i < range.end; ++i) {
      point_slot_[i] = kNoSlot;
      const Eigen::Vector3d p = traits::point(world_points, i);
      if (!p.allFinite()) continue;
      const double w = traits::weight(world_points, i);
      if (!(w > 0.0) || !std::isfinite(w)) continue;
      // The window's own cell convention (RollingWindow::global_cell_of: floor((x - anchor) /
      // resolution)), without its modulo.
      const double gx = (p.x() - anchor_.x()) / res;
      const double gy = (p.y() - anchor_.y()) / res;
      if (!(std::abs(gx) < 0x1.0p61 && std::abs(gy) < 0x1.0p61)) continue;
      const std::int64_t lc = detail::floor_to_int(gx) - first.col;
      const std::int64_t lr = detail::floor_to_int(gy) - first.row;
      if (lc < 0 || lr < 0 || lc >= params_.cols || lr >= params_.rows) continue;
      const double zb = p.z() / bin;
      if (!(std::abs(zb) < kMaxBin)) continue;
      point_slot_[i] = static_cast<std::uint32_t>(row_base_[static_cast<std::size_t>(lr)] +
                                                  col_slot_[static_cast<std::size_t>(lc)]);
      point_bin_[i] = static_cast<std::int32_t>(detail::floor_to_int(zb));
      point_weight_[i] = static_cast<float>(w);
    }
  });
  // 2. Stable counting sort by slot: cells are then filled in storage order (cache friendly)
  // and each participant owns a contiguous slot range. Each participant counts and scatters
  // only the points of its own slot range (reading every point's slot), so the sort runs in
  // parallel without merging and its output does not depend on the thread count.
  const std::size_t cells = window_.size();
  slot_start_.resize(cells + 1);
  const auto parts = static_cast<std::size_t>(participants());
  range_total_.assign(parts + 1, 0U);
  parallel([&](int t) {
    const detail::Range slots = detail::split_range(cells, participants(), t);
    for (std::size_t s = slots.begin; s < slots.end; ++s) slot_start_[s + 1] = 0U;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t s = point_slot_[i];
      if (s >= slots.begin && s < slots.end) ++slot_start_[s + 1];
    }
    std::uint32_t total = 0;  // exclusive prefix within the range, relative to its start
    for (std::size_t s = slots.begin; s < slots.end; ++s) {
      const std::uint32_t k = slot_start_[s + 1];
      slot_start_[s + 1] = total;
      total += k;
    }
    range_total_[static_cast<std::size_t>(t) + 1] = total;
  });
  for (std::size_t t = 0; t < parts; ++t) range_total_[t + 1] += range_total_[t];
  const std::size_t binned = range_total_[parts];
  order_.resize(binned);
  parallel([&](int t) {
    const detail::Range slots = detail::split_range(cells, participants(), t);
    const std::uint32_t offset = range_total_[static_cast<std::size_t>(t)];
    // slot_start_[s + 1] holds the relative start of slot s: used as its cursor, it ends as the
    // relative end of s = the start of s + 1; then the range's starts are made absolute.
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t s = point_slot_[i];
      if (s >= slots.begin && s < slots.end) {
        order_[offset + slot_start_[s + 1]++] = static_cast<std::uint32_t>(i);
      }
    }
    for (std::size_t s = slots.begin + 1; s <= slots.end; ++s) slot_start_[s] += offset;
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
  parallel([&](int t) {
    std::vector<std::uint32_t>& dirty = scratch_[static_cast<std::size_t>(t)].list;
    dirty.clear();
    const detail::Range slots = detail::split_range(cells, participants(), t);
    if (expired != nullptr) {
      const auto by_slot = [](const FrameRecord& r, std::size_t s) {
        return r.slot < s;
      };
      const auto b = std::lower_bound(expired->begin(), expired->end(), slots.begin, by_slot);
      const auto e = std::lower_bound(b, expired->end(), slots.end, by_slot);
      for (auto r = b; r != e; ++r) {
        if (generation_[r->slot] == r->generation) remove_point(r->slot, r->bin, r->weight, dirty);
      }
    }
    for (std::size_t k = slot_start_[slots.begin]; k < slot_start_[slots.end]; ++k) {
      const std::uint32_t i = order_[k];
      const std::uint32_t s = point_slot_[i];
      add_point(s, point_bin_[i], point_weight_[i], dirty);
      if (records != nullptr) (*records)[k] = {s, generation_[s], point_bin_[i], point_weight_[i]};
    }
  });
  for (const ThreadScratch& sc : scratch_)
    dirty_.insert(dirty_.end(), sc.list.begin(), sc.list.end());
  ++frames_added_;
  update_dirty_cells();
  refresh_structure();
  return binned;
}

template <typename Model>
void GroundGrid<Model>::update_dirty_cells() {
  parallel([&](int t) {
    const detail::Range range = detail::split_range(dirty_.size(), participants(), t);
    for (std::size_t k = range.begin; k < range.end; ++k) {
      const std::uint32_t s = dirty_[k];
      const std::vector<detail::HistogramEntry>& entries = hist_[s];
      double w = 0.0;
      std::int32_t lo = std::numeric_limits<std::int32_t>::max();
      std::int32_t hi = std::numeric_limits<std::int32_t>::min();
      for (const detail::HistogramEntry& e : entries) {
        w += e.weight;
        lo = std::min(lo, e.bin);
        hi = std::max(hi, e.bin);
      }
      weight_[s] = w;
      own_min_[s] = lo;
      own_max_[s] = hi;
      double factor = 0.0;
      if (!entries.empty() && w > 0.0) {
        switch (params_.weighting) {
          case DataWeighting::kNormalised:
            factor = 1.0 / w;
            break;
          case DataWeighting::kCountWeighted:
            factor = 1.0;
            break;
          case DataWeighting::kTempered:
            factor = std::min(w, params_.tempering_count) / w;
            break;
        }
      }
      factor_[s] = factor;
      flags_[s] = static_cast<std::uint8_t>(flags_[s] & ~(kDirty | kBaseValid));
    }
  });
  if (!dirty_.empty()) {
    structure_dirty_ = true;
    GlobalRect box{
        std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min(),
        std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min()};
    for (const std::uint32_t s : dirty_) {
      const GlobalCell g = window_.cell_in_slot(s);
      box.c0 = std::min(box.c0, g.col);
      box.c1 = std::max(box.c1, g.col + 1);
      box.r0 = std::min(box.r0, g.row);
      box.r1 = std::max(box.r1, g.row + 1);
    }
    mark_changed(box);
  }
  dirty_.clear();
}

template <typename Model>
void GroundGrid<Model>::mark_changed(const GlobalRect& g) {
  if (changed_all_ || g.c0 >= g.c1 || g.r0 >= g.r1) return;
  constexpr std::size_t kMaxRects = 16;  // beyond: one full refresh is simpler and as fast
  if (changed_.size() >= kMaxRects) {
    changed_all_ = true;
    changed_.clear();
    return;
  }
  changed_.push_back(g);
}

template <typename Model>
void GroundGrid<Model>::refresh_structure() {
  if (!structure_dirty_) return;
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const std::size_t n = cols * rows;
  local_min_.resize(n);
  local_max_.resize(n);
  min_a_.resize(n);
  max_a_.resize(n);
  min_b_.resize(n);
  max_b_.resize(n);
  tmp_.resize(n);
  // A cell's bounds and state depend on the own data of the cells within R of it: only the
  // changed rectangles dilated by R are recomputed (the same result as recomputing all).
  const auto radius =
      static_cast<std::int64_t>(std::max(params_.bound_radius, params_.bridge_radius));
  std::vector<LocalRect>& regions = regions_;
  regions.clear();
  std::size_t area = 0;
  if (!changed_all_) {
    const GlobalCell f = window_.first_cell();
    for (const GlobalRect& g : changed_) {
      const std::int64_t c0 = std::max<std::int64_t>(g.c0 - radius - f.col, 0);
      const std::int64_t c1 = std::min<std::int64_t>(g.c1 + radius - f.col, params_.cols);
      const std::int64_t r0 = std::max<std::int64_t>(g.r0 - radius - f.row, 0);
      const std::int64_t r1 = std::min<std::int64_t>(g.r1 + radius - f.row, params_.rows);
      if (c0 >= c1 || r0 >= r1) continue;
      regions.push_back({static_cast<std::size_t>(c0), static_cast<std::size_t>(c1),
                         static_cast<std::size_t>(r0), static_cast<std::size_t>(r1)});
      area += regions.back().size();
    }
  }
  if (changed_all_ || area >= n / 2) regions.assign(1, LocalRect{0, cols, 0, rows});
  std::vector<std::uint32_t>& pending = pending_next_;
  pending.clear();
  if (regions.size() == 1 && regions.front().size() == n) {
    pending_.clear();  // every cell is reclassified
  } else {
    for (const std::uint32_t sl : pending_) {  // keep the still-pending ones from before
      if (state_[sl] == CellState::kPending) pending.push_back(sl);
    }
  }
  for (const LocalRect& q : regions) refresh_region(q, pending);
  // A cell in several regions is listed once; the order does not matter (initialisation is a
  // Jacobi pass per stage), so the slot order is used.
  std::sort(pending.begin(), pending.end());
  pending.erase(std::unique(pending.begin(), pending.end()), pending.end());
  pending_.swap(pending);
  changed_.clear();
  changed_all_ = false;
  structure_dirty_ = false;
}

template <typename Model>
void GroundGrid<Model>::refresh_region(const LocalRect& q, std::vector<std::uint32_t>& pending) {
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  const auto radius =
      static_cast<std::size_t>(std::max(params_.bound_radius, params_.bridge_radius));
  // Input region: q dilated by the radius, within the window (whose edges are real edges).
  const std::size_t ic0 = q.c0 > radius ? q.c0 - radius : 0;
  const std::size_t ic1 = std::min(q.c1 + radius, cols);
  const std::size_t ir0 = q.r0 > radius ? q.r0 - radius : 0;
  const std::size_t ir1 = std::min(q.r1 + radius, rows);
  parallel([&](int t) {
    const detail::Range range = detail::split_range(ir1 - ir0, participants(), t);
    for (std::size_t r = ir0 + range.begin; r < ir0 + range.end; ++r) {
      for (std::size_t c = ic0; c < ic1; ++c) {
        const std::size_t s = row_base_[r] + col_slot_[c];
        local_min_[r * cols + c] = own_min_[s];
        local_max_[r * cols + c] = own_max_[s];
      }
    }
  });
  const auto min_op = [](std::int32_t a, std::int32_t b) {
    return a < b ? a : b;
  };
  const auto max_op = [](std::int32_t a, std::int32_t b) {
    return a > b ? a : b;
  };
  // Separable box filters: the row pass over the input rows and columns into tmp_ (valid in
  // q's columns), then the column pass over q's columns (valid in q's rows), each in parallel.
  const auto filter = [&](const std::vector<std::int32_t>& in, std::size_t r_filter,
                          std::int32_t identity, auto op, std::vector<std::int32_t>& out) {
    parallel([&](int t) {
      ThreadScratch& sc = scratch_[static_cast<std::size_t>(t)];
      const detail::Range range = detail::split_range(ir1 - ir0, participants(), t);
      for (std::size_t r = ir0 + range.begin; r < ir0 + range.end; ++r) {
        detail::line_filter(in.data() + r * cols + ic0, 1, tmp_.data() + r * cols + ic0, 1,
                            ic1 - ic0, r_filter, identity, op, sc.g, sc.h);
      }
    });
    parallel([&](int t) {
      ThreadScratch& sc = scratch_[static_cast<std::size_t>(t)];
      const detail::Range range = detail::split_range(q.c1 - q.c0, participants(), t);
      for (std::size_t c = q.c0 + range.begin; c < q.c0 + range.end; ++c) {
        detail::line_filter(tmp_.data() + ir0 * cols + c, cols, out.data() + ir0 * cols + c, cols,
                            ir1 - ir0, r_filter, identity, op, sc.g, sc.h);
      }
    });
  };
  const auto ra = static_cast<std::size_t>(params_.bound_radius);
  const auto rb = static_cast<std::size_t>(params_.bridge_radius);
  filter(local_min_, ra, kMax, min_op, min_a_);
  filter(local_max_, ra, kMin, max_op, max_a_);
  filter(local_min_, rb, kMax, min_op, min_b_);
  filter(local_max_, rb, kMin, max_op, max_b_);

  const double bin = params_.bin_size;
  parallel([&](int t) {
    std::vector<std::uint32_t>& list = scratch_[static_cast<std::size_t>(t)].list;
    list.clear();
    const detail::Range range = detail::split_range(q.r1 - q.r0, participants(), t);
    for (std::size_t r = q.r0 + range.begin; r < q.r0 + range.end; ++r) {
      classify_row(r, q.c0, q.c1, cols, bin, list);
    }
  });
  for (const ThreadScratch& sc : scratch_)
    pending.insert(pending.end(), sc.list.begin(), sc.list.end());
}

template <typename Model>
void GroundGrid<Model>::classify_row(std::size_t r,
                                     std::size_t c0,
                                     std::size_t c1,
                                     std::size_t cols,
                                     double bin,
                                     std::vector<std::uint32_t>& pending) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  for (std::size_t c = c0; c < c1; ++c) {
    const std::size_t li = r * cols + c;
    const std::size_t s = row_base_[r] + col_slot_[c];
    const bool own = !hist_[s].empty();
    const bool support = min_b_[li] != kMax;
    const CellState st = state_[s];
    const bool ever = (flags_[s] & kEverObserved) != 0;
    double lo = lo_[s];
    double hi = hi_[s];
    if (own) {
      lo = static_cast<double>(min_a_[li]) * bin - params_.bound_below;
      hi = static_cast<double>(max_a_[li] + 1) * bin + params_.bound_above;
    } else if (support) {
      lo = static_cast<double>(min_b_[li]) * bin - params_.bound_below;
      hi = static_cast<double>(max_b_[li] + 1) * bin + params_.bound_above;
    }
    CellState next = CellState::kUnknown;
    if (own) {
      next = (st == CellState::kObserved || (st == CellState::kFrozen && ever))
                 ? CellState::kObserved
                 : CellState::kPending;
      flags_[s] = static_cast<std::uint8_t>(flags_[s] | kEverObserved);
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
      next = has_state(s) ? CellState::kFrozen : CellState::kUnknown;
    }

    if (next == CellState::kFrozen) {
      if (st != CellState::kFrozen && nsamp_[s] > 0U) h_[s] = mean_[s];
    } else if (next == CellState::kObserved || next == CellState::kBridged) {
      lo_[s] = lo;
      hi_[s] = hi;
      if (h_[s] < lo || h_[s] > hi) {
        h_[s] = std::clamp(h_[s], lo, hi);
        flags_[s] = static_cast<std::uint8_t>(flags_[s] & ~kBaseValid);
      }
    } else if (next == CellState::kPending) {
      lo_[s] = lo;
      hi_[s] = hi;
      h_[s] = std::numeric_limits<double>::quiet_NaN();
      flags_[s] = static_cast<std::uint8_t>(flags_[s] & ~kBaseValid);
      pending.push_back(static_cast<std::uint32_t>(s));
    } else {
      h_[s] = std::numeric_limits<double>::quiet_NaN();
      lo_[s] = std::numeric_limits<double>::quiet_NaN();
      hi_[s] = std::numeric_limits<double>::quiet_NaN();
    }
    state_[s] = next;
  }
}

template <typename Model>
void GroundGrid<Model>::prepare_model(const Model& model) {
  if (!(std::abs(model.bin_size() - params_.bin_size) <= 1e-9 * params_.bin_size)) {
    throw std::invalid_argument(
        "GroundGrid: the model's bin_size (" + std::to_string(model.bin_size()) +
        ") differs from GroundGridParams.bin_size (" + std::to_string(params_.bin_size) + ")");
  }
  if (tables_.assign(model)) {
    for (std::uint8_t& f : flags_) f = static_cast<std::uint8_t>(f & ~kBaseValid);
  }
}

template <typename Model>
bool GroundGrid<Model>::neighbour_mean(int r, int c, double& mean) const noexcept {
  // A cell has a state exactly when h_ is not NaN; summed in a fixed order (deterministic).
  double sum = 0.0;
  int count = 0;
  const auto take = [&](std::size_t s) {
    const double v = h_[s];
    const bool known = v == v;
    sum += known ? v : 0.0;
    count += known ? 1 : 0;
  };
  if (r > 0 && c > 0 && r + 1 < params_.rows && c + 1 < params_.cols) {
    const std::size_t up = row_base_[static_cast<std::size_t>(r - 1)];
    const std::size_t mid = row_base_[static_cast<std::size_t>(r)];
    const std::size_t down = row_base_[static_cast<std::size_t>(r + 1)];
    const std::size_t left = col_slot_[static_cast<std::size_t>(c - 1)];
    const std::size_t centre = col_slot_[static_cast<std::size_t>(c)];
    const std::size_t right = col_slot_[static_cast<std::size_t>(c + 1)];
    take(up + left);
    take(up + centre);
    take(up + right);
    take(mid + left);
    take(mid + right);
    take(down + left);
    take(down + centre);
    take(down + right);
  } else {
    for (int dr = -1; dr <= 1; ++dr) {
      const int rr = r + dr;
      if (rr < 0 || rr >= params_.rows) continue;
      const std::size_t base = row_base_[static_cast<std::size_t>(rr)];
      for (int dc = -1; dc <= 1; ++dc) {
        const int cc = c + dc;
        if ((dr == 0 && dc == 0) || cc < 0 || cc >= params_.cols) continue;
        take(base + col_slot_[static_cast<std::size_t>(cc)]);
      }
    }
  }
  if (count == 0) return false;
  mean = sum / static_cast<double>(count);
  return true;
}

template <typename Model>
double GroundGrid<Model>::brute_force(std::size_t s, int r, int c) const {
  double m = 0.0;
  const bool smooth = neighbour_mean(r, c, m);
  const double lo = lo_[s];
  const double hi = hi_[s];
  const double sub = static_cast<double>(params_.init_subdivisions);
  const double step = params_.bin_size / sub;
  const double off = tables_.min_offset();
  // Candidates h = g * bin_size / init_subdivisions - min_offset (Eq. 3 has its kinks there).
  const double g0 = std::ceil((lo + off) / step);
  const double g1 = std::floor((hi + off) / step);
  double best = -std::numeric_limits<double>::infinity();
  double best_h = std::clamp(0.5 * (lo + hi), lo, hi);
  for (double g = g0; g <= g1; g += 1.0) {
    const double h = g * step - off;
    if (h < lo || h > hi) continue;
    double v = prior_data(s, h, tables_);
    if (smooth) v -= (h - m) * (h - m) * inv_two_sigma2_;
    if (v > best) {
      best = v;
      best_h = h;
    }
  }
  return best_h;
}

template <typename Model>
std::size_t GroundGrid<Model>::initialise_pending() {
  if (pending_.empty()) return 0;
  std::vector<std::uint32_t> observed;
  std::vector<std::uint32_t> bridged;
  for (const std::uint32_t s : pending_) (hist_[s].empty() ? bridged : observed).push_back(s);
  std::vector<double> base;
  const auto run_pass = [&](const std::vector<std::uint32_t>& list) {
    // Jacobi: every cell of the pass sees only the states from before the pass.
    init_result_.resize(list.size());
    base.resize(list.size());
    parallel([&](int t) {
      const detail::Range range = detail::split_range(list.size(), participants(), t);
      for (std::size_t i = range.begin; i < range.end; ++i) {
        const std::size_t s = list[i];
        const CellIndex lc = local_of_slot(s);
        init_result_[i] = brute_force(s, lc.row, lc.col);
        base[i] = data_term(s, init_result_[i], tables_);
      }
    });
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::size_t s = list[i];
      h_[s] = init_result_[i];
      base_[s] = base[i];
      flags_[s] = static_cast<std::uint8_t>(flags_[s] | kBaseValid);
      state_[s] = hist_[s].empty() ? CellState::kBridged : CellState::kObserved;
      nsamp_[s] = 0U;
      mean_[s] = 0.0;
      var_[s] = 0.0;
    }
  };
  run_pass(observed);
  std::size_t done = observed.size();
  std::vector<std::uint32_t> ready;
  std::vector<std::uint32_t> rest;
  while (!bridged.empty()) {  // bridged cells, ring by ring outwards from cells with a state
    ready.clear();
    rest.clear();
    for (const std::uint32_t s : bridged) {
      const CellIndex lc = local_of_slot(s);
      double m = 0.0;
      (neighbour_mean(lc.row, lc.col, m) ? ready : rest).push_back(s);
    }
    if (ready.empty()) break;
    run_pass(ready);
    done += ready.size();
    bridged.swap(rest);
  }
  pending_ = bridged;  // unreachable this time (retried on the next call)
  return done;
}

template <typename Model>
std::size_t GroundGrid<Model>::initialise_new_cells(const Model& model) {
  prepare_model(model);
  update_dirty_cells();
  refresh_structure();
  return initialise_pending();
}

template <typename Model>
void GroundGrid<Model>::compute_bases() {
  parallel([&](int t) {
    const detail::Range range = detail::split_range(h_.size(), participants(), t);
    for (std::size_t s = range.begin; s < range.end; ++s) {
      if (!sampled(s) || (flags_[s] & kBaseValid) != 0) continue;
      base_[s] = data_term(s, h_[s], tables_);
      flags_[s] = static_cast<std::uint8_t>(flags_[s] | kBaseValid);
    }
  });
}

template <typename Model>
void GroundGrid<Model>::update_active_box() {
  const int rows = params_.rows;
  const int cols = params_.cols;
  // Per row: first and last sampled column (cols / -1 when none), in parallel over rows.
  row_first_.resize(static_cast<std::size_t>(rows));
  row_last_.resize(static_cast<std::size_t>(rows));
  parallel([&](int t) {
    const detail::Range range =
        detail::split_range(static_cast<std::size_t>(rows), participants(), t);
    for (std::size_t r = range.begin; r < range.end; ++r) {
      const std::size_t base = row_base_[r];
      int first = cols;
      int last = -1;
      for (int c = 0; c < cols; ++c) {
        if (sampled(base + col_slot_[static_cast<std::size_t>(c)])) {
          first = c;
          break;
        }
      }
      for (int c = cols - 1; c >= first; --c) {
        if (sampled(base + col_slot_[static_cast<std::size_t>(c)])) {
          last = c;
          break;
        }
      }
      row_first_[r] = first;
      row_last_[r] = last;
    }
  });
  Box box{rows, 0, cols, 0};
  for (int r = 0; r < rows; ++r) {
    const auto i = static_cast<std::size_t>(r);
    if (row_last_[i] < 0) continue;
    box.r0 = std::min(box.r0, r);
    box.r1 = r + 1;
    box.c0 = std::min(box.c0, row_first_[i]);
    box.c1 = std::max(box.c1, row_last_[i] + 1);
  }
  if (box.r1 <= box.r0) box = Box{};
  active_ = box;
}

template <typename Model>
void GroundGrid<Model>::gather_local() {
  const auto cols = static_cast<std::size_t>(params_.cols);
  const auto rows = static_cast<std::size_t>(params_.rows);
  const std::size_t w = cols + 2;
  // The border stays NaN; inside, only the active box and its 1-cell margin are read by the
  // sweeps, so only they are copied (the rest of hl_ may hold stale states).
  if (hl_.size() != w * (rows + 2))
    hl_.assign(w * (rows + 2), std::numeric_limits<double>::quiet_NaN());
  if (active_.r1 <= active_.r0) return;
  const auto r0 = static_cast<std::size_t>(std::max(active_.r0 - 1, 0));
  const auto r1 = static_cast<std::size_t>(std::min(active_.r1 + 1, params_.rows));
  const auto c0 = static_cast<std::size_t>(std::max(active_.c0 - 1, 0));
  const auto c1 = static_cast<std::size_t>(std::min(active_.c1 + 1, params_.cols));
  parallel([&](int t) {
    const detail::Range range = detail::split_range(r1 - r0, participants(), t);
    for (std::size_t r = r0 + range.begin; r < r0 + range.end; ++r) {
      for (std::size_t c = c0; c < c1; ++c) {
        hl_[(r + 1) * w + c + 1] = h_[row_base_[r] + col_slot_[c]];
      }
    }
  });
}

template <typename Model>
void GroundGrid<Model>::scatter_local() {
  const auto cols = static_cast<std::size_t>(params_.cols);
  const std::size_t w = cols + 2;
  if (active_.r1 <= active_.r0) return;
  const auto r0 = static_cast<std::size_t>(active_.r0);
  const auto c0 = static_cast<std::size_t>(active_.c0);
  const auto c1 = static_cast<std::size_t>(active_.c1);
  parallel([&](int t) {
    const detail::Range range =
        detail::split_range(static_cast<std::size_t>(active_.r1) - r0, participants(), t);
    for (std::size_t r = r0 + range.begin; r < r0 + range.end; ++r) {
      for (std::size_t c = c0; c < c1; ++c) {
        const std::size_t s = row_base_[r] + col_slot_[c];
        if (sampled(s)) h_[s] = hl_[(r + 1) * w + c + 1];
      }
    }
  });
}

template <typename Model>
void GroundGrid<Model>::mh_step(std::size_t s,
                                std::size_t i,
                                std::int64_t gc,
                                std::uint64_t row_key) {
  detail::CounterRng rng(detail::cell_key(row_key, gc));
  double* p = hl_.data() + i;
  const double h = *p;
  const double hp = h + params_.proposal_sigma * normal_(rng);  // symmetric proposal
  if (!(hp >= lo_[s] && hp <= hi_[s])) return;  // outside the bounds: probability 0, reject
  // Metropolis acceptance with probability min(1, exp(d)), d = d1 + d2: accept iff d > -E for
  // E ~ Exp(1). d1, the change of prior (Eq. 2) + smoothing (Eq. 4), is cheap; d2, the change of
  // the O(bins) data term (Eq. 3), is bounded above by data_cap - base_ (data_cap: the largest
  // value the data term can take). When d1 + that bound <= -E the step is rejected without
  // evaluating the data term: the same decision as computing d2 (exact early rejection), taken
  // for most proposals, which the 3 cm smoothing makes unlikely.
  const double e = exponential_(rng);
  double d1 = -params_.lambda_g * (hp - h);
  // Eq. (4): mean of the 8 neighbours that have a state (not NaN; the border is NaN), summed
  // in a fixed order.
  const auto w = static_cast<std::ptrdiff_t>(params_.cols) + 2;
  double sum = 0.0;
  int count = 0;
  const auto take = [&](double v) {
    if (v == v) {
      sum += v;
      ++count;
    }
  };
  take(p[-w - 1]);
  take(p[-w]);
  take(p[-w + 1]);
  take(p[-1]);
  take(p[1]);
  take(p[w - 1]);
  take(p[w]);
  take(p[w + 1]);
  if (count > 0) {
    const double m = sum / static_cast<double>(count);
    const double e0 = h - m;
    const double e1 = hp - m;
    d1 += (e0 * e0 - e1 * e1) * inv_two_sigma2_;
  }
  const double old_data = base_[s];
  if (d1 + data_cap(s) - old_data <= -e) return;
  const double new_data = data_term(s, hp, tables_);
  if (d1 + (new_data - old_data) > -e) {
    *p = hp;
    base_[s] = new_data;
  }
}

template <typename Model>
void GroundGrid<Model>::sweep_once() {
  const std::uint64_t sweep = sweeps_;
  const GlobalCell f = window_.first_cell();
  const auto w = static_cast<std::size_t>(params_.cols) + 2;
  // Colour = (global column parity px, global row parity py), visited in the order (0,0),
  // (1,0), (0,1), (1,1): same-colour cells are >= 2 apart, so each colour could be swept in any
  // order. The cells of colour (1, py) in row r depend on colour (0, py) only through row r
  // itself (their other neighbours are in rows of the other parity), so each row does its px = 0
  // cells and then its px = 1 cells: the same result as two full colour passes, with one pass
  // over the row's memory and one barrier per row parity.
  // Only the active box holds sampled cells (first row / column of each parity inside it).
  const Box& box = active_;
  if (box.r1 <= box.r0) {
    ++sweeps_;
    return;
  }
  const auto first_of_parity = [](int from, std::int64_t origin, int parity) {
    return from + static_cast<int>((((parity - origin - from) % 2) + 2) % 2);
  };
  const int c_even = first_of_parity(box.c0, f.col, 0);  // first box column with px = 0
  const int c_odd = first_of_parity(box.c0, f.col, 1);
  for (int py = 0; py < 2; ++py) {
    const int r0 = first_of_parity(box.r0, f.row, py);
    const std::size_t nr = r0 < box.r1 ? static_cast<std::size_t>((box.r1 - r0 + 1) / 2) : 0;
    parallel([&](int t) {
      const detail::Range range = detail::split_range(nr, participants(), t);
      for (std::size_t k = range.begin; k < range.end; ++k) {
        const int r = r0 + 2 * static_cast<int>(k);
        const std::size_t base = row_base_[static_cast<std::size_t>(r)];
        const std::size_t row_i = (static_cast<std::size_t>(r) + 1) * w + 1;
        const std::uint64_t key = detail::row_key(seed_key_, f.row + r, sweep);
        for (const int c0 : {c_even, c_odd}) {
          for (int c = c0; c < box.c1; c += 2) {
            const std::size_t s = base + col_slot_[static_cast<std::size_t>(c)];
            if (c + 2 < box.c1) {  // the next cell's histogram is a separate allocation
              detail::prefetch(hist_[base + col_slot_[static_cast<std::size_t>(c + 2)]].data());
            }
            if (sampled(s)) mh_step(s, row_i + static_cast<std::size_t>(c), f.col + c, key);
          }
        }
      }
    });
  }
  ++sweeps_;
  if (sweep % static_cast<std::uint64_t>(params_.sample_period) == 0) accumulate_samples();
}

template <typename Model>
void GroundGrid<Model>::accumulate_samples() {
  const auto window = static_cast<std::uint32_t>(params_.average_window);
  const auto cols = static_cast<std::size_t>(params_.cols);
  const std::size_t w = cols + 2;
  if (active_.r1 <= active_.r0) return;
  const auto r0 = static_cast<std::size_t>(active_.r0);
  const auto c0 = static_cast<std::size_t>(active_.c0);
  const auto c1 = static_cast<std::size_t>(active_.c1);
  parallel([&](int t) {
    const detail::Range range =
        detail::split_range(static_cast<std::size_t>(active_.r1) - r0, participants(), t);
    for (std::size_t r = r0 + range.begin; r < r0 + range.end; ++r) {
      for (std::size_t c = c0; c < c1; ++c) {
        const std::size_t s = row_base_[r] + col_slot_[c];
        if (!sampled(s)) continue;
        const std::uint32_t n = nsamp_[s] < 0x7FFFFFFFU ? nsamp_[s] + 1U : nsamp_[s];
        // Running mean / variance for n <= window, then exponential averaging (1 / window).
        const double alpha = 1.0 / static_cast<double>(std::min(n, window));
        const double d = hl_[(r + 1) * w + c + 1] - mean_[s];
        mean_[s] += alpha * d;
        var_[s] = (1.0 - alpha) * (var_[s] + alpha * d * d);
        nsamp_[s] = n;
      }
    }
  });
}

template <typename Model>
std::size_t GroundGrid<Model>::resample(const Model& model) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  prepare_model(model);
  update_dirty_cells();
  refresh_structure();
  initialise_pending();
  update_active_box();
  compute_bases();
  gather_local();
  std::size_t done = 0;
  if (params_.budget_ms > 0.0) {
    const auto ms_since = [](Clock::time_point t0) {
      return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    };
    for (;;) {
      if (done > 0 && ms_since(start) + sweep_ms_estimate_ > params_.budget_ms) break;
      const Clock::time_point t0 = Clock::now();
      sweep_once();
      ++done;
      const double dt = ms_since(t0);
      sweep_ms_estimate_ = sweep_ms_estimate_ > 0.0 ? 0.5 * (sweep_ms_estimate_ + dt) : dt;
    }
  } else {
    for (int i = 0; i < params_.sweeps_per_update; ++i) sweep_once();
    done = static_cast<std::size_t>(params_.sweeps_per_update);
  }
  scatter_local();
  return done;
}

template <typename Model>
Grid<float> GroundGrid<Model>::height() const {
  Grid<float> out = make_unknown_grid<float>(geometry());
  for (int r = 0; r < params_.rows; ++r) {
    for (int c = 0; c < params_.cols; ++c) {
      const std::size_t s = slot_local(r, c);
      if (!has_state(s)) continue;
      out(r, c) = static_cast<float>(nsamp_[s] > 0U ? mean_[s] : h_[s]);
    }
  }
  return out;
}

template <typename Model>
Grid<float> GroundGrid<Model>::height_std() const {
  Grid<float> out = make_unknown_grid<float>(geometry());
  for (int r = 0; r < params_.rows; ++r) {
    for (int c = 0; c < params_.cols; ++c) {
      const std::size_t s = slot_local(r, c);
      if (has_state(s) && nsamp_[s] >= 2U) out(r, c) = static_cast<float>(std::sqrt(var_[s]));
    }
  }
  return out;
}

template <typename Model>
Grid<float> GroundGrid<Model>::observation_count() const {
  Grid<float> out(geometry(), 0.0F);
  for (int r = 0; r < params_.rows; ++r) {
    for (int c = 0; c < params_.cols; ++c) {
      out(r, c) = static_cast<float>(weight_[slot_local(r, c)]);
    }
  }
  return out;
}

template <typename Model>
double GroundGrid<Model>::conditional_log_prob(std::size_t slot,
                                               double h,
                                               const Model& model) const {
  if (slot >= h_.size()) throw std::invalid_argument("GroundGrid: slot out of range");
  if (!(std::abs(model.bin_size() - params_.bin_size) <= 1e-9 * params_.bin_size)) {
    throw std::invalid_argument("GroundGrid: the model's bin_size differs from params.bin_size");
  }
  if (std::isnan(lo_[slot])) return std::numeric_limits<double>::quiet_NaN();
  if (!(h >= lo_[slot] && h <= hi_[slot])) return -std::numeric_limits<double>::infinity();
  detail::ShiftTables local;
  const detail::ShiftTables* tables = &tables_;
  if (!tables_.matches(model)) {  // not the model of the last update: build its tables
    local.assign(model);
    tables = &local;
  }
  double v = prior_data(slot, h, *tables);
  const CellIndex lc = local_of_slot(slot);
  double m = 0.0;
  if (neighbour_mean(lc.row, lc.col, m)) v -= (h - m) * (h - m) * inv_two_sigma2_;
  return v;
}

template <typename Model>
std::vector<ObservationBin> GroundGrid<Model>::histogram(std::size_t slot) const {
  std::vector<ObservationBin> out;
  for (const detail::HistogramEntry& e : hist_[slot]) out.push_back({e.bin, e.weight});
  std::sort(out.begin(), out.end(),
            [](const ObservationBin& a, const ObservationBin& b) { return a.bin < b.bin; });
  return out;
}

template <typename Model>
std::size_t GroundGrid<Model>::memory_bytes() const noexcept {
  const auto bytes = [](const auto& v) {
    return v.capacity() * sizeof(v[0]);
  };
  std::size_t total = bytes(h_) + bytes(lo_) + bytes(hi_) + bytes(base_) + bytes(factor_) +
                      bytes(weight_) + bytes(mean_) + bytes(var_) + bytes(nsamp_) +
                      bytes(generation_) + bytes(own_min_) + bytes(own_max_) + bytes(state_) +
                      bytes(flags_) + bytes(hist_) + bytes(row_base_) + bytes(col_slot_) +
                      bytes(dirty_) + bytes(pending_) + bytes(local_min_) + bytes(local_max_) +
                      bytes(min_a_) + bytes(max_a_) + bytes(min_b_) + bytes(max_b_) + bytes(tmp_) +
                      bytes(init_result_) + bytes(hl_) + bytes(point_slot_) + bytes(point_bin_) +
                      bytes(point_weight_) + bytes(slot_start_) + bytes(order_) +
                      bytes(range_total_) + bytes(row_first_) + bytes(row_last_) + bytes(changed_) +
                      bytes(regions_) + bytes(pending_next_);
  for (const ThreadScratch& sc : scratch_) {
    total += bytes(sc.list) + bytes(sc.g) + bytes(sc.h);
  }
  for (const auto& e : hist_) total += e.capacity() * sizeof(detail::HistogramEntry);
  for (const auto& f : ring_) total += f.capacity() * sizeof(FrameRecord);
  return total;
}

}  // namespace undergrowth
