// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// SceneRunner: drives OnlineGroundEstimator over synthetic frames and keeps the timings of its
/// own stage loop (UpdateResult) per update, with the map's error against the exact truth.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "bench_support/synthetic_terrain.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/height_model.hpp"

namespace undergrowth::bench {

/// How the frames are made.
struct Scene {
  int cells = 100;             ///< Window side [cells].
  double resolution = 0.1;     ///< [m]
  std::size_t points = 30000;  ///< Points per frame.
  /// true: the vehicle drives along +x at `speed` and a stereo-like sensor sees [2, 9] m ahead
  /// (density falling as 1 / distance); the window is centred 4 m ahead and scrolls. false: a
  /// static window observed uniformly (every cell gets data: the full-grid worst case).
  bool drive = true;
  double speed = 1.5;     ///< [m/s]
  double rate_hz = 10.0;  ///< Frame rate.
  /// Width of the sensor's footprint across the track [m]; 0: the window's width.
  double footprint_width = 0.0;
  /// Learn the height model from wheel contacts while driving (example_vehicle(), warm-started
  /// from the scene's model; the base rides on the plane through the ground under its wheels).
  /// drive only.
  bool learn_model = false;
};

/// Per-update stage times of one run [ms] (UpdateResult, plus the map output) and its accuracy.
struct RunResult {
  std::vector<double> model, hist, init, resample, other, total;
  std::vector<double> cpu_model, cpu_hist, cpu_init, cpu_resample, cpu_total;  ///< CPU [ms]
  std::vector<double> rmse;  ///< Per update, over cells with observations and an estimate [m].
  std::vector<double> me;    ///< Mean error (bias) over the same cells [m].
  double sweeps_per_update = 0.0;
  double bytes_per_cell = 0.0;
  Grid<float> height;  ///< Final map.
};

class SceneRunner {
 public:
  /// Both must outlive the runner. `model` is the estimator's warm start (weight uncapped).
  SceneRunner(const SyntheticTerrain& terrain, const HeightModel<>& model)
      : terrain_(terrain), model_(model) {}

  /// `updates` updates of `scene` through OnlineGroundEstimator::update_world with grid params
  /// `gp` (its cols, rows and resolution replaced by the scene's). The frames come from `seed`:
  /// two runs with the same scene and seed see the same points. "other" is the estimator's
  /// other_ms plus the map output (height() and height_std()).
  [[nodiscard]] RunResult run(const Scene& scene,
                              GroundGridParams gp,
                              int updates,
                              std::uint64_t seed) const;

 private:
  const SyntheticTerrain& terrain_;
  const HeightModel<>& model_;
};

}  // namespace undergrowth::bench
