// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: apps::read_image as the stereo front end calls it (grey, PNG/PNM/TIFF) and
// as rasters do (unchanged, TIFF only); docs/fuzzing.md.
#include <cstddef>
#include <cstdint>

#include "dataset/image_file.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace undergrowth;
  const auto path = fuzz::input_file("left.png", data, size);
  const unsigned format = apps::image_format_of(data, size);
  for (const int flags : {cv::IMREAD_GRAYSCALE, cv::IMREAD_UNCHANGED}) {
    try {
      const cv::Mat image = apps::read_image(path, flags, apps::kAnyImage);
      if (image.empty()) fuzz::fail("an empty image was returned");
      if (format == 0U) fuzz::fail("an image of none of the allowed formats was decoded");
      if (flags == cv::IMREAD_GRAYSCALE && image.channels() != 1) {
        fuzz::fail("a grey read returned several channels");
      }
    } catch (...) {
      fuzz::check_current_exception(path.string() + ": ");
    }
  }
  return 0;
}
