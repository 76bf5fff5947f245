// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth config [--config FILE]`: prints the estimator and stereo front-end parameters (the
// defaults, or FILE's after validation) as YAML that --config reads back.

#include <memory>
#include <string>

#include <fmt/core.h>

#include "commands.hpp"
#include "config.hpp"

namespace undergrowth::cli {

void add_config_command(CLI::App& app) {
  auto file = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "config", "Print the estimator parameters as YAML (defaults, or a --config file validated)");
  cmd->add_option("--config", *file, "Parameter file to validate and print in full")
      ->check(CLI::ExistingFile);
  cmd->callback([file]() {
    const RunConfig config = file->empty() ? RunConfig{} : read_run_config(*file);
    fmt::print("{}", run_config_yaml(config));
  });
}

}  // namespace undergrowth::cli
