// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth config [--config FILE] [--markdown]`: prints the estimator and stereo front-end
// parameters (the defaults, or FILE's after validation) as YAML that --config reads back, or the
// parameter reference docs/config.md.

#include <memory>
#include <string>

#include <fmt/core.h>

#include "commands.hpp"
#include "config.hpp"

namespace undergrowth::cli {

void add_config_command(CLI::App& app) {
  struct Options {
    std::string file;
    bool markdown = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "config", "Print the estimator parameters as YAML (defaults, or a --config file validated)");
  cmd->add_option("--config", o->file, "Parameter file to validate and print in full")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--markdown", o->markdown,
                "Print the parameter reference (docs/config.md: every key, range and default)");
  cmd->callback([o]() {
    if (o->markdown) {
      fmt::print("{}", config_reference_markdown());
      return;
    }
    const RunConfig config = o->file.empty() ? RunConfig{} : read_run_config(o->file);
    fmt::print("{}", run_config_yaml(config));
  });
}

}  // namespace undergrowth::cli
