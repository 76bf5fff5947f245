// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Parameters of the closed-loop speed-control experiment (paper 4.2 / 5.2, Figure 6) and the
/// four maps a run's speed limiter can read. SI units throughout.

#include <optional>
#include <vector>

#include "sim/quarter_car.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::experiments {

/// Which map, if any, the speed limiter reads.
enum class SpeedControl {
  kConstant,  ///< No control: the planner's speed throughout.
  kProposed,  ///< The online ground estimator's map (paper 3.2), updated from the run's frames.
  kMedian,    ///< Per-cell median of every point the run's frames saw so far (paper 4.1).
  kOracle,    ///< The true ground (Field::ground_height).
};

/// "constant", "proposed", "median", "oracle".
[[nodiscard]] const char* to_string(SpeedControl c) noexcept;

/// The four runs in the order the experiment reports them.
[[nodiscard]] std::vector<SpeedControl> all_speed_controls();

/// Limiter parameters for the drive (see DriveParams::limiter): the library's SpeedLimiterParams
/// defaults, which were chosen here, on the stubble traverse's true ground at the 3 m/s planner
/// speed, and checked on estimated maps (tests/apps/speed_limits_on_estimates_test.cpp); only the
/// unknown-ground speed differs (the planner's, see DriveParams::limiter):
///  - smoothing_length 0.5 m: wider than the 0.2 m default floor, which turns the 0.1 m map's
///    cell-to-cell noise, the 0.27 m seed furrows and the 0.35 m clods into curvature (a 0.6 m
///    wheel rolls over them); narrower than the features that shake the vehicle (ruts 0.44 m
///    wide, the washout 0.7 m).
///  - a_max 6 m/s^2 (wheel contact, Eq. 6): on the true ground the smooth stretches then allow
///    2.5-3 m/s while the ruts and the washout bind at 1.0-1.3 m/s. 4 m/s^2 slows the smooth
///    stretches to ~1.9 m/s as well; 8 m/s^2 barely slows for the ruts.
///  - decel 2 m/s^2 (planning; the vehicle brakes at 3), accel 1 m/s^2.
[[nodiscard]] SpeedLimiterParams default_drive_limiter();

/// Parameters of the experiment. Plain aggregate; validate() checks it.
struct DriveParams {
  double planner_speed = 3.0;  ///< The planner's (constant) speed [m/s]. > 0.
  /// Speed at the start of every run [m/s] (a flying start); unset: planner_speed.
  std::optional<double> start_speed;
  /// The limiter. v_cap is replaced by planner_speed; unknown_speed (wheel-contact speed where
  /// the map has no value) must be <= planner_speed: ground the map has not seen yet (under the
  /// vehicle at the start, beyond the estimator's window, outside the camera's view on a corner)
  /// is not evidence of a hazard, so the drive defaults it to the planner's speed.
  SpeedLimiterParams limiter = default_drive_limiter();
  double vehicle_accel = 1.0;  ///< The vehicle's own acceleration limit [m/s^2]. > 0.
  /// The vehicle's braking limit [m/s^2]. > 0. Above the limiter's planning decel (2 m/s^2) so a
  /// command held for one control period can still be met.
  double vehicle_decel = 3.0;
  double dt = 1e-3;                  ///< Dynamics step [s]. In (0, 0.01].
  double control_rate = 10.0;        ///< Limiter calls per second [Hz]. > 0.
  double look_ahead = 6.0;           ///< Length of the route ahead given to the limiter [m]. > 0.
  double plan_spacing = 0.05;        ///< Spacing of the planned path's poses [m]. > 0.
  sim::QuarterCarParams suspension;  ///< Each corner's quarter-car.
  /// Radius of the rigid wheel rolling over the ground [m]; the quarter-car's road input is the
  /// wheel's envelope (sim::wheel_road_height). 0: the contact patch's highest point
  /// (Field::contact_height), which lets a wheel fall into a rut as if it had no radius.
  double wheel_radius = 0.3;
  /// Seconds of driving at the start speed before the run begins (unlogged, over a ramp that
  /// continues the ground's slope at the start), so the suspension is in steady motion at t = 0.
  /// In [0, 60].
  double pre_roll = 4.0;
  /// INS position in the base frame [m]; unset: the wheels' centroid (body heave).
  std::optional<Position2> ins;
  /// The median map fills holes from observed cells within this many cells (OnlineMedianMap);
  /// 2 cells (0.2 m) closes the gaps between sparse stereo points and small shadows. [0, 100].
  int median_fill_radius = 2;
  /// The proposed map's estimator (grid.threads is forced to 1: runs go in parallel instead).
  EstimatorParams estimator;
  /// A run that has not finished after max_time_factor * (route length / planner_speed + 1 s)
  /// fails (the vehicle stalled). > 1.
  double max_time_factor = 20.0;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;

  /// The limiter's parameters as used: v_cap = planner_speed.
  [[nodiscard]] SpeedLimiterParams limiter_params() const;
};

}  // namespace undergrowth::experiments
