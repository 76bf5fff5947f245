// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/drive_params.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace undergrowth::experiments {

const char* to_string(SpeedControl c) noexcept {
  switch (c) {
    case SpeedControl::kConstant:
      return "constant";
    case SpeedControl::kProposed:
      return "proposed";
    case SpeedControl::kMedian:
      return "median";
    case SpeedControl::kOracle:
      return "oracle";
  }
  return "?";
}

std::vector<SpeedControl> all_speed_controls() {
  return {SpeedControl::kConstant, SpeedControl::kProposed, SpeedControl::kMedian,
          SpeedControl::kOracle};
}

SpeedLimiterParams default_drive_limiter() {
  SpeedLimiterParams p;  // the library's defaults (a_max 6, W 0.5, decel 2, accel 1)
  p.v_cap = 3.0;
  p.unknown_speed = 3.0;
  return p;
}

void DriveParams::validate() const {
  const auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("DriveParams.") + name +
                                  " must be finite and > 0, got " + std::to_string(v));
    }
  };
  positive(planner_speed, "planner_speed");
  if (start_speed && (!(*start_speed >= 0.0) || !std::isfinite(*start_speed))) {
    throw std::invalid_argument("DriveParams.start_speed must be finite and >= 0");
  }
  SpeedLimiterParams l = limiter;
  l.v_cap = planner_speed;
  if (l.unknown_speed > planner_speed) {
    throw std::invalid_argument("DriveParams: limiter.unknown_speed (" +
                                std::to_string(l.unknown_speed) + ") must be <= planner_speed (" +
                                std::to_string(planner_speed) + ")");
  }
  l.validate();
  positive(vehicle_accel, "vehicle_accel");
  positive(vehicle_decel, "vehicle_decel");
  positive(dt, "dt");
  if (dt > 0.01) throw std::invalid_argument("DriveParams.dt must be <= 0.01 s");
  positive(control_rate, "control_rate");
  if (control_rate * dt > 1.0 + 1e-9) {
    throw std::invalid_argument("DriveParams: control_rate must be <= 1 / dt");
  }
  positive(look_ahead, "look_ahead");
  positive(plan_spacing, "plan_spacing");
  suspension.validate();
  if (!(wheel_radius >= 0.0) || !(wheel_radius <= 2.0)) {
    throw std::invalid_argument("DriveParams.wheel_radius must be in [0, 2] m");
  }
  if (median_fill_radius < 0 || median_fill_radius > 100) {
    throw std::invalid_argument("DriveParams.median_fill_radius must be in [0, 100]");
  }
  if (!(pre_roll >= 0.0) || !(pre_roll <= 60.0)) {
    throw std::invalid_argument("DriveParams.pre_roll must be in [0, 60] s");
  }
  if (ins && !ins->allFinite()) throw std::invalid_argument("DriveParams.ins must be finite");
  estimator.validate();
  if (!(max_time_factor > 1.0) || !std::isfinite(max_time_factor)) {
    throw std::invalid_argument("DriveParams.max_time_factor must be finite and > 1");
  }
}

SpeedLimiterParams DriveParams::limiter_params() const {
  SpeedLimiterParams l = limiter;
  l.v_cap = planner_speed;
  return l;
}

}  // namespace undergrowth::experiments
