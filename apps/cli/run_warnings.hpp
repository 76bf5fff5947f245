// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The run's warnings (PipelineResult::warnings, summary.json, stderr of `run`; docs/outputs.md):
/// what the user should know about a run's quality, and their thresholds.

#include <string>
#include <vector>

#include "run_result.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

/// The warning of every world-frame run (the map rests on `model`: "prior" or "warm-start").
std::string world_frame_warning(const std::string& model);

/// Thresholds of the run's warnings (PipelineResult::warnings; docs/outputs.md).
inline constexpr double kWarnTruthCoverage = 0.5;      ///< Truth cells with an estimate, below.
inline constexpr double kWarnContactSamples = 1000.0;  ///< Wheel-contact samples, below.
inline constexpr double kWarnOutsideWindow = 0.5;      ///< Fraction of points read, above.
inline constexpr double kWarnNonFinite = 0.05;         ///< Fraction of points read, above.
/// |mode of the learned model| [m], above: the base frame is not on the ground (checked only when
/// the model learned from at least kWarnContactSamples).
inline constexpr double kWarnModelMode = 0.03;

/// The warnings of a finished run `r` (its statistics filled in), in the order summary.json
/// lists them: world frame, skipped frames, truth coverage, the truth's resolution (when it is
/// not the estimator's), the height model (too few contact
/// samples, or a mode off the contact plane at `contact_height` [m]), points outside the window,
/// non-finite points.
std::vector<std::string> run_warnings(const PipelineResult& r,
                                      const EstimatorParams& params,
                                      double contact_height);

}  // namespace undergrowth::cli
