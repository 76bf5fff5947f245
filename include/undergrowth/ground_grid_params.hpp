// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Parameters of GroundGrid (paper section 3.2): grid size, the model's constants (Eq. 2-4), the
/// height bounds, bridging of obscured cells, the sampler's budget, averaging, horizon and
/// threading. Plain aggregate with defaults and validate().

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace undergrowth {

/// How the data term (Eq. 3) is weighted by the number of observations n of a cell (the sum of
/// the point weights in its histogram).
enum class DataWeighting {
  kNormalised,     ///< Paper: -KL(O || M_h) with O normalised; 3 points pull as hard as 3000.
  kCountWeighted,  ///< n * (normalised term): the exact likelihood of n i.i.d. points.
  kTempered,       ///< min(n, tempering_count) * (normalised term): likelihood, capped.
};

/// Parameters of GroundGrid. Heights and lengths in metres, world frame (z up). The paper gives
/// no values for its constants; the defaults below were chosen on the synthetic driving scene of
/// `undergrowth bench` (stubble-like canopy noise, 30k points per frame at 10 Hz) and are to be
/// re-tuned on real data.
struct GroundGridParams {
  /// bound_radius and bridge_radius limit when bound_quantile > 0 (robust lows are order
  /// statistics over (2 r + 1)^2 cells for every cell).
  static constexpr int kMaxRobustRadius = 16;
  int cols = 100;           ///< Cells along world x (paper: 100). > 0.
  int rows = 100;           ///< Cells along world y (paper: 100). > 0.
  double resolution = 0.1;  ///< Cell side [m] (paper: 0.1). > 0.
  /// Bin width of the per-cell observation histograms [m]; must equal the model's bin_size()
  /// (checked by initialise_new_cells() and resample()). Absolute heights are binned on the
  /// lattice z = k * bin_size.
  double bin_size = 0.01;

  /// Prior slope, Eq. (2): log P(h) = -lambda_g * h [1/m]. >= 0. Default 3: a weak downward
  /// bias (5 cm lower costs 0.15 nat) that decides fully obscured cells without visibly sagging
  /// bridged patches (a bridged cell sits lambda_g * sigma_g^2 = 2.7 mm below its neighbours).
  /// 3 is the middle of a sweep over the simulated stubble, grass, tussock and bare fields: the
  /// best value differs by vegetation (about 5 for stubble, 2 for dense grass).
  double lambda_g = 3.0;
  /// Smoothing std, Eq. (4) [m]. > 0. Default 3 cm: ground roughness between 0.1 m cells.
  double sigma_g = 0.03;
  /// Data term weighting (Eq. 3). Default tempered with n0 = 4 and canopy_rise 0.06 m, chosen on
  /// the whole `undergrowth evaluate` matrix (docs/evaluate.md): the paper's normalised form
  /// weighs 3 points like 3000, so on bare ground and thin canopies the prior and the smoothing
  /// outweigh the data (2.5x the per-cell median's error on bare ground); the full likelihood
  /// (count weighted) trusts stereo points as if independent, while the points of one 0.1 m cell
  /// share most of their error (the matching window, the frame's pose) and its canopy is one
  /// draw of the vegetation, so clumps and tall patches rise into plateaus. Four effective
  /// points per cell won over the matrix once the model's samples were corrected for the relief
  /// under the tyre (ModelBuilderParams::relief_cap: a narrower model the data may lean on more;
  /// 3 before it; 6 hurt tussock by 15 %); canopy cells (below) keep the paper's weight.
  /// use_paper_data_term() restores the paper's form.
  DataWeighting weighting = DataWeighting::kTempered;
  double tempering_count = 4.0;  ///< n0 of DataWeighting::kTempered. > 0.
  /// [m] >= 0; 0: off. A cell whose own low (its robust low, or its lowest bin when
  /// bound_quantile is 0) lies more than
  /// canopy_rise above the median own low of the cells with data around it (the cell and the 8
  /// cells bridge_radius rows and columns away; CellStates::canopy()) shows a canopy top, not
  /// ground (a clump, a tall patch): its data term gets the normalised weight 1 / n (times
  /// canopy_weight) whatever `weighting` says, so its height comes from the smoothing prior and the
  /// ground around it rather than from its canopy. Default 0.06 m: above what soil roughness,
  /// stereo noise and the pose error put between the lows of neighbouring ground cells (2-3 cm; a
  /// median over the neighbourhood, so a plane of any slope cancels), below the shortest vegetation
  /// that hides the ground (0.1 m).
  double canopy_rise = 0.06;
  /// In [0, 1]: a canopy cell's data term weight is canopy_weight / n (1, the default: the
  /// paper's normalised weight). Below 1 the cell is also bounded below by the ground around it
  /// (the canopy rule's reference low, less bound_below) instead of its own low, which is the
  /// canopy's. 0: its points carry no height, so it is sampled from the prior and the smoothing
  /// between the ground around it, like a bridged cell. 0 on the evaluate matrix: tussock's RMSE
  /// 19 % lower (its target met), rough ground's 5.6 % higher (relief taken for canopy loses
  /// its data), the same number of targets met (docs/evaluate.md), so not the default.
  double canopy_weight = 1.0;
  /// Seen ground, an option (0, the default: off). [m] >= 0. A cell with points shows seen ground
  /// when the canopy rule does not flag it, its upper quartile lies at most seen_spread above its
  /// median point, and that median lies at most seen_rise above the mean estimate of its
  /// neighbours with a state: its points lie on the ground (vegetation would lift the upper
  /// quartile; a dense, even canopy top would lie above the neighbours' ground). Its data term
  /// (Eq. 3) then scores the points under a SeenGroundKernel about h, whose scale is the mean
  /// absolute deviation of all seen cells' points about their estimates (learned every update,
  /// at least half a bin), instead of the learned height model, which is as wide as the wheels'
  /// contacts miss the soil. 0.02 with seen_rise 0.04: RMSE lower on all eight fields of
  /// `undergrowth evaluate` and bare ground's mean error near 0, but the std too wide where the
  /// ground is seen (docs/evaluate.md), so not the default.
  double seen_spread = 0.0;
  double seen_rise = 0.04;  ///< [m] >= 0, see seen_spread.

  /// Std of the Gaussian MH proposal [m]. > 0. Default 0.1: under the normalised data term the
  /// conditional is a few cm wide with heavy tails; on the bench, RMSE after 4-8 sweeps per update
  /// is best for 0.1-0.13 m (0.02 m: +40 % RMSE at 4 sweeps).
  double proposal_sigma = 0.1;

  /// Bounds of h for a cell with observations: [low - bound_below, max + bound_above], where max
  /// is the highest observed height in the cells within bound_radius (Chebyshev distance, cells)
  /// and low their low height (bound_quantile).
  double bound_below = 0.3;  ///< [m] >= 0.
  double bound_above = 0.1;  ///< [m] >= 0.
  int bound_radius = 1;      ///< [cells] >= 0; <= 16 when bound_quantile > 0.
  /// Robust low heights, in [0, 0.5]. 0: low is the minimum of the observed heights (the paper's
  /// bounds), which one outlier far below the ground (a stereo mismatch, a multipath return)
  /// drags down, and the prior with it. > 0: a cell's own low is the lowest height below which
  /// more than max(bound_quantile * n, 1) of its n points lie, and low is the (1 + ceil(m / 4))-th
  /// lowest own low of the m > 1 cells with data in the neighbourhood (detail/low_quantile.hpp):
  /// no single point, no bound_quantile of a cell's points and no quarter of the cells sets it.
  /// Default 0.05: an outlier rate of a few per cent; real ground seen in fewer than 5 % of a
  /// cell's returns stays within bounds when it lies less than bound_below under the rest.
  double bound_quantile = 0.05;
  /// A cell without observations but with observations within bridge_radius cells is sampled
  /// from prior + smoothing only (bridging obscured patches), bounded by the low and highest
  /// heights of the data within that radius (with the margins above). Farther from any data it
  /// is unknown (NaN).
  int bridge_radius = 5;  ///< [cells] >= 0 (0: none); <= 16 when bound_quantile > 0. ~1 m.
  /// true (default): a cell without observations is bridged only when it lies between data: along
  /// its row, its column or a diagonal, the nearest observed cells on the two sides are at most
  /// 2 bridge_radius steps apart. Gaps up to 2 bridge_radius - 1 cells wide are filled; the map
  /// is never extrapolated past the edge of the data. false: any observation within bridge_radius
  /// (the map reaches up to bridge_radius cells beyond the data's edge, where the prior alone
  /// decides the height).
  bool bridge_between_data = true;

  /// Brute-force initialisation grid: heights h with (h + model min_offset) / bin_size a multiple
  /// of 1 / init_subdivisions (the lattice on which the data term has its kinks), within bounds.
  /// >= 1. Default 1: data + prior are piecewise linear in h between lattice points, so their
  /// maximum is on the lattice (up to the model's edge steps).
  int init_subdivisions = 1;

  /// Sweeps per resample() when budget_ms == 0. >= 0. Default 8: steady-state RMSE within 5 % of
  /// a converged run (40 sweeps) on the paper-sized bench scene.
  int sweeps_per_update = 8;
  /// Anytime mode when > 0: resample() sweeps while the next sweep is predicted to end within
  /// budget_ms of the call's start (at least one sweep) [ms]. Not reproducible by nature.
  double budget_ms = 0.0;

  /// A sample of every sampled cell is taken after each sweep whose global index is a multiple
  /// of sample_period. The estimate is their running mean for the first average_window samples,
  /// then an exponential moving average with weight 1 / average_window (forgets burn-in and
  /// samples drawn under stale data). The std of the samples is the per-cell uncertainty.
  int sample_period = 1;    ///< [sweeps] >= 1.
  int average_window = 50;  ///< [samples] >= 1.

  /// Observations of the last horizon_frames add_frame() calls are kept (older ones are
  /// subtracted exactly: a ring of per-frame records); 0 keeps everything until the cell leaves
  /// the window. A cell whose own data all expired keeps its last estimate (frozen), see
  /// GroundGrid.
  int horizon_frames = 0;

  int threads = 1;         ///< Worker threads (>= 1); results do not depend on it.
  std::uint64_t seed = 1;  ///< Seed of the counter-based per-cell random streams.

  /// The paper's data term (section 3.2, Eq. 3): normalised weighting for every cell (no canopy
  /// rule). The rest of the configuration is kept.
  void use_paper_data_term() noexcept {
    weighting = DataWeighting::kNormalised;
    canopy_rise = 0.0;
    seen_spread = 0.0;
  }

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    const auto fail = [](const std::string& what) {
      throw std::invalid_argument("GroundGridParams." + what);
    };
    const auto in = [](double v, double lo, double hi) {
      return v >= lo && v <= hi;  // false for NaN
    };
    if (cols < 1 || cols > 100000) fail("cols must be in [1, 100000]");
    if (rows < 1 || rows > 100000) fail("rows must be in [1, 100000]");
    if (static_cast<double>(cols) * static_cast<double>(rows) > 4e7) {
      fail("cols * rows must be <= 4e7 cells");
    }
    if (!in(resolution, 1e-3, 100.0)) fail("resolution must be in [0.001, 100]");
    if (!(bin_size > 0.0 && bin_size <= 1.0)) fail("bin_size must be in (0, 1]");
    if (!(lambda_g >= 0.0) || !std::isfinite(lambda_g)) fail("lambda_g must be finite, >= 0");
    if (!(sigma_g > 0.0) || !std::isfinite(sigma_g)) fail("sigma_g must be finite, > 0");
    if (!(tempering_count > 0.0) || !std::isfinite(tempering_count)) {
      fail("tempering_count must be finite, > 0");
    }
    if (!(proposal_sigma > 0.0) || !std::isfinite(proposal_sigma)) {
      fail("proposal_sigma must be finite, > 0");
    }
    if (!in(canopy_rise, 0.0, 100.0)) fail("canopy_rise must be in [0, 100]");
    if (!in(canopy_weight, 0.0, 1.0)) fail("canopy_weight must be in [0, 1]");
    if (!in(seen_spread, 0.0, 100.0)) fail("seen_spread must be in [0, 100]");
    if (!in(seen_rise, 0.0, 100.0)) fail("seen_rise must be in [0, 100]");
    if (!in(bound_below, 0.0, 100.0)) fail("bound_below must be in [0, 100]");
    if (!in(bound_above, 0.0, 100.0)) fail("bound_above must be in [0, 100]");
    if (bound_radius < 0 || bound_radius > 1000) fail("bound_radius must be in [0, 1000]");
    if (!in(bound_quantile, 0.0, 0.5)) fail("bound_quantile must be in [0, 0.5]");
    if (bound_quantile > 0.0 &&
        (bound_radius > kMaxRobustRadius || bridge_radius > kMaxRobustRadius)) {
      fail(
          "bound_radius and bridge_radius must be <= 16 when bound_quantile > 0 (robust bounds "
          "look at (2 r + 1)^2 cells for every cell); set bound_quantile to 0 for the minimum "
          "over a wider radius");
    }
    if (bridge_radius < 0 || bridge_radius > 1000) fail("bridge_radius must be in [0, 1000]");
    if (init_subdivisions < 1 || init_subdivisions > 1000) {
      fail("init_subdivisions must be in [1, 1000]");
    }
    if (sweeps_per_update < 0 || sweeps_per_update > 10000) {
      fail("sweeps_per_update must be in [0, 10000]");
    }
    if (!in(budget_ms, 0.0, 10000.0)) fail("budget_ms must be in [0, 10000]");
    if (sample_period < 1 || sample_period > 10000) fail("sample_period must be in [1, 10000]");
    if (average_window < 1 || average_window > 1000000000) {
      fail("average_window must be in [1, 1e9]");
    }
    if (horizon_frames < 0 || horizon_frames > 10000) fail("horizon_frames must be in [0, 10000]");
    if (threads < 1 || threads > 256) fail("threads must be in [1, 256]");
  }
};

}  // namespace undergrowth
