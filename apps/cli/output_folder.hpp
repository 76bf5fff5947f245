// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The output folder of `undergrowth run`: checked before the run starts (not after an hour of
/// work), and emptied of the previous run's outputs so that a folder never mixes two runs.

#include <filesystem>
#include <string>
#include <vector>

namespace undergrowth::cli {

/// Every name write_run_outputs() may write, summary.json included.
const std::vector<std::string>& run_output_names();

/// Makes `out` ready for a run:
///   1. creates it (with its parents) when absent;
///   2. checks that it is a directory in which this process can create files (it creates and
///      removes a probe file);
///   3. removes the previous run's outputs: summary.json first (so a half-cleaned folder is never
///      taken for a complete set), then the files its manifest listed, every name of
///      run_output_names(), and the temporary files of interrupted atomic writes of those names
///      ("<name>.tmp" and "<name>.tmp-<pid>").
/// Only regular files and symbolic links directly inside `out` are removed (a link itself, never
/// its target); nothing else in the folder is touched.
/// @return the names removed, in removal order.
/// @throws std::runtime_error "<out>: <problem>" when `out` cannot be created, is not a
/// directory, is not writable, or an old output cannot be removed.
std::vector<std::string> prepare_output_folder(const std::filesystem::path& out);

}  // namespace undergrowth::cli
