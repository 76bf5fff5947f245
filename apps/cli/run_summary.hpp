// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// summary.json: the last file every `undergrowth run` writes (docs/outputs.md). It is the
/// run's manifest -- every other output with its size and SHA-256, so a complete output set is
/// recognisable and a partial one (a killed run) is not -- and its account: points read, used,
/// outside the window and non-finite, frames, cells estimated by state, the model's sample
/// weight, the warnings and the wall time.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "run_result.hpp"

namespace undergrowth::cli {

/// The manifest's file name, and the value of its "format" key.
inline constexpr const char* kSummaryFile = "summary.json";
inline constexpr const char* kSummaryFormat = "undergrowth-run-summary/1";

/// One output file as the manifest lists it.
struct ManifestEntry {
  std::string file;  ///< Name inside the output folder.
  std::uintmax_t bytes = 0;
  std::string sha256;  ///< 64 lowercase hex digits.
};

/// The summary document. `wall_time_s` is from result.started to now.
std::string summary_json(const PipelineResult& result,
                         const std::vector<ManifestEntry>& outputs,
                         double wall_time_s);

/// Digests `files` (names inside `out`, as written) and writes out/summary.json atomically.
/// @throws std::runtime_error naming the file that could not be read or written.
void write_run_summary(const std::filesystem::path& out,
                       const PipelineResult& result,
                       const std::vector<std::string>& files);

/// The output names an earlier summary.json lists (its "outputs" entries' "file" values), keeping
/// only plain file names (no path separator, not "." or ".."); empty when the file is absent or
/// lists none.
std::vector<std::string> manifest_files(const std::filesystem::path& summary);

}  // namespace undergrowth::cli
