// SPDX-License-Identifier: BSD-3-Clause
#pragma once

// Helpers shared by the GroundGrid part tests: random models, points in cells, bit equality,
// slots by local cell, small parameter sets.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "support/synthetic_terrain.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth::testing {

using Points = std::vector<Eigen::Vector3d>;
using undergrowth::CellState;
using undergrowth::DataWeighting;
using undergrowth::GroundGrid;
using undergrowth::GroundGridParams;
using undergrowth::HeightModel;
using undergrowth::HeightModelParams;
using undergrowth::Position2;

inline double uniform(std::mt19937_64& rng, double a, double b) {
  return a + (b - a) * undergrowth::testing::SyntheticTerrain::uniform(rng);
}
inline double normal(std::mt19937_64& rng) {
  return undergrowth::testing::SyntheticTerrain::normal(rng);
}

/// A model with a random shape: a mixture of a ground peak and a canopy tail.
inline HeightModel<> random_model(std::mt19937_64& rng, HeightModelParams mp = {}) {
  mp.prior_strength = 0.0;
  HeightModel<> m(mp);
  const double noise = uniform(rng, 0.005, 0.05);
  const double canopy = uniform(rng, 0.02, 0.3);
  const double share = uniform(rng, 0.1, 0.9);
  std::vector<double> dz(20000);
  for (double& d : dz) {
    d = uniform(rng, 0.0, 1.0) < share ? noise * normal(rng)
                                       : -canopy * std::log(1.0 - uniform(rng, 0.0, 1.0));
  }
  m.add_samples(dz, std::vector<double>(dz.size(), 1.0));
  return m;
}

/// A model of visible ground with stereo noise only: N(0, sigma).
inline HeightModel<> ground_model(double sigma, std::uint64_t seed) {
  HeightModelParams mp;
  mp.prior_strength = 0.0;
  HeightModel<> model(mp);
  std::mt19937_64 rng(seed);
  std::vector<double> dz(50000);
  for (double& d : dz) d = sigma * normal(rng);
  model.add_samples(dz, std::vector<double>(dz.size(), 1.0));
  return model;
}

/// `n` points in cell (col, row) of a grid at resolution `res` anchored at the origin, at
/// ground + offsets drawn from `draw`.
template <typename Draw>
inline void add_cell_points(
    Points& pts, int col, int row, double res, double ground, int n, Draw draw) {
  for (int i = 0; i < n; ++i) {
    const double x = (col + 0.1 + 0.8 * (i % 7) / 7.0) * res;
    const double y = (row + 0.1 + 0.8 * (i % 5) / 5.0) * res;
    pts.emplace_back(x, y, ground + draw());
  }
}

inline bool same_bits(const undergrowth::Grid<float>& a, const undergrowth::Grid<float>& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

/// Local (col, row) of the window -> storage slot.
inline std::size_t slot(const GroundGrid<>& g, int col, int row) {
  return g.window().slot_of_local({col, row});
}

inline GroundGridParams small_params(int cols, int rows) {
  GroundGridParams p;
  p.cols = cols;
  p.rows = rows;
  p.sweeps_per_update = 1;
  return p;
}

/// Runs `updates` resample() calls.
inline void run(GroundGrid<>& g, const HeightModel<>& m, int updates) {
  for (int i = 0; i < updates; ++i) g.resample(m);
}

}  // namespace undergrowth::testing
