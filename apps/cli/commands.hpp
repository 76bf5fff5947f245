// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Subcommand registration. Each add_*_command() adds one subcommand to `app` with its options and
/// a callback that does the work. A callback reports a runtime failure by throwing
/// std::exception (main() prints "undergrowth: error: <what>" and exits 1); bad flags are CLI11's.

#include <CLI/CLI.hpp>

namespace undergrowth::cli {

void add_run_command(CLI::App& app);           // run_command.cpp
void add_simulate_command(CLI::App& app);      // simulate_command.cpp
void add_demo_command(CLI::App& app);          // demo_command.cpp
void add_drive_command(CLI::App& app);         // drive_command.cpp
void add_bench_command(CLI::App& app);         // bench_command.cpp
void add_config_command(CLI::App& app);        // config_command.cpp
void add_score_stereo_command(CLI::App& app);  // score_stereo_command.cpp
void add_evaluate_command(CLI::App& app);      // evaluate_command.cpp

}  // namespace undergrowth::cli
