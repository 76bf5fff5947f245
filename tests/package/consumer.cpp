// SPDX-License-Identifier: BSD-3-Clause
// An outside project: its own point type, adapted through the traits, passed to a library
// function. Exits 0 only when the library computed the expected result.

#include <cmath>
#include <cstdio>
#include <vector>

#include <undergrowth/baselines.hpp>
#include <undergrowth/version.hpp>

struct RadarReturn {  // the consumer's own type: packed floats plus an intensity
  float x, y, z, intensity;
};
using RadarScan = std::vector<RadarReturn>;

template <>
struct undergrowth::traits::PointSource<RadarScan> {
  static std::size_t size(const RadarScan& s) { return s.size(); }
  static Eigen::Vector3d point(const RadarScan& s, std::size_t i) {
    return Eigen::Vector3f(s[i].x, s[i].y, s[i].z).cast<double>();
  }
};

int main() {
  undergrowth::GridGeometry g;
  g.resolution = 1.0;
  g.cols = 2;
  g.rows = 1;
  undergrowth::BaselineAccumulator acc(g);
  const RadarScan scan{{0.5F, 0.5F, 1.0F, 0.F}, {0.5F, 0.5F, 3.0F, 0.F}, {1.5F, 0.5F, 2.0F, 0.F}};
  if (acc.insert(scan) != 3) return 1;
  const undergrowth::BaselineMaps maps = acc.maps();
  const bool ok = std::abs(maps.mean(0, 0) - 2.0F) < 1e-6F && maps.minimum(0, 0) == 1.0F &&
                  maps.median(0, 1) == 2.0F;
  std::printf("undergrowth %s consumer: %s\n", UNDERGROWTH_VERSION_STRING, ok ? "ok" : "WRONG");
  return ok ? 0 : 1;
}
