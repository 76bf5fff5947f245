// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: io::read_las (and io::read_points on a .las file); docs/fuzzing.md.
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "point_harness.hpp"

namespace {

// read_las plus its own contracts: a finite origin, and every point within 1e7 m of it.
undergrowth::io::PointCloudData read_and_check(const std::filesystem::path& file) {
  undergrowth::io::PointCloudData cloud = undergrowth::io::read_las(file);
  if (!cloud.origin.allFinite()) undergrowth::fuzz::fail("a non-finite origin was returned");
  for (const auto& p : cloud.points) {
    if (!(p.cwiseAbs().maxCoeff() <= 1e7F)) {
      undergrowth::fuzz::fail("a point more than 1e7 m from the origin was returned");
    }
  }
  return cloud;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Every point needs a whole record: 20 bytes at least (format 0).
  return undergrowth::fuzz::fuzz_point_reader(read_and_check, "las", 20, data, size);
}
