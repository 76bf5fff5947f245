// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/evaluation_targets.hpp"

#include <cmath>
#include <limits>

namespace undergrowth::experiments {

std::vector<TargetCheck> check_targets(const ScenarioSummary& s) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<TargetCheck> out;
  const auto add = [&](const std::string& target, double value, double low, double high) {
    TargetCheck t;
    t.scenario = s.scenario;
    t.target = target;
    t.value = value;
    t.low = low;
    t.high = high;
    t.met = value >= low && value <= high;  // false for NaN
    out.push_back(t);
  };
  const MethodSummary& proposed = s.methods.at("proposed");
  if (s.vegetated) {
    add("RMSE / best of baselines and normalised", s.proposed_ratio_to_best_reference, 0.0, 0.8);
  } else {
    add("RMSE / median's", proposed.rmse / s.methods.at("median").rmse, 0.0, 1.0);
  }
  add("|ME| [mm]", 1000.0 * std::abs(proposed.mean_error), 0.0, s.vegetated ? 15.0 : 3.0);
  const auto coverage = s.coverage.find("proposed");
  add("observed truth cells with an estimate",
      coverage == s.coverage.end() ? kNaN : coverage->second, 0.95, 1.0);
  for (const std::string state : {"measured", "bridged"}) {
    const auto it = s.calibration.find(state);
    const bool enough = it != s.calibration.end() && it->second.cells >= kMinCalibrationCells;
    add(state + " cells: errors within +-2 std", enough ? it->second.within_two_std : kNaN, 0.90,
        0.97);
    add(state + " cells: median |error| / std", enough ? it->second.median_abs_z : kNaN, 0.5, 0.9);
    if (!enough) out[out.size() - 2].measurable = out[out.size() - 1].measurable = false;
  }
  return out;
}

}  // namespace undergrowth::experiments
