// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GlobalGroundMap: a fixed world raster into which the rolling window's estimate is stitched as
/// the window scrolls (the map a planner or a survey wants; the estimator itself only keeps its
/// window). Layers: height [m], height std [m], the observation count behind each value, and the
/// GroundState (ground_state.hpp) of the visit with the most observations. Eigen only; never
/// prints.
///
/// A visit is one stay of a map cell in the window, from the paint that first covers it to the
/// last before the window leaves it (the estimator forgets a cell that leaves its window and
/// starts afresh when it comes back). With MapMerge::kFuseVisits (the default) a cell's value
/// fuses the final estimates of all its visits, each weighted by its observation count, so a
/// survey that crosses a place on several passes uses all of them; MapMerge::kBestVisit keeps the
/// one visit with the most observations.
///
/// Frames: the raster and the windows are in one world frame (x, y [m]); heights are copied as
/// they are, so the caller shifts them (and the origin) if it runs in a local frame.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth {

/// How GlobalGroundMap combines the visits of a cell.
enum class MapMerge {
  kFuseVisits,  ///< Count-weighted mean of every visit's final estimate (default).
  kBestVisit,   ///< The visit with the most observations (ties: the later) alone.
};

class GlobalGroundMap {
 public:
  /// The raster's layers, all of the map's geometry.
  struct Layers {
    Grid<float> height;             ///< [m]; NaN where never painted.
    Grid<float> height_std;         ///< Std of the sampler's samples [m]; NaN where never painted.
    Grid<float> observation_count;  ///< Observations behind the painted value; 0 where never.
    Grid<std::uint8_t> state;       ///< GroundState of the painting cell; 0 (unknown) where never.
  };

  /// An empty map (every cell unknown) of `geometry`, merging visits by `merge`.
  /// @throws std::invalid_argument for an invalid geometry (GridGeometry::validate()).
  explicit GlobalGroundMap(const GridGeometry& geometry, MapMerge merge = MapMerge::kFuseVisits)
      : merge_(merge) {
    geometry.validate();
    layers_.height = make_unknown_grid<float>(geometry);
    layers_.height_std = make_unknown_grid<float>(geometry);
    layers_.observation_count = Grid<float>(geometry, 0.0F);
    layers_.state = Grid<std::uint8_t>(geometry, static_cast<std::uint8_t>(GroundState::kUnknown));
    if (merge_ == MapMerge::kFuseVisits) {
      open_.resize(geometry.size());
      closed_.resize(geometry.size());
      stamp_.assign(geometry.size(), 0U);
      pos_.assign(geometry.size(), 0U);
    }
  }

  /// The raster covering every window an estimator with `grid`'s window size can use while its
  /// wanted window centres are `centres` [m]: each window (grid.cols x grid.rows cells of
  /// grid.resolution, centred on a centre) widened on every side by `recenter_distance` (the
  /// estimator recentres only once the wanted centre is that far off) and one cell, the union
  /// snapped outwards to the lattice of cell edges at integer multiples of grid.resolution.
  /// Non-finite centres are skipped (the estimator rejects such a pose itself); no finite centre:
  /// a 0 x 0 geometry at the origin.
  /// @throws std::invalid_argument for a bad resolution or recenter_distance;
  /// std::runtime_error when the raster would exceed `max_cells` cells.
  [[nodiscard]] static GridGeometry covering_windows(const std::vector<Position2>& centres,
                                                     const GroundGridParams& grid,
                                                     double recenter_distance,
                                                     double max_cells) {
    const double res = grid.resolution;
    if (!(res > 0.0) || !std::isfinite(res)) {
      throw std::invalid_argument("GlobalGroundMap::covering_windows: resolution must be > 0");
    }
    if (!(recenter_distance >= 0.0) || !std::isfinite(recenter_distance)) {
      throw std::invalid_argument(
          "GlobalGroundMap::covering_windows: recenter_distance must be finite and >= 0");
    }
    const double margin = recenter_distance + res;
    const double half_x = 0.5 * grid.cols * res + margin;
    const double half_y = 0.5 * grid.rows * res + margin;
    Position2 lo = Position2::Constant(std::numeric_limits<double>::infinity());
    Position2 hi = -lo;
    bool any = false;
    for (const Position2& centre : centres) {
      if (!centre.allFinite()) continue;
      any = true;
      lo = lo.cwiseMin(centre - Position2(half_x, half_y));
      hi = hi.cwiseMax(centre + Position2(half_x, half_y));
    }
    GridGeometry g;
    g.resolution = res;
    if (!any) return g;
    g.origin = Position2(std::floor(lo.x() / res) * res, std::floor(lo.y() / res) * res);
    const double cols = std::ceil((hi.x() - g.origin.x()) / res);
    const double rows = std::ceil((hi.y() - g.origin.y()) / res);
    if (!(cols * rows <= max_cells)) {
      throw std::runtime_error("the windows cover " + std::to_string(std::lround(cols * res)) +
                               " m x " + std::to_string(std::lround(rows * res)) +
                               " m, more than the " + std::to_string(std::llround(max_cells)) +
                               " cells the map may have");
    }
    g.cols = static_cast<int>(cols);
    g.rows = static_cast<int>(rows);
    return g;
  }

  /// Paints an estimator's current window: `estimator` is an OnlineGroundEstimator or a
  /// GroundGrid (anything with height(), height_std(), observation_count() and cell_states() on
  /// one geometry). The rule is paint(const Grid<float>&, ...)'s.
  template <typename Estimator>
  void paint(const Estimator& estimator) {
    paint(estimator.height(), estimator.height_std(), estimator.observation_count(),
          estimator.cell_states());
  }

  /// Paints one window (four layers of one geometry, any origin and resolution). Each window cell
  /// with a finite height paints the map cell containing its centre (window cells whose centre
  /// lies outside the map are ignored); where the map is finer than the window, it paints every
  /// map cell whose centre it contains instead, so each map cell under the window takes the one
  /// window cell over its centre and none is left out.
  /// - kFuseVisits: a paint (several window cells in one map cell: their count-weighted mean)
  ///   becomes the value of the cell's open visit when its count is at least the value's (ties
  ///   and growing counts: the later paint; a frozen estimate whose data expired does not
  ///   replace the estimate the data gave). A visit closes at the first paint whose window no
  ///   longer covers the cell's centre. The layers hold, over the closed visits
  ///   and the open one, the mean height weighted by w = count + 1e-3 (a visit without
  ///   observations, a bridged cell, counts next to nothing); the std of that mean, with the
  ///   share of the visits' error variance that they have in common learned from how far
  ///   later visits land from earlier ones (shared_error_fraction(); until it is learned, all
  ///   shared: the visits' weighted std, so fusing never claims more certainty than the visits
  ///   had), widened where visits disagree by more than their stds allow
  ///   (visit_std_scale()); the sum of the counts; and the state of the visit with the most
  ///   observations (ties: the later). A window cell without a finite std adds nothing to the
  ///   std.
  /// - kBestVisit: the map cell takes the window cell's height, std, count and state when the
  ///   window cell's count is at least the count already there (ties: the later window wins):
  ///   a later pass that glimpses the cell at the window's edge, with little data and few
  ///   sweeps, does not overwrite it.
  /// With one visit per cell and counts that do not fall during it (horizon_frames 0), both give
  /// the same layers.
  /// @throws std::invalid_argument when the layers' sizes differ from their geometry's.
  void paint(const Grid<float>& height,
             const Grid<float>& height_std,
             const Grid<float>& observation_count,
             const Grid<std::uint8_t>& state) {
    const std::size_t n = height.geometry.size();
    if (height.data.size() != n || height_std.data.size() != n ||
        observation_count.data.size() != n || state.data.size() != n) {
      throw std::invalid_argument("GlobalGroundMap::paint: the window's layers differ in size");
    }
    if (merge_ == MapMerge::kBestVisit) {
      paint_best(height, height_std, observation_count, state);
    } else {
      paint_fused(height, height_std, observation_count, state);
    }
  }

  /// Bytes per map cell that kFuseVisits holds beside the four layers (kBestVisit: none).
  [[nodiscard]] static constexpr std::size_t fusion_bytes_per_cell() noexcept {
    return sizeof(OpenVisit) + sizeof(ClosedVisits) + 2 * sizeof(std::uint32_t);
  }

  [[nodiscard]] const GridGeometry& geometry() const noexcept { return layers_.height.geometry; }
  [[nodiscard]] const Grid<float>& height() const noexcept { return layers_.height; }
  [[nodiscard]] const Grid<float>& height_std() const noexcept { return layers_.height_std; }
  [[nodiscard]] const Grid<float>& observation_count() const noexcept {
    return layers_.observation_count;
  }
  /// GroundState values (ground_state.hpp), one byte per cell.
  [[nodiscard]] const Grid<std::uint8_t>& state() const noexcept { return layers_.state; }
  [[nodiscard]] const Layers& layers() const noexcept { return layers_; }
  /// kFuseVisits: recomputes the std of every painted cell with what the map has learned so far
  /// about the visits' errors (shared_error_fraction(), visit_std_scale()); a cell's std
  /// otherwise uses what was learned as of its last paint. O(cells); release() calls it.
  void settle() {
    if (merge_ != MapMerge::kFuseVisits) return;
    for (std::size_t i = 0; i < closed_.size(); ++i) {
      if (closed_[i].visits > 0 || open_[i].open) refresh(i);
    }
  }
  /// The share of a visit's error variance that the other visits of its cell share, as the map
  /// has learned it for visits with std `sd` [m] from how far their visits land from each other
  /// (1 until 100 visits of that octave of std closed on cells with earlier ones; kBestVisit:
  /// 1). In [0, 1].
  [[nodiscard]] double shared_error_fraction(double sd) const noexcept {
    const double r = disagreement(sd);
    return std::isnan(r) ? 1.0 : std::clamp(1.0 - r, 0.0, 1.0);
  }
  /// The factor by which the map widens the stds of visits with std `sd` [m]: sqrt(r) where
  /// its visits disagree by r > 1 times what their stds allow (docs/method.md), else 1 (also
  /// until learned). >= 1.
  [[nodiscard]] double visit_std_scale(double sd) const noexcept {
    const double r = disagreement(sd);
    return r > 1.0 ? std::sqrt(r) : 1.0;
  }
  /// Moves the layers out (no copy of a large raster), settled; the map is left empty.
  [[nodiscard]] Layers release() && {
    settle();
    return std::move(layers_);
  }

 private:
  /// A visit's running sums over the window cells of its latest paint.
  struct OpenVisit {
    double w = 0.0;      ///< Sum of the window cells' weights.
    double wh = 0.0;     ///< Sum of weight x height.
    double wsd = 0.0;    ///< Sum of weight x std, over the window cells with a finite std.
    double ws = 0.0;     ///< Sum of their weights.
    double count = 0.0;  ///< Sum of the counts.
    std::uint8_t state = 0;
    float state_count = -1.F;  ///< The count of the window cell that gave `state`.
    bool open = false;
  };
  /// The closed visits of a cell, summed.
  struct ClosedVisits {
    double w = 0.0, wh = 0.0, wsd = 0.0, ws = 0.0, count = 0.0;
    double w2var = 0.0;        ///< Sum over the visits of ws^2 x (their std)^2.
    double best_count = -1.0;  ///< The largest visit count so far, whose state is `state`.
    std::uint32_t visits = 0;
    std::uint8_t state = 0;
  };
  static constexpr double kBridgedWeight = 1e-3;

  /// What the visits that closed on a cell with earlier visits said about their errors, per
  /// octave of the closing visit's std: with h and s the closing visit's height and std, hp the
  /// earlier visits' fused height and sp its std for independent errors, and r = sum q (h -
  /// hp)^2 / sum q (s^2 + sp^2) (each pair weighted by q, the smaller of the two sides' weights:
  /// a short glimpse says little), E[(h - hp)^2] = (1 - rho) (s^2 + sp^2) gives the share of
  /// the error the visits have in common, rho = 1 - r (shared_error_fraction()). Where visits
  /// disagree by more than their stds allow (r > 1: pose drift, which no visit's std knows),
  /// rho = 0 and every std of that octave is too small by sqrt(r) (visit_std_scale()).
  struct SharedError {
    double d2 = 0.0;  ///< Sum of q (h - hp)^2.
    double v = 0.0;   ///< Sum of q (s^2 + sp^2).
    std::size_t pairs = 0;
  };
  static constexpr std::size_t kShareOctaves = 11;  ///< Stds from < 2 mm to >= 1 m.
  static constexpr std::size_t kMinPairs = 100;     ///< Below this, rho = 1.
  [[nodiscard]] static std::size_t share_octave(double sd) noexcept {
    const double o = std::floor(std::log2(sd / 1e-3));  // 0: below 2 mm
    return !(o > 0.0) ? 0 : std::min(static_cast<std::size_t>(o), kShareOctaves - 1);
  }
  /// r of the octave of `sd`, or NaN below kMinPairs pairs.
  [[nodiscard]] double disagreement(double sd) const noexcept {
    const SharedError& e = shared_[share_octave(sd)];
    if (e.pairs < kMinPairs || !(e.v > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    return e.d2 / e.v;
  }

  /// Calls f(i) for the linear index i of each map cell that window cell `cell` of `window`
  /// paints (paint()'s rule): the map cell holding the window cell's centre, or, where the map
  /// is finer than the window, every map cell whose centre lies in the window cell (the same
  /// test as window.cell_of() on that centre, so each map cell has one window cell at most).
  template <typename F>
  void for_each_target(const GridGeometry& window, const CellIndex& cell, F&& f) const {
    const GridGeometry& map = layers_.height.geometry;
    if (!(map.resolution < window.resolution)) {
      if (const auto target = map.cell_of(window.cell_center(cell))) f(map.linear_index(*target));
      return;
    }
    // The map cells whose centres may lie in the window cell (one cell of margin on each side
    // for rounding), each then tested exactly.
    const Position2 lo = window.origin + window.resolution * Position2(cell.col, cell.row);
    const Position2 hi = lo + Position2::Constant(window.resolution);
    // The last map cell whose centre lies at or below `edge` along one axis (unbounded).
    const auto below = [&](double edge, double origin) {
      return std::floor((edge - origin) / map.resolution - 0.5);
    };
    const auto bounded = [](double j, int size) {
      return static_cast<int>(std::clamp(j, 0.0, static_cast<double>(size)));
    };
    const int c0 = bounded(below(lo.x(), map.origin.x()), map.cols);
    const int c1 = bounded(below(hi.x(), map.origin.x()) + 2.0, map.cols);
    const int r0 = bounded(below(lo.y(), map.origin.y()), map.rows);
    const int r1 = bounded(below(hi.y(), map.origin.y()) + 2.0, map.rows);
    for (int r = r0; r < r1; ++r) {
      for (int c = c0; c < c1; ++c) {
        if (window.cell_of(map.cell_center({c, r})) == std::optional<CellIndex>(cell)) {
          f(map.linear_index({c, r}));
        }
      }
    }
  }

  void paint_best(const Grid<float>& height,
                  const Grid<float>& height_std,
                  const Grid<float>& observation_count,
                  const Grid<std::uint8_t>& state) {
    for (int r = 0; r < height.rows(); ++r) {
      for (int c = 0; c < height.cols(); ++c) {
        const float v = height(r, c);
        if (!std::isfinite(v)) continue;
        for_each_target(height.geometry, {c, r}, [&](std::size_t i) {
          if (observation_count(r, c) < layers_.observation_count.data[i]) return;
          layers_.height.data[i] = v;
          layers_.height_std.data[i] = height_std(r, c);
          layers_.observation_count.data[i] = observation_count(r, c);
          layers_.state.data[i] = state(r, c);
        });
      }
    }
  }

  void paint_fused(const Grid<float>& height,
                   const Grid<float>& height_std,
                   const Grid<float>& observation_count,
                   const Grid<std::uint8_t>& state) {
    const GridGeometry& map = layers_.height.geometry;
    ++paints_;
    painted_now_.clear();
    paint_.clear();
    for (int r = 0; r < height.rows(); ++r) {
      for (int c = 0; c < height.cols(); ++c) {
        const float v = height(r, c);
        if (!std::isfinite(v)) continue;
        const float count = observation_count(r, c);
        const double w = weight_of(count);
        const float sd = height_std(r, c);
        for_each_target(height.geometry, {c, r}, [&](std::size_t i) {
          if (stamp_[i] != paints_) {  // the first window cell of this paint in map cell i
            stamp_[i] = paints_;
            pos_[i] = static_cast<std::uint32_t>(painted_now_.size());
            painted_now_.push_back(i);
            paint_.emplace_back();
          }
          OpenVisit& o = paint_[pos_[i]];
          o.w += w;
          o.wh += w * static_cast<double>(v);
          if (std::isfinite(sd)) {
            o.wsd += w * static_cast<double>(sd);
            o.ws += w;
          }
          o.count += static_cast<double>(count);
          if (count >= o.state_count) {
            o.state_count = count;
            o.state = state(r, c);
          }
        });
      }
    }
    // Within a visit, a paint with at least as many observations as the visit's value so far
    // replaces it: later estimates of the same data are better sampled, and an estimate whose
    // data expired (frozen) does not replace the one the data gave.
    for (std::size_t k = 0; k < painted_now_.size(); ++k) {
      OpenVisit& o = open_[painted_now_[k]];
      if (!o.open || paint_[k].count >= o.count) {
        o = paint_[k];
        o.open = true;
      }
    }
    // Visits painted before but not now: closed once the window has left the cell (a cell that
    // is still covered but had no finite height this time keeps its open visit).
    for (const std::size_t i : painted_before_) {
      if (stamp_[i] == paints_ || !open_[i].open) continue;
      if (height.geometry.cell_of(map.cell_center(map.cell_at(i)))) {
        painted_now_.push_back(i);  // still in the window
        continue;
      }
      close_visit(i);
      refresh(i);
    }
    for (const std::size_t i : painted_now_) refresh(i);
    painted_before_.swap(painted_now_);
  }

  [[nodiscard]] static double weight_of(float count) noexcept {
    return (std::isfinite(count) && count > 0.F ? static_cast<double>(count) : 0.0) +
           kBridgedWeight;
  }

  void close_visit(std::size_t i) {
    OpenVisit& o = open_[i];
    ClosedVisits& f = closed_[i];
    if (o.ws > 0.0 && f.ws > 0.0) {  // a later visit: how far it lands from the earlier ones
      const double sd = o.wsd / o.ws;
      const double d = o.wh / o.w - f.wh / f.w;
      const double q = std::min(o.w, f.w);
      SharedError& e = shared_[share_octave(sd)];
      e.d2 += q * d * d;
      e.v += q * (sd * sd + f.w2var / (f.ws * f.ws));
      ++e.pairs;
    }
    absorb(f, o);
    o.open = false;
  }

  /// Adds visit o to the visit sums f.
  static void absorb(ClosedVisits& f, const OpenVisit& o) noexcept {
    f.w2var += o.wsd * o.wsd;  // ws^2 (wsd / ws)^2; 0 without a finite std
    ++f.visits;
    f.w += o.w;
    f.wh += o.wh;
    f.wsd += o.wsd;
    f.ws += o.ws;
    f.count += o.count;
    if (o.count >= f.best_count) {
      f.best_count = o.count;
      f.state = o.state;
    }
  }

  /// The layers of map cell i from its closed visits and its open one.
  void refresh(std::size_t i) {
    ClosedVisits f = closed_[i];
    if (open_[i].open) absorb(f, open_[i]);
    if (!(f.w > 0.0)) return;
    layers_.height.data[i] = static_cast<float>(f.wh / f.w);
    layers_.height_std.data[i] = static_cast<float>(fused_std(f.wsd, f.ws, f.w2var, f.visits));
    layers_.observation_count.data[i] = static_cast<float>(f.count);
    layers_.state.data[i] = f.state;
  }

  /// The std of a fused height: k sqrt(rho s_shared^2 + (1 - rho) s_indep^2), with s_shared =
  /// wsd / ws (the visits' weighted std: errors all shared), s_indep = sqrt(w2var) / ws (the
  /// std of the weighted mean of independent errors), rho = shared_error_fraction(s_shared) and
  /// k = visit_std_scale(s_shared); one visit: k times its std as painted. NaN without a finite
  /// std.
  [[nodiscard]] double fused_std(double wsd,
                                 double ws,
                                 double w2var,
                                 std::uint32_t visits) const noexcept {
    if (!(ws > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    const double shared = wsd / ws;
    const double k = visit_std_scale(shared);
    if (visits <= 1) return k * shared;
    const double rho = shared_error_fraction(shared);
    return k * std::sqrt(rho * shared * shared + (1.0 - rho) * w2var / (ws * ws));
  }

  MapMerge merge_;
  Layers layers_;
  std::array<SharedError, kShareOctaves> shared_{};
  // kFuseVisits only: per map cell, its open visit, its closed visits and the paint that last
  // covered it; the cells painted by the last paint.
  std::vector<OpenVisit> open_;
  std::vector<ClosedVisits> closed_;
  std::vector<std::uint32_t> stamp_;
  std::vector<std::uint32_t> pos_;  ///< Position in painted_now_ of a cell the paint covers.
  std::vector<std::size_t> painted_before_, painted_now_;
  std::vector<OpenVisit> paint_;  ///< The current paint's values, in painted_now_ order.
  std::uint32_t paints_ = 0;
};

}  // namespace undergrowth
