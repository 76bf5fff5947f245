// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Statistics of a run's vertical acceleration, and a run resampled on distance for figures.
/// Weighted by distance travelled (each dt sample by the distance it covers), so a slower run is
/// not credited for the extra time it spends on smooth ground.

#include <utility>
#include <vector>

#include "experiments/drive_run.hpp"

namespace undergrowth::experiments {

/// |vertical acceleration| over part of a run.
struct AccelerationStats {
  double peak = 0.0;       ///< Largest |a| [m/s^2]; NaN when no sample is selected.
  double p95 = 0.0;        ///< 95th percentile of |a|, weighted by distance [m/s^2]; NaN if none.
  double rms = 0.0;        ///< Distance-weighted RMS of a [m/s^2].
  double distance = 0.0;   ///< Distance covered by the selected samples [m].
  double time = 0.0;       ///< Time spent in them [s].
  double min_speed = 0.0;  ///< Lowest speed among them [m/s].
};

/// Statistics of the samples whose distance lies in any of `stretches` ([s0, s1] pairs); an
/// empty list selects the whole run. Each sample i >= 1 is weighted by the distance covered in
/// the step that ends at it.
[[nodiscard]] AccelerationStats acceleration_stats(
    const DriveRun& run, const std::vector<std::pair<double, double>>& stretches = {});

/// 100 (1 - value / reference) [%]: positive when `value` is below the reference.
[[nodiscard]] double reduction_percent(double value, double reference);

/// A run resampled on distance bins of `spacing` metres (for figures and JSON): bin k covers
/// [k spacing, (k + 1) spacing) of arc length; empty bins (none when spacing exceeds the distance
/// of one dynamics step) are left out.
struct DecimatedRun {
  std::vector<double> distance;      ///< Bin centre [m].
  std::vector<double> time;          ///< Time of the bin's first sample [s].
  std::vector<double> speed;         ///< Mean speed in the bin [m/s].
  std::vector<double> command;       ///< Lowest command in force in the bin [m/s].
  std::vector<double> acceleration;  ///< Signed acceleration of largest magnitude in the bin.
  std::vector<double> max_abs_acceleration;  ///< Largest |a| in the bin [m/s^2].
};

/// @throws std::invalid_argument for spacing <= 0 or not finite.
[[nodiscard]] DecimatedRun decimate(const DriveRun& run, double spacing);

}  // namespace undergrowth::experiments
