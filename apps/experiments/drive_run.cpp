// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/drive_run.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "experiments/online_median_map.hpp"
#include "sim/quarter_car.hpp"
#include "sim/wheel_contact.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/detail/random.hpp"
#include "undergrowth/detail/workers.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace undergrowth::experiments {
namespace {

/// The true ground as a height field (the oracle run). Non-owning: the field must outlive it.
struct TrueGround {
  const sim::Field* field = nullptr;
};

}  // namespace
}  // namespace undergrowth::experiments

template <>
struct undergrowth::traits::HeightField<undergrowth::experiments::TrueGround> {
  static double height(const undergrowth::experiments::TrueGround& g,
                       const undergrowth::Position2& p) {
    return g.field->ground_height(p.x(), p.y());
  }
};

namespace undergrowth::experiments {
namespace {

/// The route as the limiter's planned path: poses every `spacing` metres.
std::vector<PathPose> plan_poses(const sim::Path& route, double spacing) {
  std::vector<PathPose> plan;
  for (const Eigen::Vector3d& q : route.sample_distance(spacing)) {
    PathPose p;
    p.position = q.head<2>();
    p.yaw = q.z();
    plan.push_back(p);
  }
  return plan;
}

/// Seed of one stream of a run from two keys: the SplitMix64 finaliser of
/// a * golden + b + 0x632BE59BD9B4E019 (detail::mix64 adds the golden ratio itself).
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;
  return undergrowth::detail::mix64(a * kGolden + b + (0x632BE59BD9B4E019ULL - kGolden));
}

}  // namespace

GridGeometry route_grid(const sim::Path& route, double margin, double resolution) {
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector3d& q : route.sample_distance(0.25)) box.extend(q.head<2>());
  GridGeometry g;
  g.resolution = resolution;
  const double x0 = std::floor((box.min().x() - margin) / resolution);
  const double y0 = std::floor((box.min().y() - margin) / resolution);
  const double x1 = std::ceil((box.max().x() + margin) / resolution);
  const double y1 = std::ceil((box.max().y() + margin) / resolution);
  g.origin = Position2(x0 * resolution, y0 * resolution);
  g.cols = static_cast<int>(x1 - x0);
  g.rows = static_cast<int>(y1 - y0);
  return g;
}

GridGeometry median_map_geometry(const sim::Path& route) {
  return route_grid(route, 4.0, 0.1);
}

DriveRun simulate_drive(const sim::Field& field,
                        const sim::Path& route,
                        SpeedControl control,
                        const DriveParams& params,
                        std::uint64_t seed,
                        const std::function<void(double)>& progress) {
  params.validate();
  const double length = route.length();
  if (!(length > 0.0)) throw std::invalid_argument("simulate_drive: the route has zero length");
  using Clock = std::chrono::steady_clock;

  const VehicleGeometry& vehicle = field.vehicle();
  const std::vector<Position2>& wheels = vehicle.wheels;
  Position2 ins = Position2::Zero();
  for (const Position2& w : wheels) ins += w;
  ins /= static_cast<double>(wheels.size());
  if (params.ins) ins = *params.ins;
  sim::VehicleVerticalDynamics dynamics(wheels, ins, params.suspension);

  const CurvatureSpeedLimiter limiter(params.limiter_params(), vehicle);
  const std::vector<PathPose> plan = plan_poses(route, params.plan_spacing);

  // The run's map.
  const bool sensing = control == SpeedControl::kProposed || control == SpeedControl::kMedian;
  std::optional<OnlineGroundEstimator<>> estimator;
  std::optional<OnlineMedianMap> median;
  if (control == SpeedControl::kProposed) {
    EstimatorParams ep = params.estimator;
    ep.grid.threads = 1;
    ep.grid.seed = mix_seed(seed, 17);
    estimator.emplace(vehicle, ep);
  } else if (control == SpeedControl::kMedian) {
    median.emplace(median_map_geometry(route), params.median_fill_radius);
  }
  const TrueGround truth{&field};
  const double frame_rate = field.params().camera.frame_rate;

  const auto wheel_heights = [&](double s, std::vector<double>& out) {
    const Eigen::Vector3d q = route.pose_at(s);
    const double c = std::cos(q.z());
    const double sn = std::sin(q.z());
    out.resize(wheels.size());
    for (std::size_t i = 0; i < wheels.size(); ++i) {
      const Position2& w = wheels[i];
      out[i] = sim::wheel_road_height(field, q.x() + c * w.x() - sn * w.y(),
                                      q.y() + sn * w.x() + c * w.y(), q.z(), params.wheel_radius);
    }
  };

  DriveRun run;
  run.control = control;
  run.route_length = length;
  const double v0 = params.start_speed.value_or(params.planner_speed);
  double s = 0.0;
  double v = v0;
  double command = params.planner_speed;
  // The vehicle arrives at the start at v0 with its suspension in steady motion: the quarter-cars
  // start at rest and are driven for pre_roll seconds (unlogged) over a ramp that continues each
  // wheel's road height at the start backwards with its slope over the route's first 0.25 m
  // (exactly the steady state on a plane).
  std::vector<double> heights;
  std::vector<double> ahead_heights;
  wheel_heights(0.0, heights);
  const double delta = std::min(0.25, length);
  wheel_heights(delta, ahead_heights);
  std::vector<double> rate(heights.size());  // d(road height)/dt at v0 [m/s]
  for (std::size_t i = 0; i < heights.size(); ++i) {
    rate[i] = (ahead_heights[i] - heights[i]) / delta * v0;
  }
  const auto pre_steps = static_cast<long>(std::ceil(params.pre_roll / params.dt));
  std::vector<double> ramp(heights.size());
  const auto ramp_at = [&](long k) {  // k steps before the start
    for (std::size_t i = 0; i < heights.size(); ++i) {
      ramp[i] = heights[i] - rate[i] * params.dt * static_cast<double>(k);
    }
    return ramp;
  };
  dynamics.reset(ramp_at(pre_steps));
  for (long k = pre_steps - 1; k >= 0; --k) dynamics.step(ramp_at(k), params.dt);
  run.samples.reserve(static_cast<std::size_t>(2.0 * length / params.planner_speed / params.dt));
  run.samples.push_back(
      {0.0, 0.0, v, command,
       sim::body_vertical_acceleration(wheels, dynamics.corner_accelerations(), ins)});

  const double max_time = params.max_time_factor * (length / params.planner_speed + 1.0);
  std::size_t plan_segment = 0;
  long step = 0;
  long next_frame = 0;  // frame k is taken at the first step with time >= k / frame_rate
  long next_control = 0;
  double last_progress = 0.0;
  while (s < length) {
    const double t = static_cast<double>(step) * params.dt;
    if (t > max_time) {
      throw std::runtime_error(std::string("drive: the ") + to_string(control) +
                               " run did not reach the end of the route within " +
                               std::to_string(max_time) +
                               " s (stalled at s = " + std::to_string(s) + " m)");
    }
    const Eigen::Vector3d q = route.pose_at(s);
    if (sensing && t + 1e-9 >= static_cast<double>(next_frame) / frame_rate) {
      const Clock::time_point t0 = Clock::now();
      const Eigen::Isometry3d T_world_base = field.settle_vehicle(q.x(), q.y(), q.z());
      const Eigen::Isometry3d T_world_sensor = T_world_base * field.T_base_sensor();
      const std::vector<Eigen::Vector3f> points =
          field.sense(T_world_sensor, mix_seed(mix_seed(seed, static_cast<std::uint64_t>(control)),
                                               static_cast<std::uint64_t>(next_frame)));
      if (estimator) {
        estimator->update(points, T_world_sensor, T_world_base, t);
      } else {
        median->insert(transformed(points, T_world_sensor));
      }
      ++run.frames;
      run.points += points.size();
      ++next_frame;
      run.mapping_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    }
    if (t + 1e-9 >= static_cast<double>(next_control) / params.control_rate) {
      if (control != SpeedControl::kConstant) {
        const PathAhead ahead = path_ahead(plan, q.head<2>(), params.look_ahead, plan_segment);
        plan_segment = ahead.segment;
        if (control == SpeedControl::kProposed) {
          const Grid<float> height = estimator->height();
          command = params.limiter.use_uncertainty
                        ? limiter
                              .limit(ahead.poses, height, estimator->height_std(),
                                     params.planner_speed, v)
                              .command
                        : limiter.limit(ahead.poses, height, params.planner_speed, v).command;
        } else if (control == SpeedControl::kMedian) {
          command = limiter.limit(ahead.poses, *median, params.planner_speed, v).command;
        } else {
          command = limiter.limit(ahead.poses, truth, params.planner_speed, v).command;
        }
      }
      run.controls.push_back({t, s, v, command});
      ++next_control;
    }

    // Longitudinal: towards the command within the vehicle's limits.
    const double dv = std::clamp(command - v, -params.vehicle_decel * params.dt,
                                 params.vehicle_accel * params.dt);
    const double v_next = std::max(0.0, v + dv);
    const double s_next = s + 0.5 * (v + v_next) * params.dt;
    ++step;
    const double t_next = static_cast<double>(step) * params.dt;
    wheel_heights(std::min(s_next, length), heights);
    const double a = dynamics.step(heights, params.dt);
    if (s_next >= length) {
      const double covered = s_next - s;
      const double f = covered > 0.0 ? (length - s) / covered : 1.0;
      run.completion_time = t + f * params.dt;
    }
    s = s_next;
    v = v_next;
    run.samples.push_back({t_next, std::min(s, length), v, command, a});
    if (progress && s - last_progress >= 1.0) {
      last_progress = s;
      progress(std::min(s, length));
    }
  }
  if (progress) progress(length);
  return run;
}

std::vector<DriveRun> run_drive_experiment(const sim::Field& field,
                                           const sim::Path& route,
                                           const std::vector<SpeedControl>& controls,
                                           const DriveParams& params,
                                           std::uint64_t seed,
                                           int threads,
                                           const std::function<void(double, double)>& progress) {
  params.validate();
  if (threads < 1) throw std::invalid_argument("run_drive_experiment: threads must be >= 1");
  std::vector<DriveRun> runs(controls.size());
  std::vector<double> covered(controls.size(), 0.0);
  std::mutex mutex;
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  const double total = route.length() * static_cast<double>(controls.size());
  // Runs without sensing first: they take about a second, so progress moves at once.
  std::vector<std::size_t> order(controls.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto cost = [](SpeedControl c) {
      return c == SpeedControl::kProposed || c == SpeedControl::kMedian ? 1 : 0;
    };
    return cost(controls[a]) < cost(controls[b]);
  });
  // Each participant takes the next run in `order` when it is free (the runs differ in cost by
  // an order of magnitude, so fixed shares would leave a thread idle).
  const auto n = std::min<std::size_t>(static_cast<std::size_t>(threads), controls.size());
  undergrowth::detail::Workers workers(static_cast<int>(n));
  workers.run([&](int) {
    for (std::size_t j = next++; j < controls.size(); j = next++) {
      const std::size_t i = order[j];
      try {
        runs[i] = simulate_drive(field, route, controls[i], params, seed, [&, i](double d) {
          const std::lock_guard<std::mutex> lock(mutex);
          covered[i] = d;
          if (progress) {
            double sum = 0.0;
            for (const double c : covered) sum += c;
            progress(sum, total);
          }
        });
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        next = controls.size();
      }
    }
  });
  if (failure) std::rethrow_exception(failure);
  return runs;
}

}  // namespace undergrowth::experiments
