// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: apps::read_raster_tif (ground-truth rasters); docs/fuzzing.md.
#include "dataset/raster.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace undergrowth;
  const auto path = fuzz::input_file("ground_truth.tif", data, size);
  try {
    const Grid<float> grid = apps::read_raster_tif(path, Eigen::Vector2d(1.0, -2.0), 0.5);
    const GridGeometry& g = grid.geometry;
    try {
      g.validate();
    } catch (const std::exception& e) {
      fuzz::fail(std::string("an accepted raster's geometry fails validate(): ") + e.what());
    }
    if (g.resolution != 0.5 || g.origin != Eigen::Vector2d(1.0, -2.0)) {
      fuzz::fail("the raster's geometry is not the one given");
    }
    if (grid.data.size() != g.size()) {
      fuzz::fail("the raster's cells do not match its size");
    }
  } catch (...) {
    fuzz::check_current_exception(path.string() + ": ");
  }
  return 0;
}
