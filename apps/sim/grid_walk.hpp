// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// 2-D digital differential analyser (Amanatides & Woo 1987): visits, in order along a ray, the
/// cells of a regular grid that the ray's horizontal projection crosses. Used by the terrain
/// (height blocks and lattice cells) and the vegetation index.

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

namespace undergrowth::sim::detail {

/// A regular 2-D grid: cell (ix, iy) covers [x0 + ix*size, x0 + (ix+1)*size) x [same in y].
struct WalkGrid {
  double x0 = 0.0;
  double y0 = 0.0;
  double size = 1.0;
  int nx = 0;
  int ny = 0;
};

/// Clips the ray o + t d, t in [t0, t1], to the grid's bounding box (horizontal slab test).
/// Returns false when nothing is left.
inline bool clip_to_grid(
    const WalkGrid& g, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& t0, double& t1) {
  const double lo[2] = {g.x0, g.y0};
  const double hi[2] = {g.x0 + g.nx * g.size, g.y0 + g.ny * g.size};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-300) {
      if (o[k] < lo[k] || o[k] >= hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - o[k]) / d[k];
    double tb = (hi[k] - o[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

/// Calls visit(ix, iy, ta, tb) for each cell crossed by o + t d on [t0, t1] (t0 <= t1 already
/// clipped to the grid), in increasing t, with [ta, tb] the part of the ray inside the cell.
/// Stops early when visit returns true. `d` need not be unit; only its x, y are used for the
/// walk. A vertical ray visits one cell.
template <typename Visit>
void walk_cells(const WalkGrid& g,
                const Eigen::Vector3d& o,
                const Eigen::Vector3d& d,
                double t0,
                double t1,
                Visit&& visit) {
  const double inv_size = 1.0 / g.size;
  const double px = o.x() + t0 * d.x();
  const double py = o.y() + t0 * d.y();
  // Inside the grid after clipping, so the offsets are >= 0 up to rounding: truncation is
  // floor, and the clamp absorbs the rounding.
  int ix = static_cast<int>(std::max(0.0, (px - g.x0) * inv_size));
  int iy = static_cast<int>(std::max(0.0, (py - g.y0) * inv_size));
  ix = std::min(ix, g.nx - 1);
  iy = std::min(iy, g.ny - 1);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  int step_x = 0;
  int step_y = 0;
  double next_x = kInf;
  double next_y = kInf;
  double delta_x = kInf;
  double delta_y = kInf;
  if (d.x() > 0.0) {
    step_x = 1;
    delta_x = g.size / d.x();
    next_x = (g.x0 + (ix + 1) * g.size - o.x()) / d.x();
  } else if (d.x() < 0.0) {
    step_x = -1;
    delta_x = -g.size / d.x();
    next_x = (g.x0 + ix * g.size - o.x()) / d.x();
  }
  if (d.y() > 0.0) {
    step_y = 1;
    delta_y = g.size / d.y();
    next_y = (g.y0 + (iy + 1) * g.size - o.y()) / d.y();
  } else if (d.y() < 0.0) {
    step_y = -1;
    delta_y = -g.size / d.y();
    next_y = (g.y0 + iy * g.size - o.y()) / d.y();
  }
  double ta = t0;
  for (;;) {
    const double tb = std::min({next_x, next_y, t1});
    if (visit(ix, iy, ta, std::max(ta, tb))) return;
    if (tb >= t1) return;
    if (next_x < next_y) {
      ix += step_x;
      next_x += delta_x;
    } else {
      iy += step_y;
      next_y += delta_y;
    }
    if (ix < 0 || iy < 0 || ix >= g.nx || iy >= g.ny) return;
    ta = tb;
  }
}

}  // namespace undergrowth::sim::detail
