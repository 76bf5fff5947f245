// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GlobalGroundMap: a fixed world raster into which the rolling window's estimate is stitched as
/// the window scrolls (the map a planner or a survey wants; the estimator itself only keeps its
/// window). Layers: height [m], height std [m], the observation count behind each value, and the
/// GroundState (ground_state.hpp) of the window cell that wrote it. Eigen only; never prints.
///
/// Frames: the raster and the windows are in one world frame (x, y [m]); heights are copied as
/// they are, so the caller shifts them (and the origin) if it runs in a local frame.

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

class GlobalGroundMap {
 public:
  /// The raster's layers, all of the map's geometry.
  struct Layers {
    Grid<float> height;             ///< [m]; NaN where never painted.
    Grid<float> height_std;         ///< Std of the sampler's samples [m]; NaN where never painted.
    Grid<float> observation_count;  ///< Observations behind the painted value; 0 where never.
    Grid<std::uint8_t> state;       ///< GroundState of the painting cell; 0 (unknown) where never.
  };

  /// An empty map (every cell unknown) of `geometry`.
  /// @throws std::invalid_argument for an invalid geometry (GridGeometry::validate()).
  explicit GlobalGroundMap(const GridGeometry& geometry) {
    geometry.validate();
    layers_.height = make_unknown_grid<float>(geometry);
    layers_.height_std = make_unknown_grid<float>(geometry);
    layers_.observation_count = Grid<float>(geometry, 0.0F);
    layers_.state = Grid<std::uint8_t>(geometry, static_cast<std::uint8_t>(GroundState::kUnknown));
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

  /// Paints one window (four layers of one geometry, any origin and resolution): for each window
  /// cell with a finite height, the map cell containing its centre takes the window cell's
  /// height, std, count and state when the window cell's observation count is at least the count
  /// already there (ties: the later window wins). A map cell thus keeps the estimate of the
  /// window visit that saw it with the most data: a later pass that glimpses it at the window's
  /// edge, with little data and few sweeps, does not overwrite it. Window cells whose centre lies
  /// outside the map are ignored.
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
    for (int r = 0; r < height.rows(); ++r) {
      for (int c = 0; c < height.cols(); ++c) {
        const float v = height(r, c);
        if (!std::isfinite(v)) continue;
        const auto cell = layers_.height.geometry.cell_of(height.geometry.cell_center({c, r}));
        if (!cell || observation_count(r, c) < layers_.observation_count.at(*cell)) continue;
        layers_.height.at(*cell) = v;
        layers_.height_std.at(*cell) = height_std(r, c);
        layers_.observation_count.at(*cell) = observation_count(r, c);
        layers_.state.at(*cell) = state(r, c);
      }
    }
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
  /// Moves the layers out (no copy of a large raster); the map is left empty.
  [[nodiscard]] Layers release() && { return std::move(layers_); }

 private:
  Layers layers_;
};

}  // namespace undergrowth
