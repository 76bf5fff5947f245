// SPDX-License-Identifier: BSD-3-Clause
// The headers alone: UNDERGROWTH_HEADER_ONLY defined and the library not linked (only Eigen and
// the thread library), so the estimator's default instantiations must come from the headers.
// Links only if they do; exits 0 when one frame of flat ground gives a map.

#include <cmath>
#include <cstdio>
#include <vector>

#include <undergrowth/online_estimator.hpp>
#include <undergrowth/traits/eigen.hpp>

int main() {
  undergrowth::OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), {});
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) points.emplace_back(1.0 + 0.1 * i, -2.0 + 0.1 * j, 0.0);
  }
  estimator.update_world(points, undergrowth::Pose3::Identity(), 0.0);
  int cells = 0;
  for (const float v : estimator.height().data) cells += std::isfinite(v) ? 1 : 0;
  std::printf("header-only estimator: %d cells\n", cells);
  return cells > 1000 ? 0 : 1;
}
