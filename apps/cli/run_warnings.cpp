// SPDX-License-Identifier: BSD-3-Clause
#include "run_warnings.hpp"

#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace undergrowth::cli {
namespace {

std::string percent(double fraction) {
  return fmt::format("{:.1f} %", 100.0 * fraction);
}

}  // namespace

std::vector<std::string> run_warnings(const PipelineResult& r,
                                      const EstimatorParams& params,
                                      double contact_height) {
  std::vector<std::string> warnings;
  if (r.world_frame) {
    warnings.push_back(world_frame_warning(r.warm_start_weight > 0.0 ? "warm-start" : "prior"));
  }
  if (r.frames_skipped > 0) {
    warnings.push_back(
        fmt::format("{} of {} frames were skipped (unreadable)", r.frames_skipped, r.frames_total));
  }
  if (r.truth && r.truth_cells > 0) {
    const double coverage =
        static_cast<double>(r.truth_cells_estimated) / static_cast<double>(r.truth_cells);
    if (coverage < kWarnTruthCoverage) {
      warnings.push_back(fmt::format(
          "only {} of the ground truth's {} cells got an estimate (below {}): the metrics "
          "describe a small part of the truth; does the drive cover the truth raster?",
          percent(coverage), r.truth_cells, percent(kWarnTruthCoverage)));
    }
  }
  if (r.truth) {
    const double truth_res = r.truth->geometry.resolution;
    const double grid_res = params.grid.resolution;
    if (std::abs(truth_res - grid_res) > 1e-9 * grid_res) {
      warnings.push_back(fmt::format(
          "the ground truth's raster has cells of {} m and the estimator's of {} m "
          "(grid.resolution): {}; set grid.resolution to {} for one estimate per cell",
          truth_res, grid_res,
          truth_res < grid_res ? "each estimate fills every raster cell whose centre it covers"
                               : "each raster cell takes the mean of the estimates whose centres "
                                 "it holds",
          truth_res));
    }
  }
  const double learned = static_cast<double>(r.contact_samples) + r.warm_start_weight;
  if (r.world_frame) {
    // No wheel contact by construction (said above); no base frame whose height could be off.
  } else if (learned < kWarnContactSamples) {
    warnings.push_back(fmt::format(
        "the height model learned from {} wheel-contact samples{} (fewer than {:.0f}), so the "
        "map rests on the {} model; {}",
        r.contact_samples,
        r.warm_start_weight > 0.0
            ? fmt::format(" and a warm start of weight {:.0f}", r.warm_start_weight)
            : std::string(),
        kWarnContactSamples, r.warm_start_weight > 0.0 ? "warm-start" : "prior",
        params.learn_model ? "did the wheels drive over ground the sensor had seen?"
                           : "learning is off (learn_model: false)"));
  } else if (std::abs(r.model_mode) > kWarnModelMode) {
    warnings.push_back(fmt::format(
        "the learned height model's mode sits {:+.0f} mm from the wheels' contact plane (more "
        "than {:.0f} mm): is the base frame's origin {} the ground? Set vehicle.contact_height "
        "in dataset.yaml (now {} m) to the base-frame z of the ground under the wheels "
        "(docs/dataset-format.md)",
        1000.0 * r.model_mode, 1000.0 * kWarnModelMode, r.model_mode < 0.0 ? "above" : "below",
        contact_height));
  }
  if (r.points_read > 0) {
    const auto read = static_cast<double>(r.points_read);
    const double outside = static_cast<double>(r.points_outside_window) / read;
    if (outside > kWarnOutsideWindow) {
      warnings.push_back(fmt::format(
          "{} of the {} points fell outside the estimator's window (more than {}) and were not "
          "used: {}",
          percent(outside), r.points_read, percent(kWarnOutsideWindow),
          r.world_frame
              ? std::string("the clouds reach far beyond the ground truth's raster (the window)")
              : fmt::format("check T_base_sensor and the poses, or the window's size (now {} m x "
                            "{} m: grid.cols x grid.rows cells of grid.resolution, centred "
                            "window_ahead {} m ahead of the base)",
                            params.grid.cols * params.grid.resolution,
                            params.grid.rows * params.grid.resolution, params.window_ahead)));
    }
    const double non_finite = static_cast<double>(r.points_non_finite) / read;
    if (non_finite > kWarnNonFinite) {
      warnings.push_back(
          fmt::format("{} of the {} points were non-finite (more than {}) and "
                      "were dropped",
                      percent(non_finite), r.points_read, percent(kWarnNonFinite)));
    }
  }
  return warnings;
}

std::string world_frame_warning(const std::string& model) {
  return "clouds in the world frame: no trajectory, the height model is the " + model +
         " model (no wheel contact)";
}

}  // namespace undergrowth::cli
