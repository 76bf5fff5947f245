// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: cli::read_run_config (--config); docs/fuzzing.md.
#include "config.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "adapters/stereo_points.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace undergrowth;
  const auto path = fuzz::input_file("config.yaml", data, size);
  try {
    const cli::RunConfig config = cli::read_run_config(path);
    try {
      config.estimator.validate();
      apps::StereoParams stereo;
      config.stereo.apply(stereo);
      stereo.validate();
      config.stereo.below_ground.validate();
    } catch (const std::exception& e) {
      fuzz::fail(std::string("an accepted config fails validate(): ") + e.what());
    }
  } catch (...) {
    fuzz::check_current_exception(path.string() + ":");
  }
  return 0;
}
