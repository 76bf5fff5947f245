// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Writing a run's output folder (docs/outputs.md).

#include <filesystem>
#include <string>
#include <vector>

#include "run_result.hpp"

namespace undergrowth::cli {

/// Writes ground.tif, ground_std.tif, ground_state.tif, baseline_{mean,median,min}.tif,
/// ground.yaml, ground.png, timing.json, height_model.txt, (with ground truth) metrics.json and
/// (with visual odometry) poses_vo.txt into `out`, each atomically, then summary.json (the
/// manifest: every file above with its size and SHA-256, and the run's statistics and warnings) as
/// the last file. Returns the names written, summary.json last.
std::vector<std::string> write_run_outputs(const std::filesystem::path& out,
                                           const PipelineResult& result);

}  // namespace undergrowth::cli
