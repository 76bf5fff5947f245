// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GroundGrid: the ground height map of paper section 3.2, inferred by Metropolis-within-Gibbs.
/// A small façade over named parts, each in its own header:
/// - ground_conditional.hpp: the conditional of one cell, Eq. (1)-(4), term by term;
/// - ground/cell_histograms.hpp: the observations O_i (sparse absolute-height histograms) and
///   the frame ring that expires them after horizon_frames;
/// - ground/cell_states.hpp: each cell's state (observed, bridged, frozen, pending, unknown) and
///   height bounds, refreshed only around the cells whose data changed;
/// - ground/cell_chains.hpp: each cell's Markov chain and the average of its samples;
/// - ground/ground_sampler.hpp: the brute-force initialisation and the parallel colour sweeps;
/// - grid/rolling_window.hpp: the window over the global lattice and its slot convention;
/// - detail/workers.hpp: the threads (params.threads participants).
///
/// The estimate is the average of periodic samples (GroundGridParams::sample_period,
/// average_window), its uncertainty their standard deviation. Maps are bit-identical for the
/// same seed and any thread count.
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
#include <type_traits>
#include <utility>
#include <vector>

#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground/cell_chains.hpp"
#include "undergrowth/ground/cell_histograms.hpp"
#include "undergrowth/ground/cell_states.hpp"
#include "undergrowth/ground/ground_sampler.hpp"
#include "undergrowth/ground_conditional.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/height_model.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth {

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
  static_assert(traits::is_ground_model_v<Model>,
                "GroundGrid<Model>: Model must provide bin_size(), min_offset(), log_floor() "
                "and log_table() returning std::vector<double>, as HeightModel does");

 public:
  /// The window starts at global cell (0, 0) of the lattice anchored at `anchor` (world x, y
  /// [m]); call center_on() to place it.
  /// @throws std::invalid_argument for invalid params or anchor.
  explicit GroundGrid(const GroundGridParams& params, const Position2& anchor = Position2::Zero())
      : params_((params.validate(), params)),
        window_(params.resolution, params.cols, params.rows, anchor),
        parts_(std::make_unique<Parts>(params_, window_.size())) {
    window_.move_to({0, 0});
  }

  [[nodiscard]] const GroundGridParams& params() const noexcept { return params_; }
  [[nodiscard]] const RollingWindow& window() const noexcept { return window_; }
  /// Geometry of the current window (world frame); the maps below use it.
  [[nodiscard]] GridGeometry geometry() const noexcept { return window_.geometry(); }

  /// Scrolls the window so that world position `xy` [m] is in its central cell. Cells that stay
  /// keep their state (no copying); cells that enter are reset (unknown, no observations).
  void center_on(const Position2& xy) {
    if (!xy.allFinite()) throw std::invalid_argument("GroundGrid::center_on: non-finite position");
    const GlobalCell before = window_.first_cell();
    const std::vector<std::size_t> entered = window_.center_on(xy);
    for (const std::size_t s : entered) {
      parts_->hist.reset(s);
      parts_->states.reset(s);
      parts_->chains.reset(s);
    }
    if (!entered.empty()) parts_->states.mark_moved(before, window_.first_cell());
  }

  /// Adds one frame of WORLD-frame points (any traits::PointSource; weights honoured, stored in
  /// single precision) to the histograms of the window's cells, then expires the frame that
  /// falls out of the horizon and updates bounds and cell states. Points outside the window,
  /// non-finite, or with a weight that is not > 0 are ignored. Returns the number of points
  /// binned. O(points + changed area). With params().threads > 1 the source's traits::point()
  /// and weight() are called from several threads at once (they must be safe for concurrent
  /// const reads, as every adaptor in undergrowth/traits is). Results do not depend on the
  /// thread count.
  template <typename Source>
  std::size_t add_frame(const Source& world_points) {
    const std::size_t binned = parts_->hist.add_frame(world_points, window_, parts_->workers);
    ++frames_added_;
    refresh();
    return binned;
  }

  /// Initialises every pending cell by brute force (GroundSampler::initialise). Returns cells
  /// initialised.
  /// @throws std::invalid_argument when model.bin_size() != params().bin_size.
  std::size_t initialise_new_cells(const Model& model) {
    parts_->sampler.prepare_model(model, parts_->chains);
    refresh();
    return parts_->sampler.initialise(grid_parts());
  }

  /// Metropolis-within-Gibbs sweeps (params: sweeps_per_update or budget_ms), initialising any
  /// pending cells first. Returns the number of sweeps done.
  /// @throws std::invalid_argument when model.bin_size() != params().bin_size.
  std::size_t resample(const Model& model) {
    const auto start = std::chrono::steady_clock::now();
    initialise_new_cells(model);
    return parts_->sampler.resample(grid_parts(), start);
  }

  /// Estimated ground height [m] (window geometry); NaN where unknown.
  [[nodiscard]] Grid<float> height() const {
    Grid<float> out = make_unknown_grid<float>(geometry());
    for_each_local([&](int r, int c, std::size_t s) {
      if (parts_->states.has_state(s)) out(r, c) = static_cast<float>(parts_->chains.estimate(s));
    });
    return out;
  }
  /// Estimated ground height [m] of the window cell containing world x, y `p` (the value of
  /// height() there); NaN outside the window or where unknown.
  [[nodiscard]] double height_at(const Position2& p) const {
    const std::optional<std::size_t> s = window_.slot_at(p);
    if (!s || !parts_->states.has_state(*s)) return std::numeric_limits<double>::quiet_NaN();
    return parts_->chains.estimate(*s);
  }
  /// Std of the estimate [m]: of the averaged samples, and for a bridged cell also the gap's
  /// random-walk variance (CellStates::bridge_variance()); NaN where unknown or with fewer than
  /// 2 samples.
  [[nodiscard]] Grid<float> height_std() const {
    Grid<float> out = make_unknown_grid<float>(geometry());
    for_each_local([&](int r, int c, std::size_t s) {
      if (parts_->states.has_state(s) && parts_->chains.samples[s] >= 2U) {
        out(r, c) = static_cast<float>(
            std::sqrt(parts_->chains.var[s] + parts_->states.bridge_variance(s)));
      }
    });
    return out;
  }
  /// How deep the estimate lies below what the cell sees [m]: the height of the cell's median
  /// point (the centre of its median bin, CellHistograms::quantile_bin() with q = 0.5) less its
  /// estimate (window geometry); NaN where the cell has no points or no estimate.
  [[nodiscard]] Grid<float> return_depth() const {
    Grid<float> out = make_unknown_grid<float>(geometry());
    std::vector<detail::BinCount> scratch;
    const double bin = params_.bin_size;
    for_each_local([&](int r, int c, std::size_t s) {
      if (!parts_->states.has_state(s) || parts_->hist.empty(s)) return;
      const double h = parts_->chains.estimate(s);
      if (std::isnan(h)) return;
      const std::int32_t k = parts_->hist.quantile_bin(s, 0.5, scratch);
      out(r, c) = static_cast<float>((static_cast<double>(k) + 0.5) * bin - h);
    });
    return out;
  }
  /// Each cell's GroundState (window geometry, as height()): unknown exactly where height() is
  /// NaN, measured where the cell has its own observations (and an estimate), bridged or frozen
  /// where it has an estimate without them.
  [[nodiscard]] Grid<std::uint8_t> cell_states() const {
    Grid<std::uint8_t> out(geometry(), static_cast<std::uint8_t>(GroundState::kUnknown));
    for_each_local([&](int r, int c, std::size_t s) {
      if (parts_->states.has_state(s) && !std::isnan(parts_->chains.estimate(s))) {
        out(r, c) = static_cast<std::uint8_t>(to_ground_state(parts_->states.state(s)));
      }
    });
    return out;
  }
  /// Sum of the point weights in each cell's histogram (0 where none).
  [[nodiscard]] Grid<float> observation_count() const {
    Grid<float> out(geometry(), 0.0F);
    for_each_local([&](int r, int c, std::size_t s) {
      out(r, c) = static_cast<float>(parts_->hist.weight(s));
    });
    return out;
  }

  /// The unnormalised log conditional (Eq. 1) of storage slot `slot` at height h [m] given the
  /// current neighbour states: -infinity outside the cell's bounds, NaN for a cell without
  /// bounds (unknown). Uses the same functions as the sampler. For tests.
  [[nodiscard]] double conditional_log_prob(std::size_t slot, double h, const Model& model) const {
    if (slot >= window_.size()) throw std::invalid_argument("GroundGrid: slot out of range");
    parts_->sampler.check_bin_size(model.bin_size());
    const CellStates& states = parts_->states;
    if (std::isnan(states.lo(slot))) return std::numeric_limits<double>::quiet_NaN();
    if (!(h >= states.lo(slot) && h <= states.hi(slot))) {
      return -std::numeric_limits<double>::infinity();
    }
    const detail::ShiftTables& current = parts_->sampler.tables();
    if (!current.empty() && current.matches(model)) {  // the sweeps' own tables for the cell
      return parts_->sampler.log_conditional_at(grid_parts(), slot, h);
    }
    detail::ShiftTables local;  // not the model of the last update: build its tables
    local.assign(model);
    return parts_->sampler.log_conditional_at(grid_parts(), slot, h, local);
  }

  // ---- inspection (tests, diagnostics) ---------------------------------------------------
  [[nodiscard]] CellState cell_state(std::size_t slot) const { return parts_->states.state(slot); }
  /// The cell shows a canopy top (GroundGridParams::canopy_rise): its data term has weight 1 / n.
  [[nodiscard]] bool canopy_cell(std::size_t slot) const { return parts_->states.canopy(slot); }
  /// The cell showed seen ground in the last resample() (GroundGridParams::seen_spread): its data
  /// term used the SeenGroundKernel, of scale seen_kernel_scale() [m].
  [[nodiscard]] bool seen_ground_cell(std::size_t slot) const {
    return parts_->sampler.seen_ground(slot);
  }
  [[nodiscard]] double seen_kernel_scale() const { return parts_->sampler.seen_kernel_scale(); }
  /// Current MH state of the cell [m] (NaN without a state).
  [[nodiscard]] double sample(std::size_t slot) const { return parts_->chains.h[slot]; }
  [[nodiscard]] HeightBounds bounds(std::size_t slot) const {
    return {parts_->states.lo(slot), parts_->states.hi(slot)};
  }
  /// The cell's non-empty histogram bins, in increasing bin order.
  [[nodiscard]] std::vector<ObservationBin> histogram(std::size_t slot) const {
    std::vector<ObservationBin> out;
    for (const detail::HistogramEntry& e : parts_->hist.entries(slot)) {
      out.push_back({e.bin, e.weight});
    }
    std::sort(out.begin(), out.end(),
              [](const ObservationBin& a, const ObservationBin& b) { return a.bin < b.bin; });
    return out;
  }
  /// Sweeps done since construction (the sweep index of the random streams).
  [[nodiscard]] std::uint64_t sweeps() const noexcept { return parts_->sampler.sweeps(); }
  /// Frames added since construction.
  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_added_; }
  /// Bytes held by the grid's state (arrays, histograms, frame ring), capacities included.
  [[nodiscard]] std::size_t memory_bytes() const noexcept {
    return parts_->hist.memory_bytes() + parts_->states.memory_bytes() +
           parts_->chains.memory_bytes() + parts_->sampler.memory_bytes() +
           static_cast<std::size_t>(params_.rows + params_.cols) * sizeof(std::size_t);
  }

 private:
  /// The parts, on the heap so that moving the grid keeps the workers' threads and every
  /// reference between the parts valid.
  struct Parts {
    Parts(const GroundGridParams& p, std::size_t cells)
        : workers(p.threads), hist(p, cells), states(p, cells), chains(cells), sampler(p) {}
    detail::Workers workers;
    CellHistograms hist;
    CellStates states;
    CellChains chains;
    GroundSampler sampler;
  };

  [[nodiscard]] GridParts grid_parts() const noexcept {
    return {window_, parts_->hist, parts_->states, parts_->chains, parts_->workers};
  }
  /// Brings the histogram summaries, bounds and states up to date.
  void refresh() {
    GlobalRect box;
    const std::vector<std::uint32_t>& changed =
        parts_->hist.update_dirty(window_, parts_->workers, box);
    for (const std::uint32_t s : changed) parts_->chains.data_valid[s] = 0U;
    if (!box.empty()) parts_->states.mark_changed(box);
    parts_->states.refresh(parts_->hist, window_, parts_->chains, parts_->workers);
  }
  /// Calls fn(local row, local column, slot) for every window cell, row-major.
  template <typename F>
  void for_each_local(F&& fn) const {
    for (int r = 0; r < params_.rows; ++r) {
      const std::size_t base = window_.row_slot_base(r);
      for (int c = 0; c < params_.cols; ++c) fn(r, c, base + window_.col_slot_offset(c));
    }
  }

  GroundGridParams params_;
  RollingWindow window_;
  std::unique_ptr<Parts> parts_;
  std::uint64_t frames_added_ = 0;
};

}  // namespace undergrowth

// The default type is compiled into the undergrowth library (src/core): link
// undergrowth::undergrowth, or define UNDERGROWTH_HEADER_ONLY to instantiate it from this header
// instead.
#ifndef UNDERGROWTH_HEADER_ONLY
namespace undergrowth {
extern template class GroundGrid<HeightModel<double>>;
}  // namespace undergrowth
#endif
