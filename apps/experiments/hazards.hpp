// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The stretches of the route around each hazard (ruts, cross tracks, the washout), over which
/// the experiment's statistics are taken.

#include <string>
#include <utility>
#include <vector>

#include "sim/field_simulator.hpp"

namespace undergrowth::experiments {

/// A stretch of the route [s0, s1] around one kind of hazard.
struct HazardInterval {
  std::string kind;    ///< "rut", "cross_track", "ditch".
  double s0 = 0.0;     ///< [m]
  double s1 = 0.0;     ///< [m]
  double depth = 0.0;  ///< Deepest point of the merged hazards [m].
};

/// The hazard kinds the experiment reports, in the order of its table.
[[nodiscard]] const std::vector<std::string>& hazard_kinds();

/// A kind as printed ("cross_track" -> "cross track").
[[nodiscard]] std::string hazard_label(const std::string& kind);

/// Each hazard (where a wheel path enters a feature, Field::hazards_along) as the stretch
/// [s - before, s + after] of the base's arc length, clipped to [0, length]; overlapping
/// stretches of the same kind are merged. `after` covers the wheel crossing the feature and the
/// body's response (a ~1.7 Hz heave mode damped at 0.4 rings for ~0.6 s). Sorted by s0.
[[nodiscard]] std::vector<HazardInterval> hazard_intervals(const std::vector<sim::Hazard>& hazards,
                                                           double length,
                                                           double before = 0.3,
                                                           double after = 2.0);

/// The stretches of `intervals` of one kind, as [s0, s1] pairs.
[[nodiscard]] std::vector<std::pair<double, double>> stretches_of(
    const std::vector<HazardInterval>& intervals, const std::string& kind);

}  // namespace undergrowth::experiments
