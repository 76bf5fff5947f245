// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The run's JSON reports: timing.json and metrics.json (docs/outputs.md).

#include <map>
#include <string>
#include <vector>

#include "dataset/json_writer.hpp"
#include "run_result.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

/// One stage's time per update [ms] over a run's updates (all 0 for none).
struct StageStats {
  double median = 0.0;  ///< percentile() 50.
  double mean = 0.0;
  double p95 = 0.0;  ///< percentile() 95.
};

/// The statistics of `field` (e.g. &UpdateTiming::resampling_ms) over `timings`: what
/// timing.json reports and `demo` prints.
StageStats stage_stats(const std::vector<UpdateTiming>& timings, double UpdateTiming::*field);

/// The per-stage timing summary as JSON (medians, means, p95 in ms, and every update).
std::string timing_json(const std::vector<UpdateTiming>& timings);

/// The metrics as JSON (mm).
std::string metrics_json(const PipelineResult& result);
/// The "calibration" object of metrics.json and evaluate's JSON: per state, cells, within_2std
/// and median_abs_error_over_std.
void write_calibration(apps::JsonWriter& w, const std::map<std::string, Calibration>& by_state);

}  // namespace undergrowth::cli
