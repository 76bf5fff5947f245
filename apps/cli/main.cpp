// SPDX-License-Identifier: BSD-3-Clause
// The `undergrowth` command: parses the command line and maps failures to exit codes
// (0 success, 1 runtime error with one message on stderr, CLI11's codes for bad flags).

#include <cstdlib>
#include <exception>
#include <new>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <opencv2/core/utils/logger.hpp>

#include "commands.hpp"
#include "undergrowth/version.hpp"

int main(int argc, char** argv) {
  // One message per error: ours. OpenCV's log lines (e.g. a decoder's complaint) stay silent.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  CLI::App app{
      "undergrowth: the ground height hidden under vegetation, and safe speeds over it\n"
      "(Ross et al., 'Finding the ground hidden in the grass', ACRA 2015)"};
  app.set_version_flag("--version", UNDERGROWTH_VERSION_STRING);
  app.require_subcommand(1);
  undergrowth::cli::add_run_command(app);
  undergrowth::cli::add_simulate_command(app);
  undergrowth::cli::add_demo_command(app);
  undergrowth::cli::add_drive_command(app);
  undergrowth::cli::add_bench_command(app);
  undergrowth::cli::add_config_command(app);
  undergrowth::cli::add_score_stereo_command(app);
  undergrowth::cli::add_evaluate_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::bad_alloc&) {
    // validate() bounds every size a config can ask for; what is left is the data itself or the
    // bounds taken together on a small machine.
    fmt::print(stderr,
               "undergrowth: error: out of memory: the run needs more memory than is available; "
               "what grows it: grid.cols x grid.rows (cells), grid.horizon_frames, "
               "builder.max_tracked_points, the points per frame, and the ground-truth raster or "
               "the driven area (the maps are drawn at that size)\n");
    return EXIT_FAILURE;
  } catch (const std::exception& e) {
    fmt::print(stderr, "undergrowth: error: {}\n", e.what());
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}
