// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GroundSampler: the brute-force initialisation of new cells and the Metropolis-within-Gibbs
/// sweeps of paper section 3.2 over the conditional of ground_conditional.hpp.
///
/// Sweeps work on a padded local copy of the states, (rows + 2) x (cols + 2) with a NaN border,
/// so every neighbour of Eq. (4) sits at a fixed offset; only the bounding box of the sampled
/// cells (the active box) is copied, swept and averaged, so an update costs in proportion to the
/// observed area, not to the window. Cells of one colour of the 2x2 colouring of the GLOBAL
/// lattice are conditionally independent, so each colour is swept in parallel; every random
/// draw comes from a counter-based stream keyed by (seed, global cell, sweep index), so maps are
/// bit-identical for any thread count and any visiting order.
///
/// An MH step evaluates the O(bins) data term only when the cheap prior + smoothing change, plus
/// an upper bound of the data term's change, could still accept (exact early rejection: the
/// same decisions as evaluating it every time).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/detail/random.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground/cell_chains.hpp"
#include "undergrowth/ground/cell_histograms.hpp"
#include "undergrowth/ground/cell_states.hpp"
#include "undergrowth/ground/seen_ground_kernel.hpp"
#include "undergrowth/ground_conditional.hpp"
#include "undergrowth/ground_grid_params.hpp"

namespace undergrowth {

/// The parts of a grid the sampler reads and writes, for one call.
struct GridParts {
  const RollingWindow& window;
  const CellHistograms& hist;
  CellStates& states;
  CellChains& chains;
  detail::Workers& workers;
};

class GroundSampler {
 public:
  explicit GroundSampler(const GroundGridParams& params)
      : params_(params),
        terms_(ConditionalTerms::from(params)),
        seed_key_(detail::seed_key(params.seed)) {}

  /// Prepares the model's shift tables; when they change, every cached data term is stale.
  /// @throws std::invalid_argument when model.bin_size() != params.bin_size.
  template <typename Model>
  void prepare_model(const Model& model, CellChains& chains) {
    check_bin_size(model.bin_size());
    if (tables_.assign(model)) std::fill(chains.data_valid.begin(), chains.data_valid.end(), 0U);
  }
  /// Throws std::invalid_argument unless `model_bin_size` equals params.bin_size.
  void check_bin_size(double model_bin_size) const {
    if (!(std::abs(model_bin_size - params_.bin_size) <= 1e-9 * params_.bin_size)) {
      throw std::invalid_argument(
          "GroundGrid: the model's bin_size (" + std::to_string(model_bin_size) +
          ") differs from GroundGridParams.bin_size (" + std::to_string(params_.bin_size) + ")");
    }
  }
  [[nodiscard]] const detail::ShiftTables& tables() const noexcept { return tables_; }
  [[nodiscard]] const ConditionalTerms& terms() const noexcept { return terms_; }

  /// Initialises every pending cell by brute force: the argmax of its conditional (Eq. 1) over
  /// the lattice grid of heights h = g * bin_size / init_subdivisions - min_offset within its
  /// bounds (where Eq. 3 has its kinks). Cells with observations go first (smoothing over
  /// neighbours that already had a state), then bridged cells, ring by ring outwards from
  /// initialised ones; each stage is a Jacobi pass. Returns cells initialised; unreachable ones
  /// stay pending.
  std::size_t initialise(const GridParts& g);

  /// One update's sweeps (sweeps_per_update, or as many as fit in budget_ms counted from
  /// `start`, at least one), after initialise(). Returns the number of sweeps done.
  std::size_t resample(const GridParts& g, std::chrono::steady_clock::time_point start);

  /// Eq. (1) at h for slot s given the current neighbour states (slot storage), with `tables`.
  [[nodiscard]] double log_conditional_at(const GridParts& g,
                                          std::size_t s,
                                          double h,
                                          const detail::ShiftTables& tables) const;
  /// The same with the tables the sweeps use for slot s: the seen-ground kernel's where the cell
  /// shows seen ground (GroundGridParams::seen_spread, as of the last resample()), the model's
  /// (prepare_model()) elsewhere.
  [[nodiscard]] double log_conditional_at(const GridParts& g, std::size_t s, double h) const {
    return log_conditional_at(g, s, h, tables_of(s));
  }
  /// Whether slot s showed seen ground in the last resample() (always false with seen_spread 0).
  [[nodiscard]] bool seen_ground(std::size_t s) const noexcept {
    return s < seen_.size() && seen_[s] != 0U;
  }
  /// The seen-ground kernel's scale b [m] (0 before the first seen cell).
  [[nodiscard]] double seen_kernel_scale() const noexcept { return kernel_scale_; }

  /// Sweeps done since construction (the sweep index of the random streams).
  [[nodiscard]] std::uint64_t sweeps() const noexcept { return sweeps_; }
  [[nodiscard]] std::size_t memory_bytes() const noexcept {
    return hl_.capacity() * sizeof(double) + init_result_.capacity() * sizeof(double) +
           init_data_.capacity() * sizeof(double) +
           (row_first_.capacity() + row_last_.capacity()) * sizeof(int);
  }

 private:
  /// Local rows [r0, r1) and columns [c0, c1) holding every sampled cell.
  struct Box {
    int r0 = 0, r1 = 0, c0 = 0, c1 = 0;
    [[nodiscard]] bool empty() const noexcept { return r1 <= r0; }
  };

  /// mean_8 of local cell (r, c) from slot storage (NaN outside the window); false without one.
  /// Of the neighbours' states, or with `estimates` of their estimates (CellChains::estimate()).
  bool slot_neighbour_mean(
      const GridParts& g, int r, int c, double& mean, bool estimates = false) const noexcept;
  /// The lattice-grid argmax of Eq. (1) within the bounds of slot s at local (r, c).
  [[nodiscard]] double brute_force(const GridParts& g, std::size_t s, int r, int c) const;
  void update_active_box(const GridParts& g);
  void compute_data_terms(const GridParts& g);
  void gather_local(const GridParts& g);
  void scatter_local(const GridParts& g);
  void sweep_once(const GridParts& g);
  void accumulate_samples(const GridParts& g);
  /// Calls fn(slot, state in the padded copy) for every sampled cell of the active box, rows in
  /// parallel.
  template <typename F>
  void for_each_sampled_in_box(const GridParts& g, F&& fn);
  /// One MH step of slot s (global column gc; row_key from detail::row_key()) on hl_[i].
  void mh_step(
      const GridParts& g, std::size_t s, std::size_t i, std::int64_t gc, std::uint64_t row_key);

  /// The data term's view of slot s: its histogram, with the weight c(n) = canopy_weight / n
  /// when the cell shows a canopy top (CellStates::canopy(), GroundGridParams::canopy_weight).
  [[nodiscard]] CellData cell_data(const GridParts& g, std::size_t s) const noexcept {
    CellData d = g.hist.data(s);
    if (d.size > 0 && g.states.canopy(s)) d.factor = params_.canopy_weight / d.weight;
    return d;
  }
  /// The tables of slot s's data term (see log_conditional_at(g, s, h)).
  [[nodiscard]] const detail::ShiftTables& tables_of(std::size_t s) const noexcept {
    return seen_ground(s) ? kernel_tables_ : tables_;
  }
  /// With seen_spread > 0: flags the sampled cells that show seen ground, learns the kernel's
  /// scale from them and rebuilds its tables; marks the cached data terms that change.
  void classify_seen(const GridParts& g);

  GroundGridParams params_;
  ConditionalTerms terms_;
  detail::ShiftTables tables_;
  detail::ShiftTables kernel_tables_;  ///< log of the SeenGroundKernel of scale kernel_scale_.
  double kernel_scale_ = 0.0;          ///< [m]; 0 until a cell shows seen ground.
  std::vector<std::uint8_t> seen_;     ///< Per slot: 1 where the kernel scores the data.
  std::vector<std::vector<detail::BinCount>> seen_scratch_;  ///< Per participant.
  std::uint64_t seed_key_ = 0;
  detail::NormalZiggurat normal_;
  detail::ExponentialZiggurat exponential_;
  std::uint64_t sweeps_ = 0;
  double sweep_ms_estimate_ = 0.0;
  /// States in local order, padded by a NaN border: (rows + 2) x (cols + 2), read and written by
  /// the sweeps, copied from / to the chains around them (the active box and a 1-cell margin).
  std::vector<double> hl_;
  Box active_;
  std::vector<int> row_first_, row_last_;        ///< update_active_box() scratch.
  std::vector<double> init_result_, init_data_;  ///< initialise() scratch.
};

// ---- definitions ------------------------------------------------------------------------

inline bool GroundSampler::slot_neighbour_mean(
    const GridParts& g, int r, int c, double& mean, bool estimates) const noexcept {
  // The 3 x 3 neighbourhood from slot storage (NaN outside the window), then the one mean_8.
  double patch[9];
  const RollingWindow& w = g.window;
  for (int dr = -1; dr <= 1; ++dr) {
    const int rr = r + dr;
    for (int dc = -1; dc <= 1; ++dc) {
      const int cc = c + dc;
      const bool inside = rr >= 0 && rr < w.rows() && cc >= 0 && cc < w.cols();
      double v = CellChains::kNaN;
      if (inside) {
        const std::size_t n = w.slot_of_local(rr, cc);
        v = estimates && !std::isnan(g.chains.h[n]) ? g.chains.estimate(n) : g.chains.h[n];
      }
      patch[(dr + 1) * 3 + dc + 1] = v;
    }
  }
  return neighbour_mean(patch + 4, 3, mean);
}

inline double GroundSampler::log_conditional_at(const GridParts& g,
                                                std::size_t s,
                                                double h,
                                                const detail::ShiftTables& tables) const {
  const CellIndex lc = g.window.local_of_slot(s);
  double m = 0.0;
  const bool smooth = slot_neighbour_mean(g, lc.row, lc.col, m);
  return log_conditional(cell_data(g, s), h, tables, terms_, smooth, m);
}

inline double GroundSampler::brute_force(const GridParts& g, std::size_t s, int r, int c) const {
  double m = 0.0;
  const bool smooth = slot_neighbour_mean(g, r, c, m);
  const double lo = g.states.lo(s);
  const double hi = g.states.hi(s);
  const double step = params_.bin_size / static_cast<double>(params_.init_subdivisions);
  const double off = tables_.min_offset();
  const CellData d = cell_data(g, s);
  const double g0 = std::ceil((lo + off) / step);
  const double g1 = std::floor((hi + off) / step);
  double best = -std::numeric_limits<double>::infinity();
  double best_h = std::clamp(0.5 * (lo + hi), lo, hi);
  for (double k = g0; k <= g1; k += 1.0) {
    const double h = k * step - off;
    if (h < lo || h > hi) continue;
    const double v = log_conditional(d, h, tables_, terms_, smooth, m);
    if (v > best) {
      best = v;
      best_h = h;
    }
  }
  return best_h;
}

inline std::size_t GroundSampler::initialise(const GridParts& g) {
  const std::vector<std::uint32_t>& pending = g.states.pending();
  if (pending.empty()) return 0;
  std::vector<std::uint32_t> observed;
  std::vector<std::uint32_t> bridged;
  for (const std::uint32_t s : pending) (g.hist.empty(s) ? bridged : observed).push_back(s);
  const auto run_pass = [&](const std::vector<std::uint32_t>& list) {
    // Jacobi: every cell of the pass sees only the states from before the pass.
    init_result_.resize(list.size());
    init_data_.resize(list.size());
    g.workers.for_each(list.size(), [&](std::size_t i) {
      const std::size_t s = list[i];
      const CellIndex lc = g.window.local_of_slot(s);
      init_result_[i] = brute_force(g, s, lc.row, lc.col);
      init_data_[i] = log_data(cell_data(g, s), init_result_[i], tables_);
    });
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::size_t s = list[i];
      g.chains.h[s] = init_result_[i];
      g.chains.data[s] = init_data_[i];
      g.chains.data_valid[s] = 1U;
      if (s < seen_.size()) seen_[s] = 0U;  // data[s] is the model's (classify_seen() may flip it)
      g.chains.clear_samples(s);
      g.states.set_initialised(s, !g.hist.empty(s));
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
      const CellIndex lc = g.window.local_of_slot(s);
      double m = 0.0;
      (slot_neighbour_mean(g, lc.row, lc.col, m) ? ready : rest).push_back(s);
    }
    if (ready.empty()) break;
    run_pass(ready);
    done += ready.size();
    bridged.swap(rest);
  }
  g.states.set_pending(std::move(bridged));  // unreachable this time (retried on the next call)
  return done;
}

inline void GroundSampler::compute_data_terms(const GridParts& g) {
  g.workers.for_each(g.chains.h.size(), [&](std::size_t s) {
    if (!g.states.sampled(s) || g.chains.data_valid[s] != 0U) return;
    g.chains.data[s] = log_data(cell_data(g, s), g.chains.h[s], tables_of(s));
    g.chains.data_valid[s] = 1U;
  });
}

inline void GroundSampler::update_active_box(const GridParts& g) {
  const int rows = g.window.rows();
  const int cols = g.window.cols();
  // Per row: first and last sampled column (cols / -1 when none), in parallel over rows.
  row_first_.resize(static_cast<std::size_t>(rows));
  row_last_.resize(static_cast<std::size_t>(rows));
  g.workers.for_each(static_cast<std::size_t>(rows), [&](std::size_t r) {
    const std::size_t base = g.window.row_slot_base(r);
    int first = cols;
    int last = -1;
    for (int c = 0; c < cols; ++c) {
      if (g.states.sampled(base + g.window.col_slot_offset(c))) {
        first = c;
        break;
      }
    }
    for (int c = cols - 1; c >= first; --c) {
      if (g.states.sampled(base + g.window.col_slot_offset(c))) {
        last = c;
        break;
      }
    }
    row_first_[r] = first;
    row_last_[r] = last;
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

inline void GroundSampler::gather_local(const GridParts& g) {
  const auto cols = static_cast<std::size_t>(g.window.cols());
  const auto rows = static_cast<std::size_t>(g.window.rows());
  const std::size_t w = cols + 2;
  // The border stays NaN; inside, only the active box and its 1-cell margin are read by the
  // sweeps, so only they are copied (the rest of hl_ may hold stale states).
  if (hl_.size() != w * (rows + 2)) hl_.assign(w * (rows + 2), CellChains::kNaN);
  if (active_.empty()) return;
  const auto r0 = static_cast<std::size_t>(std::max(active_.r0 - 1, 0));
  const auto r1 = static_cast<std::size_t>(std::min(active_.r1 + 1, g.window.rows()));
  const auto c0 = static_cast<std::size_t>(std::max(active_.c0 - 1, 0));
  const auto c1 = static_cast<std::size_t>(std::min(active_.c1 + 1, g.window.cols()));
  g.workers.for_each(r1 - r0, [&](std::size_t k) {
    const std::size_t r = r0 + k;
    const std::size_t base = g.window.row_slot_base(r);
    for (std::size_t c = c0; c < c1; ++c) {
      hl_[(r + 1) * w + c + 1] = g.chains.h[base + g.window.col_slot_offset(c)];
    }
  });
}

template <typename F>
void GroundSampler::for_each_sampled_in_box(const GridParts& g, F&& fn) {
  const std::size_t w = static_cast<std::size_t>(g.window.cols()) + 2;
  if (active_.empty()) return;
  const auto r0 = static_cast<std::size_t>(active_.r0);
  const auto c0 = static_cast<std::size_t>(active_.c0);
  const auto c1 = static_cast<std::size_t>(active_.c1);
  g.workers.for_each(static_cast<std::size_t>(active_.r1) - r0, [&](std::size_t k) {
    const std::size_t r = r0 + k;
    const std::size_t base = g.window.row_slot_base(r);
    for (std::size_t c = c0; c < c1; ++c) {
      const std::size_t s = base + g.window.col_slot_offset(c);
      if (g.states.sampled(s)) fn(s, hl_[(r + 1) * w + c + 1]);
    }
  });
}

inline void GroundSampler::scatter_local(const GridParts& g) {
  for_each_sampled_in_box(g, [&](std::size_t s, double x) { g.chains.h[s] = x; });
}

inline void GroundSampler::mh_step(
    const GridParts& g, std::size_t s, std::size_t i, std::int64_t gc, std::uint64_t row_key) {
  detail::CounterRng rng(detail::cell_key(row_key, gc));
  double* p = hl_.data() + i;
  const double h = *p;
  const double hp = h + params_.proposal_sigma * normal_(rng);  // symmetric proposal
  if (!(hp >= g.states.lo(s) && hp <= g.states.hi(s))) return;  // outside the bounds: reject
  // Metropolis acceptance with probability min(1, exp(d)), d = d1 + d2: accept iff d > -E for
  // E ~ Exp(1). d1, the change of prior (Eq. 2) + smoothing (Eq. 4), is cheap; d2, the change of
  // the O(bins) data term (Eq. 3), is bounded above by log_data_upper_bound - data[s]. When
  // d1 + that bound <= -E the step is rejected without evaluating the data term: the same
  // decision as computing d2 (exact early rejection).
  const double e = exponential_(rng);
  double d1 = log_prior_change(h, hp, terms_.lambda_g);
  double m = 0.0;
  if (neighbour_mean(p, static_cast<std::ptrdiff_t>(g.window.cols()) + 2, m)) {
    d1 += log_smoothing_change(h, hp, m, terms_.inv_two_sigma2);
  }
  const CellData d = cell_data(g, s);
  const detail::ShiftTables& tables = tables_of(s);
  const double old_data = g.chains.data[s];
  if (d1 + log_data_upper_bound(d, tables) - old_data <= -e) return;
  const double new_data = log_data(d, hp, tables);
  if (d1 + (new_data - old_data) > -e) {
    *p = hp;
    g.chains.data[s] = new_data;
  }
}

inline void GroundSampler::sweep_once(const GridParts& g) {
  const std::uint64_t sweep = sweeps_;
  const GlobalCell f = g.window.first_cell();
  const auto w = static_cast<std::size_t>(g.window.cols()) + 2;
  // Colour = (global column parity px, global row parity py), visited in the order (0,0),
  // (1,0), (0,1), (1,1): same-colour cells are >= 2 apart, so each colour could be swept in any
  // order. The cells of colour (1, py) in row r depend on colour (0, py) only through row r
  // itself (their other neighbours are in rows of the other parity), so each row does its px = 0
  // cells and then its px = 1 cells: the same result as two full colour passes, with one pass
  // over the row's memory and one barrier per row parity.
  const Box& box = active_;
  if (box.empty()) {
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
    g.workers.for_each(nr, [&](std::size_t k) {
      const int r = r0 + 2 * static_cast<int>(k);
      const std::size_t base = g.window.row_slot_base(r);
      const std::size_t row_i = (static_cast<std::size_t>(r) + 1) * w + 1;
      const std::uint64_t key = detail::row_key(seed_key_, f.row + r, sweep);
      for (const int c0 : {c_even, c_odd}) {
        for (int c = c0; c < box.c1; c += 2) {
          const std::size_t s = base + g.window.col_slot_offset(c);
          if (c + 2 < box.c1) g.hist.prefetch(base + g.window.col_slot_offset(c + 2));
          if (g.states.sampled(s))
            mh_step(g, s, row_i + static_cast<std::size_t>(c), f.col + c, key);
        }
      }
    });
  }
  ++sweeps_;
  if (sweep % static_cast<std::uint64_t>(params_.sample_period) == 0) accumulate_samples(g);
}

inline void GroundSampler::accumulate_samples(const GridParts& g) {
  const auto window = static_cast<std::uint32_t>(params_.average_window);
  for_each_sampled_in_box(g, [&](std::size_t s, double x) { g.chains.add_sample(s, x, window); });
}

inline void GroundSampler::classify_seen(const GridParts& g) {
  if (!(params_.seen_spread > 0.0)) return;
  const std::size_t slots = g.chains.h.size();
  seen_.resize(slots, 0U);
  seen_scratch_.resize(static_cast<std::size_t>(g.workers.size()));
  const double bin = params_.bin_size;
  const RollingWindow& w = g.window;
  // Per slot, from the histograms and the neighbours' estimates before this update's sweeps
  // (only chains' estimates are read, and only seen_[s] and data_valid[s] written).
  g.workers.for_ranges(slots, [&](std::size_t s0, std::size_t s1, int t) {
    std::vector<detail::BinCount>& scratch = seen_scratch_[static_cast<std::size_t>(t)];
    for (std::size_t s = s0; s < s1; ++s) {
      std::uint8_t flag = 0U;
      if (g.states.sampled(s) && !g.hist.empty(s) && !g.states.canopy(s)) {
        const std::int32_t median = g.hist.quantile_bin(s, 0.5, scratch);
        const std::int32_t upper = g.hist.quantile_bin(s, 0.75, scratch);
        const double spread = static_cast<double>(static_cast<std::int64_t>(upper) - median) * bin;
        const double z = (static_cast<double>(median) + 0.5) * bin;
        const CellIndex lc = w.local_of_slot(s);
        double around = 0.0;  // the neighbours' mean estimate
        if (spread <= params_.seen_spread &&
            slot_neighbour_mean(g, lc.row, lc.col, around, /*estimates=*/true) &&
            z <= around + params_.seen_rise) {
          flag = 1U;
        }
      }
      if (flag != seen_[s]) {
        seen_[s] = flag;
        g.chains.data_valid[s] = 0U;
      }
    }
  });
  // The kernel's scale: the mean absolute deviation of the seen cells' points about their
  // estimates (a Laplace scale's maximum likelihood), summed in slot order (deterministic), on
  // a 0.1 mm grid so that the tables (and the cached data terms) change only when it moves.
  double deviation = 0.0;
  double weight = 0.0;
  for (std::size_t s = 0; s < slots; ++s) {
    if (seen_[s] == 0U) continue;
    const double h = g.chains.estimate(s);
    if (std::isnan(h)) continue;
    for (const detail::HistogramEntry& e : g.hist.entries(s)) {
      deviation += e.weight * std::abs((static_cast<double>(e.bin) + 0.5) * bin - h);
      weight += e.weight;
    }
  }
  if (!(weight > 0.0)) return;  // no seen cell: no kernel in use, keep the last one
  const double b = std::max(0.5 * bin, std::round(deviation / weight * 1e4) * 1e-4);
  if (b == kernel_scale_) return;
  kernel_scale_ = b;
  kernel_tables_.assign(SeenGroundKernel(bin, b));
  for (std::size_t s = 0; s < slots; ++s) {
    if (seen_[s] != 0U) g.chains.data_valid[s] = 0U;
  }
}

inline std::size_t GroundSampler::resample(const GridParts& g,
                                           std::chrono::steady_clock::time_point start) {
  using Clock = std::chrono::steady_clock;
  update_active_box(g);
  classify_seen(g);
  compute_data_terms(g);
  gather_local(g);
  std::size_t done = 0;
  if (params_.budget_ms > 0.0) {
    const auto ms_since = [](Clock::time_point t0) {
      return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    };
    for (;;) {
      if (done > 0 && ms_since(start) + sweep_ms_estimate_ > params_.budget_ms) break;
      const Clock::time_point t0 = Clock::now();
      sweep_once(g);
      ++done;
      const double dt = ms_since(t0);
      sweep_ms_estimate_ = sweep_ms_estimate_ > 0.0 ? 0.5 * (sweep_ms_estimate_ + dt) : dt;
    }
  } else {
    for (int i = 0; i < params_.sweeps_per_update; ++i) sweep_once(g);
    done = static_cast<std::size_t>(params_.sweeps_per_update);
  }
  scatter_local(g);
  return done;
}

}  // namespace undergrowth
