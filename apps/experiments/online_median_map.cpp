// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/online_median_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

namespace undergrowth::experiments {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int tiles_along(int cells) {
  return (cells + OnlineMedianMap::kTileCells - 1) / OnlineMedianMap::kTileCells;
}

/// The cells [row0, row0 + kTileCells) x [col0, col0 + kTileCells) of `g`, clipped to it.
GridGeometry tile_geometry(const GridGeometry& g, int row0, int col0) {
  GridGeometry t;
  t.resolution = g.resolution;
  t.origin = g.origin + g.resolution * Position2(col0, row0);
  t.cols = std::min(OnlineMedianMap::kTileCells, g.cols - col0);
  t.rows = std::min(OnlineMedianMap::kTileCells, g.rows - row0);
  return t;
}

}  // namespace

OnlineMedianMap::OnlineMedianMap(const GridGeometry& geometry, int fill_radius)
    : geometry_((geometry.validate(), geometry)),
      fill_radius_(fill_radius),
      tile_cols_(tiles_along(geometry.cols)),
      median_(geometry.size(), std::numeric_limits<float>::quiet_NaN()) {
  if (fill_radius < 0 || fill_radius > 100) {
    throw std::invalid_argument("OnlineMedianMap: fill_radius must be in [0, 100]");
  }
  const int tile_rows = tiles_along(geometry.rows);
  tiles_.reserve(static_cast<std::size_t>(tile_rows) * static_cast<std::size_t>(tile_cols_));
  for (int tr = 0; tr < tile_rows; ++tr) {
    for (int tc = 0; tc < tile_cols_; ++tc) {
      tiles_.emplace_back(tile_geometry(geometry_, tr * kTileCells, tc * kTileCells));
    }
  }
  batch_.resize(tiles_.size());
  dirty_.assign(tiles_.size(), 0);
}

std::size_t OnlineMedianMap::tile_of(int row, int col) const noexcept {
  return static_cast<std::size_t>(row / kTileCells) * static_cast<std::size_t>(tile_cols_) +
         static_cast<std::size_t>(col / kTileCells);
}

std::size_t OnlineMedianMap::insert_points(const std::vector<Eigen::Vector3d>& points_world) {
  std::vector<std::size_t> touched;
  std::size_t added = 0;
  for (const Eigen::Vector3d& p : points_world) {
    if (!p.allFinite()) continue;
    const std::optional<CellIndex> c = geometry_.cell_of(p.head<2>());
    if (!c) continue;
    const std::size_t t = tile_of(c->row, c->col);
    if (batch_[t].empty()) touched.push_back(t);
    // The tile gets the point at its cell's centre: the cell is decided here, once, on the
    // map's own geometry.
    const Position2 centre = geometry_.cell_center(*c);
    batch_[t].emplace_back(centre.x(), centre.y(), p.z());
    ++added;
  }
  for (const std::size_t t : touched) {
    if (tiles_[t].insert(batch_[t]) != batch_[t].size()) {
      throw std::logic_error("OnlineMedianMap: a tile refused a point of one of its cells");
    }
    batch_[t].clear();
    dirty_[t] = 1;
  }
  return added;
}

void OnlineMedianMap::refresh(std::size_t tile) const {
  const BaselineMaps maps = tiles_[tile].maps();
  const GridGeometry& tg = maps.median.geometry;
  const auto row0 = static_cast<int>(tile / static_cast<std::size_t>(tile_cols_)) * kTileCells;
  const auto col0 = static_cast<int>(tile % static_cast<std::size_t>(tile_cols_)) * kTileCells;
  for (int r = 0; r < tg.rows; ++r) {
    for (int c = 0; c < tg.cols; ++c) {
      median_[geometry_.linear_index({col0 + c, row0 + r})] = maps.median(r, c);
    }
  }
  dirty_[tile] = 0;
}

double OnlineMedianMap::cell(int row, int col) const {
  if (!geometry_.contains({col, row})) return kNaN;
  const std::size_t t = tile_of(row, col);
  if (dirty_[t] != 0) refresh(t);
  return static_cast<double>(median_[geometry_.linear_index({col, row})]);
}

double OnlineMedianMap::value(int row, int col) const {
  const double m = cell(row, col);
  if (!std::isnan(m) || fill_radius_ == 0 || !geometry_.contains({col, row})) return m;
  double sum = 0.0;
  int count = 0;
  for (int r = std::max(0, row - fill_radius_);
       r <= std::min(geometry_.rows - 1, row + fill_radius_); ++r) {
    for (int c = std::max(0, col - fill_radius_);
         c <= std::min(geometry_.cols - 1, col + fill_radius_); ++c) {
      const double v = cell(r, c);
      if (std::isnan(v)) continue;
      sum += v;
      ++count;
    }
  }
  return count > 0 ? sum / count : kNaN;
}

double OnlineMedianMap::height(const Position2& p) const {
  return bilinear(geometry_, p, [this](int row, int col) { return value(row, col); });
}

Grid<float> OnlineMedianMap::grid() const {
  Grid<float> out(geometry_);
  for (int r = 0; r < geometry_.rows; ++r) {
    for (int c = 0; c < geometry_.cols; ++c) out(r, c) = static_cast<float>(value(r, c));
  }
  return out;
}

}  // namespace undergrowth::experiments
