// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The slow oracle of the tests is the one `undergrowth bench` times (one copy, in
/// apps/bench_support; target undergrowth_bench_scenes), under the tests' namespace.

#include "bench_support/reference_sampler.hpp"

namespace undergrowth::testing {
using bench::ReferenceSampler;
}  // namespace undergrowth::testing
