// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: io::read_xyz (and io::read_points on a .xyz file); docs/fuzzing.md.
#include <cstddef>
#include <cstdint>

#include "point_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return undergrowth::fuzz::fuzz_point_reader(undergrowth::io::read_xyz, "xyz", 5, data, size);
}
