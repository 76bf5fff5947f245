// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Vertical dynamics for the simulator: one quarter-car per wheel, and the combination of the
/// corners into the body's vertical acceleration at the INS (what the paper's Figure 6 plots).
/// Header-only; depends on the core's types (Eigen) only. The road height r under each wheel
/// comes from the wheel-terrain contact (sim/wheel_contact.hpp).
///
/// Quarter-car: sprung mass m_s on a spring k_s and damper c_s over an unsprung mass m_u (wheel,
/// hub, half the links), which rides on a tyre spring k_t with a small damping c_t over the road
/// height r(t) under the wheel. Coordinates are deviations from static equilibrium on a road at
/// height 0 (so on a road at height r both masses rest at r), world z up [m]:
///
///     m_s z_s'' = F_s,                F_s = k_s (z_u - z_s) + c_s (z_u' - z_s')
///     m_u z_u'' = -F_s + F_t,         F_t = k_t (r - z_u) + c_t (r' - z_u')
///
/// Gravity cancels against the static preloads. With `tyre_lift_off` the tyre cannot pull: its
/// total force (m_s + m_u) g + F_t is clipped at 0, so the wheel leaves the ground over a crest or
/// a ditch taken too fast (the linear model is recovered while the tyre stays loaded).
///
/// Output: z_s'', the sprung mass's vertical acceleration with gravity removed -- an INS's vertical
/// specific force minus g, the quantity the paper's controller is meant to keep small.
///
/// Integration: classical RK4 at a fixed step <= max_step (1 ms default). The fastest mode is the
/// wheel hop, sqrt((k_s + k_t) / m_u) ~ 73 rad/s here, so omega dt ~ 0.07, far inside RK4's
/// stability limit (~2.8) and accurate to ~1e-6 per cycle.
///
/// Default values: a John Deere TE Gator-like utility vehicle (paper §4: about 2.6 m x 1.5 m),
/// estimated, not measured: about 700 kg with its sensor retrofit, of which ~25 kg per corner is
/// unsprung (a 22-25" low-pressure turf tyre on a steel rim, hub, brake, upright and half the
/// links), leaving ~150-170 kg sprung per corner (160 kg used; the real vehicle is rear-heavy).
/// k_s = 22 kN/m puts the body (heave) mode at ~1.7 Hz with the tyre in series, typical of stiff
/// utility vehicles (cars sit at 1-1.5 Hz); c_s = 1.5 kNs/m gives a damping ratio of 0.40. A
/// low-pressure (70-100 kPa) turf tyre is about k_t = 110 kN/m, with c_t = 100 Ns/m of hysteresis.
/// Wheel hop is then at ~11.6 Hz.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/QR>

#include "undergrowth/types.hpp"

namespace undergrowth::sim {

/// Quarter-car parameters. SI units; see the file comment for the reasoning behind the values.
struct QuarterCarParams {
  double sprung_mass = 160.0;         ///< m_s [kg]. > 0.
  double unsprung_mass = 25.0;        ///< m_u [kg]. > 0.
  double spring_stiffness = 22000.0;  ///< k_s [N/m]. > 0.
  double damping = 1500.0;            ///< c_s [N s/m]. >= 0.
  double tyre_stiffness = 110000.0;   ///< k_t [N/m]. > 0.
  double tyre_damping = 100.0;        ///< c_t [N s/m]. >= 0.
  double gravity = 9.81;              ///< [m/s^2] (static tyre load, for lift-off). > 0.
  double max_step = 1e-3;             ///< Largest RK4 step [s]. > 0.
  bool tyre_lift_off = true;          ///< The tyre cannot pull (total force >= 0).

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    auto check = [](double v, bool allow_zero, const char* name) {
      if (!std::isfinite(v) || v < 0.0 || (!allow_zero && v == 0.0)) {
        throw std::invalid_argument(std::string("QuarterCarParams: ") + name +
                                    " must be finite and " + (allow_zero ? ">= 0" : "> 0") +
                                    ", got " + std::to_string(v));
      }
    };
    check(sprung_mass, false, "sprung_mass");
    check(unsprung_mass, false, "unsprung_mass");
    check(spring_stiffness, false, "spring_stiffness");
    check(damping, true, "damping");
    check(tyre_stiffness, false, "tyre_stiffness");
    check(tyre_damping, true, "tyre_damping");
    check(gravity, false, "gravity");
    check(max_step, false, "max_step");
  }
};

/// Quarter-car state: deviations from static equilibrium (see the file comment), world z [m].
struct QuarterCarState {
  double sprung_z = 0.0;    ///< z_s [m].
  double sprung_v = 0.0;    ///< z_s' [m/s].
  double unsprung_z = 0.0;  ///< z_u [m].
  double unsprung_v = 0.0;  ///< z_u' [m/s].
};

/// One corner's vertical dynamics driven by the road height under its wheel.
/// Typical use: reset(road height at the start), then step(road height now, dt) once per simulator
/// step; the road is taken to move linearly between consecutive calls.
class QuarterCar {
 public:
  /// At rest on a road at `road_height` [m].
  /// @throws std::invalid_argument for invalid params.
  explicit QuarterCar(const QuarterCarParams& params = QuarterCarParams{}, double road_height = 0.0)
      : params_(params) {
    params_.validate();
    reset(road_height);
  }

  /// Puts the car at rest on a road at `road_height` [m].
  void reset(double road_height) {
    state_ = QuarterCarState{road_height, 0.0, road_height, 0.0};
    road_ = road_height;
    road_rate_ = 0.0;
    update_outputs();
  }

  /// Advances by `dt` [s] (> 0) while the road under the wheel moves linearly from its previous
  /// height to `road_height` [m], in RK4 substeps of at most max_step. Returns the sprung mass's
  /// vertical acceleration at the end [m/s^2].
  /// @throws std::invalid_argument for dt <= 0 or non-finite inputs.
  double step(double road_height, double dt) {
    if (!(dt > 0.0) || !std::isfinite(dt) || !std::isfinite(road_height)) {
      throw std::invalid_argument("QuarterCar::step: dt must be > 0 and inputs finite");
    }
    const auto substeps = static_cast<int>(std::ceil(dt / params_.max_step - 1e-9));
    const double h = dt / substeps;
    const double r0 = road_;
    road_rate_ = (road_height - r0) / dt;
    for (int i = 0; i < substeps; ++i) {
      const double ra = r0 + road_rate_ * (i * h);
      const Eigen::Vector4d y = to_vector(state_);
      const Eigen::Vector4d k1 = derivative(y, ra);
      const Eigen::Vector4d k2 = derivative(y + 0.5 * h * k1, ra + 0.5 * h * road_rate_);
      const Eigen::Vector4d k3 = derivative(y + 0.5 * h * k2, ra + 0.5 * h * road_rate_);
      const Eigen::Vector4d k4 = derivative(y + h * k3, ra + h * road_rate_);
      const Eigen::Vector4d next = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      state_ = QuarterCarState{next(0), next(1), next(2), next(3)};
    }
    road_ = road_height;
    update_outputs();
    return sprung_acceleration_;
  }

  /// z_s'' now [m/s^2] (gravity removed; what an INS reads minus g).
  [[nodiscard]] double sprung_acceleration() const noexcept { return sprung_acceleration_; }
  /// z_u'' now [m/s^2].
  [[nodiscard]] double unsprung_acceleration() const noexcept { return unsprung_acceleration_; }
  /// Total tyre force on the ground now, static load included [N]; 0 while airborne.
  [[nodiscard]] double tyre_force() const noexcept { return tyre_force_; }
  [[nodiscard]] bool in_contact() const noexcept { return tyre_force_ > 0.0; }
  [[nodiscard]] const QuarterCarState& state() const noexcept { return state_; }
  [[nodiscard]] const QuarterCarParams& params() const noexcept { return params_; }

 private:
  static Eigen::Vector4d to_vector(const QuarterCarState& s) {
    return {s.sprung_z, s.sprung_v, s.unsprung_z, s.unsprung_v};
  }

  /// Suspension force F_s and dynamic tyre force F_t (clipped for lift-off) for state y.
  void forces(const Eigen::Vector4d& y, double road, double& f_s, double& f_t) const {
    f_s = params_.spring_stiffness * (y(2) - y(0)) + params_.damping * (y(3) - y(1));
    f_t = params_.tyre_stiffness * (road - y(2)) + params_.tyre_damping * (road_rate_ - y(3));
    if (params_.tyre_lift_off) {
      const double static_load = (params_.sprung_mass + params_.unsprung_mass) * params_.gravity;
      f_t = std::max(f_t, -static_load);
    }
  }

  Eigen::Vector4d derivative(const Eigen::Vector4d& y, double road) const {
    double f_s = 0.0;
    double f_t = 0.0;
    forces(y, road, f_s, f_t);
    return {y(1), f_s / params_.sprung_mass, y(3), (f_t - f_s) / params_.unsprung_mass};
  }

  void update_outputs() {
    double f_s = 0.0;
    double f_t = 0.0;
    forces(to_vector(state_), road_, f_s, f_t);
    sprung_acceleration_ = f_s / params_.sprung_mass;
    unsprung_acceleration_ = (f_t - f_s) / params_.unsprung_mass;
    tyre_force_ = (params_.sprung_mass + params_.unsprung_mass) * params_.gravity + f_t;
    if (tyre_force_ < 1e-9 && params_.tyre_lift_off) tyre_force_ = 0.0;
  }

  QuarterCarParams params_;
  QuarterCarState state_;
  double road_ = 0.0;       ///< Road height at the end of the last step [m].
  double road_rate_ = 0.0;  ///< Road height rate during the last step [m/s].
  double sprung_acceleration_ = 0.0;
  double unsprung_acceleration_ = 0.0;
  double tyre_force_ = 0.0;
};

/// Body vertical acceleration at `ins` (base-frame x, y [m]) from the corners' sprung
/// accelerations `accel` [m/s^2] at base-frame `corners`: the least-squares plane
/// a(x, y) = a0 + a1 x + a2 y through the corners, evaluated at the INS. For a rigid body with
/// small pitch and roll the vertical acceleration is exactly such a plane (heave + pitch and roll
/// angular accelerations times the lever arms); with the INS at the corners' centroid the result is
/// their mean. Corners that are fewer than 3 or collinear give the plain mean. Independent
/// quarter-cars ignore the body's pitch/roll inertia coupling and load transfer -- an
/// approximation.
/// @throws std::invalid_argument for empty or mismatched inputs.
inline double body_vertical_acceleration(const std::vector<Position2>& corners,
                                         const std::vector<double>& accel,
                                         const Position2& ins) {
  if (corners.empty() || corners.size() != accel.size()) {
    throw std::invalid_argument("body_vertical_acceleration: need one acceleration per corner");
  }
  const auto n = static_cast<Eigen::Index>(corners.size());
  double mean = 0.0;
  for (double a : accel) mean += a;
  mean /= static_cast<double>(corners.size());
  if (n < 3) return mean;
  Eigen::MatrixXd design(n, 3);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Position2& c = corners[static_cast<std::size_t>(i)];
    design(i, 0) = 1.0;
    design(i, 1) = c.x();
    design(i, 2) = c.y();
    rhs(i) = accel[static_cast<std::size_t>(i)];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(design);
  if (qr.rank() < 3) return mean;
  const Eigen::Vector3d coeff = qr.solve(rhs);
  return coeff(0) + coeff(1) * ins.x() + coeff(2) * ins.y();
}

/// A vehicle's vertical dynamics: one QuarterCar per wheel plus the INS location.
/// step() takes the road height under every wheel and returns the body's vertical acceleration at
/// the INS [m/s^2] (body_vertical_acceleration of the corners).
class VehicleVerticalDynamics {
 public:
  /// @param wheels base-frame contact points [m]; @param ins base-frame x, y of the INS [m].
  /// @throws std::invalid_argument for no wheels or invalid params.
  VehicleVerticalDynamics(const std::vector<Position2>& wheels,
                          const Position2& ins,
                          const QuarterCarParams& params = QuarterCarParams{})
      : wheels_(wheels), ins_(ins) {
    if (wheels_.empty()) throw std::invalid_argument("VehicleVerticalDynamics: no wheels");
    corners_.assign(wheels_.size(), QuarterCar(params));
    accel_.assign(wheels_.size(), 0.0);
  }

  /// Every corner at rest on its road height [m].
  void reset(const std::vector<double>& road_heights) {
    check(road_heights);
    for (std::size_t i = 0; i < corners_.size(); ++i) corners_[i].reset(road_heights[i]);
    accel_.assign(corners_.size(), 0.0);
  }

  /// Advances every corner by dt [s] to the road heights under the wheels [m].
  double step(const std::vector<double>& road_heights, double dt) {
    check(road_heights);
    for (std::size_t i = 0; i < corners_.size(); ++i) {
      accel_[i] = corners_[i].step(road_heights[i], dt);
    }
    return body_vertical_acceleration(wheels_, accel_, ins_);
  }

  [[nodiscard]] const std::vector<QuarterCar>& corners() const noexcept { return corners_; }
  /// Each corner's sprung acceleration after the last step [m/s^2].
  [[nodiscard]] const std::vector<double>& corner_accelerations() const noexcept { return accel_; }

 private:
  void check(const std::vector<double>& road_heights) const {
    if (road_heights.size() != corners_.size()) {
      throw std::invalid_argument("VehicleVerticalDynamics: need one road height per wheel");
    }
  }

  std::vector<Position2> wheels_;
  Position2 ins_;
  std::vector<QuarterCar> corners_;
  std::vector<double> accel_;
};

}  // namespace undergrowth::sim
