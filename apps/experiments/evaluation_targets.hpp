// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The accuracy targets the estimator is held to on the evaluation matrix (docs/evaluate.md,
/// "Targets"), checked on one scenario's summary so that `evaluate` can say which hold:
/// - a vegetated scenario: the proposed RMSE at most 0.8x the best of the per-cell baselines and
///   the paper's form, |ME| <= 15 mm;
/// - a scenario without vegetation (bare ground): the proposed RMSE at most the per-cell
///   median's, |ME| <= 3 mm;
/// - every scenario: at least 95 % of the observed truth cells get an estimate; for the measured
///   cells and for the bridged cells separately, 90-97 % of the errors within +-2 std and the
///   median |error| / std in [0.5, 0.9] (bridged cells only where there are at least
///   kMinCalibrationCells of them: a share over a handful of cells says nothing).
/// All figures are the scenario's medians over seeds (summarise_scenario()).

#include <cstddef>
#include <string>
#include <vector>

#include "experiments/evaluate.hpp"

namespace undergrowth::experiments {

/// Fewest cells of a state whose calibration is checked.
inline constexpr std::size_t kMinCalibrationCells = 30;

/// One target on one scenario.
struct TargetCheck {
  std::string scenario;
  std::string target;  ///< What is measured, e.g. "RMSE / best of baselines and normalised".
  double value = 0.0;  ///< Its value (mm for errors, a share in [0, 1] for shares).
  double low = 0.0;    ///< Bounds of the target: met when low <= value <= high.
  double high = 0.0;
  bool measurable = true;  ///< false: too few cells (value NaN, neither met nor missed).
  bool met = false;
};

/// The targets above for scenario summary `s` (bare ground where !s.vegetated), in the order
/// listed there. @throws std::out_of_range when `s` lacks the proposed or the median method.
[[nodiscard]] std::vector<TargetCheck> check_targets(const ScenarioSummary& s);

}  // namespace undergrowth::experiments
