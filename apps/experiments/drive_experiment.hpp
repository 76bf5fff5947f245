// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The closed-loop speed-control experiment as `undergrowth drive` reports it (paper 5.2,
/// Figure 6): the four runs along the field's traverse, their acceleration statistics over the
/// whole route and over each kind of hazard, and their series resampled on distance.

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "experiments/drive_params.hpp"
#include "experiments/drive_run.hpp"
#include "experiments/drive_statistics.hpp"
#include "experiments/hazards.hpp"
#include "sim/field_simulator.hpp"
#include "sim/routes.hpp"

namespace undergrowth::experiments {

/// The paper's reductions of the vertical acceleration with speed control (5.2) [%].
inline constexpr double kPaperPeakReduction = 16.0;   ///< Peak, whole traverse.
inline constexpr double kPaperDitchReduction = 20.0;  ///< Peak, in the ditch.

/// A run's statistics by region: "overall" (the whole run) and each kind of hazard_kinds() that
/// has a stretch in `intervals`.
using RegionStats = std::map<std::string, AccelerationStats>;

[[nodiscard]] RegionStats region_stats(const DriveRun& run,
                                       const std::vector<HazardInterval>& intervals);

/// Everything the experiment measured; runs, stats and series are in all_speed_controls() order.
struct DriveReport {
  sim::Path route;  ///< The field's traverse.
  std::vector<sim::Hazard> hazards;
  std::vector<HazardInterval> intervals;
  std::vector<DriveRun> runs;
  std::vector<RegionStats> stats;
  /// "overall", then the hazard kinds present along the route, in hazard_kinds() order.
  std::vector<std::string> regions;
  double series_spacing = 0.05;  ///< Bin of `series` [m].
  std::vector<DecimatedRun> series;
};

/// Runs all_speed_controls() along sim::traverse_path(field.params()) on `threads` threads (the
/// results do not depend on it); `progress` as for run_drive_experiment.
/// @throws std::invalid_argument for invalid params or threads < 1; std::runtime_error when a
///         run stalls.
[[nodiscard]] DriveReport drive_experiment(
    const sim::Field& field,
    const DriveParams& params,
    std::uint64_t seed,
    int threads,
    const std::function<void(double, double)>& progress = {});

}  // namespace undergrowth::experiments
