// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The run's JSON reports: timing.json and metrics.json (docs/outputs.md).

#include <string>
#include <vector>

#include "run_result.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

/// The per-stage timing summary as JSON (medians, means, p95 in ms, and every update).
std::string timing_json(const std::vector<UpdateTiming>& timings);

/// The metrics as JSON (mm).
std::string metrics_json(const PipelineResult& result);

}  // namespace undergrowth::cli
