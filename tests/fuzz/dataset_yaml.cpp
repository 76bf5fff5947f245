// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: apps::Dataset::open on a folder whose dataset.yaml is the input, beside one
// valid point frame and its pose (so a valid yaml opens); docs/fuzzing.md.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "dataset/dataset.hpp"
#include "fuzz_support.hpp"

namespace {
const std::filesystem::path& dataset_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = undergrowth::fuzz::temp_dir() / "dataset";
    std::filesystem::create_directories(d / "clouds");
    const std::string cloud = "0 0 0\n1 0 0\n0 1 0\n";
    const std::string poses = "0 0 0 0 0 0 0 1\n";
    undergrowth::fuzz::write_bytes(d / "clouds" / "000000.xyz",
                                   reinterpret_cast<const std::uint8_t*>(cloud.data()),
                                   cloud.size());
    undergrowth::fuzz::write_bytes(
        d / "poses.txt", reinterpret_cast<const std::uint8_t*>(poses.data()), poses.size());
    return d;
  }();
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace undergrowth;
  const std::filesystem::path& dir = dataset_dir();
  fuzz::write_bytes(dir / "dataset.yaml", data, size);
  try {
    const apps::Dataset dataset = apps::Dataset::open(dir);
    try {
      apps::validate(dataset.description());
    } catch (const std::exception& e) {
      fuzz::fail(std::string("an opened dataset fails validate(): ") + e.what());
    }
    if (dataset.num_frames() != 1) fuzz::fail("the fixed folder has one frame");
  } catch (...) {
    fuzz::check_current_exception(dir.string());
  }
  return 0;
}
