// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The paper's median baseline (section 4.1) as a map a controller can read at any time while
/// points keep arriving: the core's BaselineAccumulator, kept per tile of a fixed world grid.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/baselines.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::experiments {

/// Per-cell median of every observed point height, maintained online on a fixed world grid.
/// insert() appends each point to its cell (O(n)); the grid is cut into square tiles of
/// kTileCells cells, each a BaselineAccumulator, and a tile's medians are recomputed
/// (BaselineAccumulator::maps()) only when one of its cells is read after new points arrived, so
/// reading the cells along the route ahead stays cheap.
/// Small holes can be filled (fill_radius > 0): value() of a cell without observations is the
/// mean of the medians of the observed cells within fill_radius cells (Chebyshev), the way the
/// proposed map bridges obscured cells; otherwise NaN. Without it, every unobserved cell (the
/// shadowed near wall of a ditch, say) makes the limiter treat the ground under a wheel as
/// unknown. Not thread-safe (reads update the cache).
class OnlineMedianMap {
 public:
  /// Side of a tile [cells].
  static constexpr int kTileCells = 8;

  /// @throws std::invalid_argument for an invalid geometry or fill_radius outside [0, 100].
  explicit OnlineMedianMap(const GridGeometry& geometry, int fill_radius = 0);

  /// Adds points in the WORLD frame; non-finite points and points outside the grid are ignored.
  /// Returns how many were added.
  template <typename Source>
  std::size_t insert(const Source& points_world) {
    traits::require_point_source<Source>();
    std::vector<Eigen::Vector3d> points(traits::size(points_world));
    for (std::size_t i = 0; i < points.size(); ++i) points[i] = traits::point(points_world, i);
    return insert_points(points);
  }

  /// Median of a cell's observations [m] (mean of the two middle ones for an even count); NaN
  /// for a cell without observations or outside the grid.
  [[nodiscard]] double cell(int row, int col) const;

  /// The map's value of a cell [m]: its median, or (without observations) the hole filling
  /// described above; NaN when neither exists or outside the grid.
  [[nodiscard]] double value(int row, int col) const;

  /// Bilinear between cell values (value()) at cell centres, as traits::HeightField<Grid<float>>:
  /// NaN unless the four surrounding cells all have a value.
  [[nodiscard]] double height(const Position2& p) const;

  /// The whole map (value() of every cell).
  [[nodiscard]] Grid<float> grid() const;

  [[nodiscard]] const GridGeometry& geometry() const noexcept { return geometry_; }
  [[nodiscard]] int fill_radius() const noexcept { return fill_radius_; }

 private:
  std::size_t insert_points(const std::vector<Eigen::Vector3d>& points_world);
  [[nodiscard]] std::size_t tile_of(int row, int col) const noexcept;
  /// Copies a dirty tile's medians into median_.
  void refresh(std::size_t tile) const;

  GridGeometry geometry_;
  int fill_radius_ = 0;
  int tile_cols_ = 0;
  std::vector<BaselineAccumulator> tiles_;           ///< Row-major over tiles.
  std::vector<std::vector<Eigen::Vector3d>> batch_;  ///< insert()'s points per tile (scratch).
  mutable std::vector<float> median_;                ///< Per cell of geometry_, valid unless dirty.
  mutable std::vector<std::uint8_t> dirty_;          ///< Per tile.
};

}  // namespace undergrowth::experiments

template <>
struct undergrowth::traits::HeightField<undergrowth::experiments::OnlineMedianMap> {
  static double height(const undergrowth::experiments::OnlineMedianMap& m,
                       const undergrowth::Position2& p) {
    return m.height(p);
  }
};
