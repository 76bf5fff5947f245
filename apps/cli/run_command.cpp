// SPDX-License-Identifier: BSD-3-Clause
// Placeholder: `undergrowth run` is registered here by the area that builds it.

#include "commands.hpp"

namespace undergrowth::cli {

void add_run_command(CLI::App& /*app*/) {}

}  // namespace undergrowth::cli
