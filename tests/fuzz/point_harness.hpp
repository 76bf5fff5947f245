// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The body of the point-file harnesses: write the input as fuzz.<ext>, read it, check the
/// contracts of undergrowth/io/point_file.hpp.

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "undergrowth/io/point_file.hpp"

namespace undergrowth::fuzz {

/// `read` is one of the io::read_* functions; every point (kept or dropped) needs at least
/// `min_bytes_per_point` bytes of the file (5 for text: "0 0 0"; 12 for float32 x y z).
template <typename Reader>
int fuzz_point_reader(Reader read,
                      const std::string& extension,
                      std::size_t min_bytes_per_point,
                      const std::uint8_t* data,
                      std::size_t size) {
  const auto path = input_file("fuzz." + extension, data, size);
  for (const bool by_extension : {false, true}) {
    try {
      const io::PointCloudData cloud = by_extension ? io::read_points(path) : read(path);
      const std::size_t count = cloud.points.size() + cloud.dropped_non_finite;
      if (count * min_bytes_per_point > size) {
        fail(std::to_string(count) + " points from " + std::to_string(size) + " bytes");
      }
      for (const auto& p : cloud.points) {
        if (!p.allFinite()) fail("a non-finite point was returned");
      }
    } catch (...) {
      check_current_exception(path.string() + ": ");
    }
  }
  return 0;
}

}  // namespace undergrowth::fuzz
