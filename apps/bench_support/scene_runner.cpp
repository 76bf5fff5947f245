// SPDX-License-Identifier: BSD-3-Clause
#include "bench_support/scene_runner.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::bench {
namespace {

using Clock = std::chrono::steady_clock;
using Points = std::vector<Eigen::Vector3d>;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Points [2, 9] m ahead of the vehicle at x = xv, |y| <= half_width [m].
Points stereo_frame(const SyntheticTerrain& terrain,
                    double xv,
                    double half_width,
                    std::size_t n,
                    std::mt19937_64& rng) {
  Points pts(n);
  constexpr double kNear = 2.0;
  constexpr double kFar = 9.0;
  for (Eigen::Vector3d& p : pts) {
    const double d = kNear * std::pow(kFar / kNear, SyntheticTerrain::uniform(rng));
    const double x = xv + d;
    const double y = -half_width + 2.0 * half_width * SyntheticTerrain::uniform(rng);
    p = Eigen::Vector3d(x, y, terrain.ground(x, y) + terrain.draw_offset(rng));
  }
  return pts;
}

/// Points uniformly over the square of half side `half` around `c`.
Points uniform_frame(const SyntheticTerrain& terrain,
                     const Position2& c,
                     double half,
                     std::size_t n,
                     std::mt19937_64& rng) {
  Points pts(n);
  for (Eigen::Vector3d& p : pts) {
    const double x = c.x() - half + 2.0 * half * SyntheticTerrain::uniform(rng);
    const double y = c.y() - half + 2.0 * half * SyntheticTerrain::uniform(rng);
    p = Eigen::Vector3d(x, y, terrain.ground(x, y) + terrain.draw_offset(rng));
  }
  return pts;
}

/// The base (rear axle) at x = xv heading +x, on the least-squares plane through the ground
/// under the vehicle's wheels (they form a rectangle).
Pose3 base_on_ground(const SyntheticTerrain& terrain, const VehicleGeometry& vehicle, double xv) {
  const double n = static_cast<double>(vehicle.wheels.size());
  double x_mean = 0.0, y_mean = 0.0, z_mean = 0.0, sxz = 0.0, syz = 0.0, sxx = 0.0, syy = 0.0;
  for (const Eigen::Vector2d& w : vehicle.wheels) {
    x_mean += w.x() / n;
    y_mean += w.y() / n;
  }
  for (const Eigen::Vector2d& w : vehicle.wheels) {
    const double z = terrain.ground(xv + w.x(), w.y());
    z_mean += z / n;
    sxz += (w.x() - x_mean) * z;
    syz += (w.y() - y_mean) * z;
    sxx += (w.x() - x_mean) * (w.x() - x_mean);
    syy += (w.y() - y_mean) * (w.y() - y_mean);
  }
  const double gx = sxz / sxx;
  const double gy = syz / syy;
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(),
                                                  Eigen::Vector3d(-gx, -gy, 1.0).normalized())
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(xv, 0.0, z_mean - gx * x_mean - gy * y_mean);
  return T;
}

/// (mean error, RMSE) [m] over the cells with observations and an estimate.
std::pair<double, double> errors(const SyntheticTerrain& terrain,
                                 const Grid<float>& h,
                                 const Grid<float>& count) {
  double se = 0.0;
  double sum = 0.0;
  std::size_t n = 0;
  for (int r = 0; r < h.rows(); ++r) {
    for (int c = 0; c < h.cols(); ++c) {
      if (!(count(r, c) > 0.0F) || !std::isfinite(h(r, c))) continue;
      const Position2 p = h.geometry.cell_center({c, r});
      const double e = static_cast<double>(h(r, c)) - terrain.ground(p.x(), p.y());
      se += e * e;
      sum += e;
      ++n;
    }
  }
  if (n == 0) return {std::nan(""), std::nan("")};
  return {sum / static_cast<double>(n), std::sqrt(se / static_cast<double>(n))};
}

}  // namespace

RunResult SceneRunner::run(const Scene& scene,
                           GroundGridParams gp,
                           int updates,
                           std::uint64_t seed) const {
  gp.cols = scene.cells;
  gp.rows = scene.cells;
  gp.resolution = scene.resolution;
  EstimatorParams ep;
  ep.model = model_.params();
  ep.grid = gp;
  ep.learn_model = scene.learn_model && scene.drive;
  // Driving: the window centred 4 m ahead of the base, recentred on every update; static: the
  // base stands at the window's centre.
  ep.window_ahead = scene.drive ? 4.0 : 0.0;
  ep.recenter_distance = 0.0;
  ep.warm_start_weight = std::numeric_limits<double>::infinity();
  OnlineGroundEstimator<> estimator(example_vehicle(), ep, model_);

  std::mt19937_64 rng(seed);
  RunResult out;
  const double half = 0.5 * scene.cells * scene.resolution;
  for (int u = 0; u < updates; ++u) {
    const double xv = scene.drive ? scene.speed * u / scene.rate_hz : 0.0;
    const double half_width = scene.footprint_width > 0.0 ? 0.5 * scene.footprint_width : half;
    const Points pts =
        scene.drive ? stereo_frame(terrain_, xv, half_width, scene.points, rng)
                    : uniform_frame(terrain_, Position2(half, half), half, scene.points, rng);
    Pose3 T_world_base = Pose3::Identity();
    if (ep.learn_model) {
      T_world_base = base_on_ground(terrain_, estimator.builder().vehicle(), xv);
    } else {
      T_world_base.translation() =
          scene.drive ? Eigen::Vector3d(xv, 0.0, 0.0) : Eigen::Vector3d(half, half, 0.0);
    }
    const UpdateResult r = estimator.update_world(pts, T_world_base, u / scene.rate_hz);
    const Clock::time_point t_out = Clock::now();
    const Grid<float> h = estimator.height();
    const Grid<float> sd = estimator.height_std();
    const double output_ms = ms_since(t_out);
    (void)sd;
    if (ep.learn_model) {
      out.model.push_back(r.model_construction_ms);
      out.cpu_model.push_back(r.model_construction_cpu_ms);
    }
    out.hist.push_back(r.histogram_ms);
    out.init.push_back(r.initialisation_ms);
    out.resample.push_back(r.resampling_ms);
    out.other.push_back(r.other_ms + output_ms);
    out.total.push_back(r.total_ms + output_ms);
    out.cpu_hist.push_back(r.histogram_cpu_ms);
    out.cpu_init.push_back(r.initialisation_cpu_ms);
    out.cpu_resample.push_back(r.resampling_cpu_ms);
    out.cpu_total.push_back(r.total_cpu_ms);
    const std::pair<double, double> err = errors(terrain_, h, estimator.observation_count());
    out.me.push_back(err.first);
    out.rmse.push_back(err.second);
    if (u + 1 == updates) out.height = h;
  }
  out.sweeps_per_update =
      static_cast<double>(estimator.grid().sweeps()) / static_cast<double>(updates);
  out.bytes_per_cell = static_cast<double>(estimator.grid().memory_bytes()) /
                       static_cast<double>(estimator.grid().window().size());
  return out;
}

}  // namespace undergrowth::bench
