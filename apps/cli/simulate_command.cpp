// SPDX-License-Identifier: BSD-3-Clause
// Placeholder: `undergrowth simulate` is registered here by the area that builds it.

#include "commands.hpp"

namespace undergrowth::cli {

void add_simulate_command(CLI::App& /*app*/) {}

}  // namespace undergrowth::cli
