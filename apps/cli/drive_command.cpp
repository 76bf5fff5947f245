// SPDX-License-Identifier: BSD-3-Clause
// Placeholder: `undergrowth drive` is registered here by the area that builds it.

#include "commands.hpp"

namespace undergrowth::cli {

void add_drive_command(CLI::App& /*app*/) {}

}  // namespace undergrowth::cli
