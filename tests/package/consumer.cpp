// SPDX-License-Identifier: BSD-3-Clause
// An outside project: its own point type, adapted through the traits, passed to the baselines;
// the README's estimator snippet, compiled as written and run on a frame of flat ground; the
// estimator fed an interleaved (PointCloud2-like) buffer through StridedPointView; the speed
// limiter on a flat map. Exits 0 only when every result is the expected one. The estimator's
// update() for std::vector<Eigen::Vector3d> and StridedPointView is declared extern in the
// headers: this links only if the installed library carries those instantiations.

#include <cmath>
#include <cstdio>
#include <vector>

#include <undergrowth/baselines.hpp>
#include <undergrowth/curvature_speed_limiter.hpp>
#include <undergrowth/online_estimator.hpp>
#include <undergrowth/traits/strided.hpp>
#include <undergrowth/vehicle.hpp>
#include <undergrowth/version.hpp>
#include <undergrowth/wheel_paths.hpp>

#include "readme_snippet_includes.inc"  // the README snippet's own #include lines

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

namespace {

bool baselines_ok() {
  undergrowth::GridGeometry g;
  g.resolution = 1.0;
  g.cols = 2;
  g.rows = 1;
  undergrowth::BaselineAccumulator acc(g);
  const RadarScan scan{{0.5F, 0.5F, 1.0F, 0.F}, {0.5F, 0.5F, 3.0F, 0.F}, {1.5F, 0.5F, 2.0F, 0.F}};
  if (acc.insert(scan) != 3) return false;
  const undergrowth::BaselineMaps maps = acc.maps();
  return std::abs(maps.mean(0, 0) - 2.0F) < 1e-6F && maps.minimum(0, 0) == 1.0F &&
         maps.median(0, 1) == 2.0F;
}

/// The README's snippet, verbatim, on one frame; returns the estimated cells and their mean.
int readme_estimator(const std::vector<Eigen::Vector3d>& points_sensor,
                     const undergrowth::Pose3& T_world_sensor,
                     const undergrowth::Pose3& T_world_base,
                     double t,
                     double& mean_height) {
#include "readme_snippet_body.inc"
  int n = 0;
  double sum = 0.0;
  for (const float v : ground.data) {
    if (std::isfinite(v)) {
      ++n;
      sum += v;
    }
  }
  (void)sigma;
  mean_height = n > 0 ? sum / n : std::nan("");
  return n;
}

bool estimator_ok() {
  // Flat bare ground at z = 0 seen from a sensor 1 m above the base: a 4 x 4 m patch ahead.
  undergrowth::Pose3 T_world_base = undergrowth::Pose3::Identity();
  undergrowth::Pose3 T_world_sensor = undergrowth::Pose3::Identity();
  T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.0);
  std::vector<Eigen::Vector3d> points_sensor;
  for (int i = 0; i < 80; ++i) {
    for (int j = 0; j < 80; ++j) points_sensor.emplace_back(1.0 + 0.05 * i, -2.0 + 0.05 * j, -1.0);
  }
  double mean = 0.0;
  const int cells = readme_estimator(points_sensor, T_world_sensor, T_world_base, 0.0, mean);
  std::printf("estimator: %d cells, mean height %.3f m\n", cells, mean);
  return cells > 1000 && std::abs(mean) < 0.05;
}

/// Flat ground at z = 0.2 m from a sensor 1 m above the base: records of x, y, z, intensity
/// (float32, 16 bytes), as a ROS PointCloud2 carries them.
bool strided_ok() {
  std::vector<float> records;
  for (int i = 0; i < 80; ++i) {
    for (int j = 0; j < 80; ++j) {
      const float xyzi[4] = {1.0F + 0.05F * static_cast<float>(i),
                             -2.0F + 0.05F * static_cast<float>(j), -0.8F, 7.0F};
      records.insert(records.end(), xyzi, xyzi + 4);
    }
  }
  const undergrowth::StridedPointView view =
      undergrowth::make_strided_view(records.data(), records.size() / 4, 16, 0, 4, 8);
  undergrowth::Pose3 T_world_sensor = undergrowth::Pose3::Identity();
  T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.0);
  undergrowth::OnlineGroundEstimator<> estimator(undergrowth::example_vehicle(), {});
  undergrowth::UpdateResult r;
  for (int k = 0; k < 3; ++k) {
    r = estimator.update(view, T_world_sensor, undergrowth::Pose3::Identity(), 0.1 * k);
  }
  const undergrowth::Grid<float> ground = estimator.height();
  int n = 0;
  double sum = 0.0;
  for (const float v : ground.data) {
    if (std::isfinite(v)) {
      ++n;
      sum += v;
    }
  }
  const double mean = n > 0 ? sum / n : std::nan("");
  std::printf("strided: %zu of %zu points used, %d cells, mean height %.3f m\n", r.stats.used,
              r.stats.points, n, mean);
  return r.stats.used == records.size() / 4 && n > 1000 && std::abs(mean - 0.2) < 0.05;
}

bool limiter_ok() {
  undergrowth::GridGeometry g;
  g.origin = undergrowth::Position2(-5.0, -5.0);
  g.resolution = 0.1;
  g.cols = 200;
  g.rows = 100;
  const undergrowth::Grid<float> flat(g, 0.0F);
  std::vector<undergrowth::PathPose> path;
  for (int i = 0; i <= 100; ++i) path.push_back({undergrowth::Position2(0.1 * i, 0.0), 0.0});
  const undergrowth::CurvatureSpeedLimiter limiter(undergrowth::SpeedLimiterParams{},
                                                   undergrowth::example_vehicle());
  const undergrowth::SpeedLimitResult r = limiter.limit(path, flat, 2.0);
  std::printf("limiter: command %.3f m/s on flat ground (planner 2.0)\n", r.command);
  return std::abs(r.command - 2.0) < 1e-9;  // flat ground never limits
}

}  // namespace

int main() {
  const bool ok = baselines_ok() && estimator_ok() && strided_ok() && limiter_ok();
  std::printf("undergrowth %s consumer: %s\n", UNDERGROWTH_VERSION_STRING, ok ? "ok" : "WRONG");
  return ok ? 0 : 1;
}
