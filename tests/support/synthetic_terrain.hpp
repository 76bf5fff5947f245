// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The synthetic field of the tests is the one `undergrowth bench` uses (one copy, in
/// apps/bench_support; target undergrowth_bench_scenes), under the tests' namespace.

#include "bench_support/synthetic_terrain.hpp"

namespace undergrowth::testing {
using bench::flat_ground;
using bench::SyntheticTerrain;
using bench::SyntheticTerrainParams;
}  // namespace undergrowth::testing
