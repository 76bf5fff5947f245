// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer harness: apps::read_tum_poses (poses.txt); docs/fuzzing.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dataset/dataset.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace undergrowth;
  const auto path = fuzz::input_file("poses.txt", data, size);
  try {
    const std::vector<apps::TimedPose> poses = apps::read_tum_poses(path);
    // Eight numbers per line, each at least one character and a separator: 16 bytes a pose.
    if (poses.size() * 16 > size + 1) fuzz::fail("more poses than the bytes can hold");
    for (const apps::TimedPose& p : poses) {
      if (!std::isfinite(p.timestamp) || !p.T_world_base.matrix().allFinite()) {
        fuzz::fail("a non-finite pose was returned");
      }
      const Eigen::Matrix3d R = p.T_world_base.linear();
      if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9)) {
        fuzz::fail("a pose whose rotation is not orthonormal was returned");
      }
    }
  } catch (...) {
    fuzz::check_current_exception(path.string() + ":");
  }
  return 0;
}
