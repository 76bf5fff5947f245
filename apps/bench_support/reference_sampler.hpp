// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The slow oracle for GroundGrid: the same model (paper Eq. 1-4) written the straightforward
/// way, on a fixed (non-scrolling) grid. Dense per-cell histograms (every bin between the cell's
/// lowest and highest observation), Eq. (3) as -KL through HeightModel::kl_divergence() (so a
/// log and a HeightModel::log_density() for every bin of every evaluation), bounds by brute-force
/// neighbourhood scans, both the current and the proposed state evaluated in full at every MH
/// step, std::mt19937_64 + std::normal_distribution. Used by the tests (conditional, bounds) and
/// by `undergrowth bench` (per-sweep time of a straightforward implementation).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::bench {

template <typename Model>
class ReferenceSampler {
 public:
  /// A fixed window: `geometry` must match the GroundGrid's window to compare cell by cell.
  ReferenceSampler(const GroundGridParams& params, const GridGeometry& geometry)
      : params_(params), geometry_(geometry), cells_(geometry.size()) {
    params_.validate();
  }

  struct Cell {
    std::int64_t first_bin = 0;  ///< Absolute bin of w[0].
    std::vector<double> z;       ///< Bin centres [m].
    std::vector<double> w;       ///< Weights (dense; zero for empty bins).
    double total = 0.0;
    double h = std::numeric_limits<double>::quiet_NaN();  ///< State; NaN: none.
    double lo = std::numeric_limits<double>::quiet_NaN();
    double hi = std::numeric_limits<double>::quiet_NaN();
    bool observed = false;
    /// GroundGridParams::canopy_rise: the weight is canopy_weight / n (the lower bound of
    /// canopy_weight < 1 is not modelled: the bench runs at 1).
    bool canopy = false;
  };

  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] Cell& cell(int r, int c) { return cells_[geometry_.linear_index({c, r})]; }
  [[nodiscard]] const Cell& cell(int r, int c) const {
    return cells_[geometry_.linear_index({c, r})];
  }

  /// Adds world-frame points to the dense histograms.
  template <typename Source>
  void add(const Source& points) {
    for (std::size_t i = 0; i < traits::size(points); ++i) {
      const Eigen::Vector3d p = traits::point(points, i);
      const double wt = traits::weight(points, i);
      if (!p.allFinite() || !(wt > 0.0)) continue;
      const std::optional<CellIndex> ci = geometry_.cell_of(Position2(p.x(), p.y()));
      if (!ci) continue;
      Cell& cell = cells_[geometry_.linear_index(*ci)];
      const auto k = static_cast<std::int64_t>(std::floor(p.z() / params_.bin_size));
      if (cell.w.empty()) {
        cell.first_bin = k;
        cell.w.assign(1, 0.0);
      } else if (k < cell.first_bin) {
        cell.w.insert(cell.w.begin(), static_cast<std::size_t>(cell.first_bin - k), 0.0);
        cell.first_bin = k;
      } else if (k >= cell.first_bin + static_cast<std::int64_t>(cell.w.size())) {
        cell.w.resize(static_cast<std::size_t>(k - cell.first_bin + 1), 0.0);
      }
      cell.w[static_cast<std::size_t>(k - cell.first_bin)] +=
          static_cast<double>(static_cast<float>(wt));
      cell.total += static_cast<double>(static_cast<float>(wt));
      cell.observed = true;
    }
    for (Cell& cell : cells_) {
      cell.z.resize(cell.w.size());
      for (std::size_t b = 0; b < cell.w.size(); ++b) {
        cell.z[b] = (static_cast<double>(cell.first_bin + static_cast<std::int64_t>(b)) + 0.5) *
                    params_.bin_size;
      }
    }
    compute_bounds();
  }

  /// Bounds by scanning every neighbourhood (GroundGridParams: bound_*, bridge_radius).
  void compute_bounds() {
    for (int r = 0; r < geometry_.rows; ++r) {
      for (int c = 0; c < geometry_.cols; ++c) {
        Cell& cell = this->cell(r, c);
        if (!cell.observed && params_.bridge_between_data && !between_data(r, c)) continue;
        const int radius = cell.observed ? params_.bound_radius : params_.bridge_radius;
        std::int64_t lo = std::numeric_limits<std::int64_t>::max();
        std::int64_t hi = std::numeric_limits<std::int64_t>::min();
        for (int rr = r - radius; rr <= r + radius; ++rr) {
          for (int cc = c - radius; cc <= c + radius; ++cc) {
            if (!geometry_.contains({cc, rr})) continue;
            const Cell& n = this->cell(rr, cc);
            if (!n.observed) continue;
            lo = std::min(lo, n.first_bin);
            hi = std::max(hi, n.first_bin + static_cast<std::int64_t>(n.w.size()) - 1);
          }
        }
        if (lo > hi) continue;
        cell.lo = static_cast<double>(lo) * params_.bin_size - params_.bound_below;
        cell.hi = static_cast<double>(hi + 1) * params_.bin_size + params_.bound_above;
      }
    }
    // The canopy rule with the paper's bounds: a cell's own low is its lowest bin; canopy when it
    // lies more than canopy_rise above the median (element m / 2 of m sorted) own low of the
    // cells with data at row and column offsets -b, 0, b (b = bridge_radius), or of the cell
    // itself when there are none.
    for (int r = 0; r < geometry_.rows; ++r) {
      for (int c = 0; c < geometry_.cols; ++c) {
        Cell& cell = this->cell(r, c);
        cell.canopy = false;
        if (!cell.observed || !(params_.canopy_rise > 0.0)) continue;
        std::vector<std::int64_t> lows;
        const int b = params_.bridge_radius;
        for (int rr = r - b; rr <= r + b; rr += std::max(b, 1)) {
          for (int cc = c - b; cc <= c + b; cc += std::max(b, 1)) {
            if (geometry_.contains({cc, rr}) && this->cell(rr, cc).observed) {
              lows.push_back(this->cell(rr, cc).first_bin);
            }
          }
        }
        if (lows.empty()) lows.push_back(cell.first_bin);
        std::sort(lows.begin(), lows.end());
        const double rise =
            static_cast<double>(cell.first_bin - lows[lows.size() / 2]) * params_.bin_size;
        cell.canopy = rise > params_.canopy_rise;
      }
    }
  }

  /// bridge_between_data: along the row, the column or a diagonal of (r, c), the nearest
  /// observed cells on the two sides are at most 2 bridge_radius steps apart.
  [[nodiscard]] bool between_data(int r, int c) const {
    const int span = 2 * params_.bridge_radius;
    const auto steps = [&](int dr, int dc) {
      for (int k = 1; k <= span; ++k) {
        const CellIndex n{c + k * dc, r + k * dr};
        if (!geometry_.contains(n)) break;
        if (this->cell(n.row, n.col).observed) return k;
      }
      return span + 100;
    };
    const int directions[4][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}};
    for (const auto& d : directions) {
      if (steps(d[0], d[1]) + steps(-d[0], -d[1]) <= span) return true;
    }
    return false;
  }

  /// Eq. (3) as the paper writes it, -KL(O || M_h), recomputed in full from the dense histogram
  /// (HeightModel::kl_divergence(): the entropy of O and the cross-entropy, a log and a model
  /// lookup per bin), scaled by the configured weighting's n * c(n).
  /// With set_full_kl(false) only the h-dependent part, the cross-entropy, is evaluated (a
  /// faster baseline that still walks the dense histogram; the entropy offset then is 0).
  [[nodiscard]] double data_term(const Cell& cell, double h, const Model& model) const {
    if (!(cell.total > 0.0)) return 0.0;
    if (!full_kl_) return weighting_scale(cell) * model.cross_entropy(cell.z, cell.w, h);
    return -weighting_scale(cell) * model.kl_divergence(cell.z, cell.w, h);
  }
  void set_full_kl(bool full) { full_kl_ = full; }

  /// The h-independent part of data_term(): n c(n) sum_b o_b log o_b with o = O / n. The fast
  /// path (GroundGrid::conditional_log_prob) leaves it out, so
  ///     GroundGrid::conditional_log_prob(h) == log_conditional(h) + entropy_offset().
  [[nodiscard]] double entropy_offset(int r, int c) const {
    const Cell& cl = cell(r, c);
    if (!(cl.total > 0.0) || !full_kl_) return 0.0;
    double sum = 0.0;
    for (const double wi : cl.w) {
      if (wi > 0.0) sum += (wi / cl.total) * std::log(wi / cl.total);
    }
    return weighting_scale(cl) * sum;
  }

  /// n c(n): 1 for the normalised form, canopy_weight for canopy cells, n count-weighted,
  /// min(n, n0) tempered.
  [[nodiscard]] double weighting_scale(const Cell& cell) const {
    if (cell.canopy) return params_.canopy_weight;
    switch (params_.weighting) {
      case DataWeighting::kNormalised:
        return 1.0;
      case DataWeighting::kCountWeighted:
        return cell.total;
      case DataWeighting::kTempered:
        return std::min(cell.total, params_.tempering_count);
    }
    return 1.0;
  }

  /// Mean of the 8 neighbours' states that are not NaN; false when none.
  bool neighbour_mean(int r, int c, double& mean) const {
    double sum = 0.0;
    int n = 0;
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if ((dr == 0 && dc == 0) || !geometry_.contains({c + dc, r + dr})) continue;
        const double v = cell(r + dr, c + dc).h;
        if (std::isnan(v)) continue;
        sum += v;
        ++n;
      }
    }
    if (n == 0) return false;
    mean = sum / n;
    return true;
  }

  /// log P(h | h_N, O) of Eq. (1) up to the normaliser: Eq. (2) + (3) + (4); -inf out of bounds.
  [[nodiscard]] double log_conditional(int r, int c, double h, const Model& model) const {
    const Cell& cl = cell(r, c);
    if (std::isnan(cl.lo)) return std::numeric_limits<double>::quiet_NaN();
    if (!(h >= cl.lo && h <= cl.hi)) return -std::numeric_limits<double>::infinity();
    double v = -params_.lambda_g * h + data_term(cl, h, model);
    double m = 0.0;
    if (neighbour_mean(r, c, m)) v -= (h - m) * (h - m) / (2.0 * params_.sigma_g * params_.sigma_g);
    return v;
  }

  /// Sets every cell with bounds to the bounds' midpoint (a state to sweep from).
  void initialise_midpoints() {
    for (Cell& cell : cells_) {
      if (!std::isnan(cell.lo)) cell.h = 0.5 * (cell.lo + cell.hi);
    }
  }

  /// One Metropolis-within-Gibbs sweep over the 4 colours (local parity), every cell with a
  /// state, evaluating the full conditional at the current and the proposed height.
  void sweep(const Model& model, std::mt19937_64& rng) {
    std::normal_distribution<double> step(0.0, params_.proposal_sigma);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    for (int colour = 0; colour < 4; ++colour) {
      for (int r = colour >> 1; r < geometry_.rows; r += 2) {
        for (int c = colour & 1; c < geometry_.cols; c += 2) {
          Cell& cl = cell(r, c);
          if (std::isnan(cl.h)) continue;
          const double proposal = cl.h + step(rng);
          const double now = log_conditional(r, c, cl.h, model);
          const double next = log_conditional(r, c, proposal, model);
          if (std::log(uniform(rng)) < next - now) cl.h = proposal;
        }
      }
    }
  }

  /// Current states (NaN: none).
  [[nodiscard]] Grid<float> heights() const {
    Grid<float> out(geometry_, 0.0F);
    for (std::size_t i = 0; i < cells_.size(); ++i) out.data[i] = static_cast<float>(cells_[i].h);
    return out;
  }

 private:
  GroundGridParams params_;
  GridGeometry geometry_;
  std::vector<Cell> cells_;
  bool full_kl_ = true;
};

}  // namespace undergrowth::bench
