// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// One run of the closed-loop speed-control experiment (paper 4.2 / 5.2, Figure 6), and the four
/// runs side by side.
///
/// One run drives the simulated vehicle along a fixed route (perfect path following: the base
/// origin is on the route at arc length s, heading along it). Per dynamics step dt:
///   - the longitudinal speed moves towards the commanded speed within the vehicle's own
///     acceleration / braking limits, and s advances by the trapezoidal rule;
///   - each corner's quarter-car (sim/quarter_car.hpp) is driven by the true ground under its
///     wheel: the envelope of a rigid wheel of radius wheel_radius rolling over Field's exact
///     terrain (sim/wheel_contact.hpp), so a wheel spans a rut narrower than itself instead of
///     dropping into it;
///   - the body's vertical acceleration at the INS (gravity removed, what an INS reads minus g)
///     is logged.
/// At the camera rate a stereo frame is simulated from where the vehicle actually is (pose from
/// Field::settle_vehicle) and fed to the run's map; at the control rate the speed limiter
/// (CurvatureSpeedLimiter, paper 3.3, Eq. 6) reads the run's map along the route ahead and its
/// command is held until the next control step.
///
/// The four runs (SpeedControl): constant planner speed; control on the proposed map (the online
/// estimator, paper 3.1-3.2); control on the per-cell median of every point seen so far (the
/// paper's median baseline, built online: OnlineMedianMap); control on the true ground (oracle).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "experiments/drive_params.hpp"
#include "sim/field_simulator.hpp"
#include "sim/routes.hpp"
#include "undergrowth/grid/grid_geometry.hpp"

namespace undergrowth::experiments {

/// One dynamics step of a run.
struct DriveSample {
  double time = 0.0;          ///< [s] since the start.
  double distance = 0.0;      ///< Arc length along the route [m].
  double speed = 0.0;         ///< [m/s]
  double command = 0.0;       ///< Speed command in force [m/s].
  double acceleration = 0.0;  ///< Body vertical acceleration at the INS, gravity removed [m/s^2].
};

/// One control step: where the limiter was called and what it answered.
struct ControlStep {
  double time = 0.0;      ///< [s]
  double distance = 0.0;  ///< [m]
  double speed = 0.0;     ///< Vehicle speed when called [m/s].
  double command = 0.0;   ///< [m/s]
};

/// Everything one run logged.
struct DriveRun {
  SpeedControl control = SpeedControl::kConstant;
  std::vector<DriveSample> samples;  ///< Every dt, from time 0 (at rest on the suspension).
  std::vector<ControlStep> controls;
  double completion_time = 0.0;  ///< Time at which the route's end was reached [s].
  double route_length = 0.0;     ///< [m]
  std::size_t frames = 0;        ///< Stereo frames simulated and mapped.
  std::size_t points = 0;        ///< Points in those frames.
  double mapping_seconds = 0.0;  ///< Wall-clock time spent sensing and mapping [s].
};

/// World x, y box of the route grown by `margin` [m], on the lattice of `resolution` [m]
/// anchored at the world origin.
[[nodiscard]] GridGeometry route_grid(const sim::Path& route, double margin, double resolution);

/// The map grid used by the median run: the route's box grown by 4 m (everything the wheels and
/// the limiter's smoothing window can reach), 0.1 m cells on the estimator's lattice.
[[nodiscard]] GridGeometry median_map_geometry(const sim::Path& route);

/// Drives one run along `route` over `field` (see the file comment).
/// @param seed keys the stereo frames' randomness (frame k of a run: mix(seed, control, k)) and
///        the estimator's sampler.
/// @param progress called now and then with the distance covered [m]; may be empty.
/// @throws std::invalid_argument for invalid params; std::runtime_error when the vehicle stalls.
[[nodiscard]] DriveRun simulate_drive(const sim::Field& field,
                                      const sim::Path& route,
                                      SpeedControl control,
                                      const DriveParams& params,
                                      std::uint64_t seed,
                                      const std::function<void(double)>& progress = {});

/// Runs `controls` on up to `threads` threads (each run is independent; the results do not
/// depend on the thread count), returned in the order of `controls`. `progress` receives
/// (distance covered summed over the runs, total distance) and is called under a lock.
/// @throws std::invalid_argument for threads < 1 or invalid params; otherwise whatever a run
///         throws (the first failure, after all threads stopped).
[[nodiscard]] std::vector<DriveRun> run_drive_experiment(
    const sim::Field& field,
    const sim::Path& route,
    const std::vector<SpeedControl>& controls,
    const DriveParams& params,
    std::uint64_t seed,
    int threads = 2,
    const std::function<void(double, double)>& progress = {});

}  // namespace undergrowth::experiments
