// SPDX-License-Identifier: BSD-3-Clause
#include "sim/quarter_car.hpp"

#include <cmath>
#include <complex>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

namespace {

using undergrowth::Position2;
using undergrowth::sim::QuarterCar;
using undergrowth::sim::QuarterCarParams;

constexpr double kPi = 3.14159265358979323846;

/// Steady-state sprung acceleration per unit road height, A_s / Z_r at angular frequency w, of the
/// linear quarter-car (tyre always loaded), from the two equations of motion in the frequency
/// domain:  (k_s + i w c_s - w^2 m_s) Z_s = (k_s + i w c_s) Z_u
///          (k_s + k_t + i w (c_s + c_t) - w^2 m_u) Z_u = (k_s + i w c_s) Z_s + (k_t + i w c_t) Z_r
std::complex<double> analytic_acceleration_response(const QuarterCarParams& p, double w) {
  const std::complex<double> i(0.0, 1.0);
  const std::complex<double> suspension = p.spring_stiffness + i * w * p.damping;
  const std::complex<double> tyre = p.tyre_stiffness + i * w * p.tyre_damping;
  const std::complex<double> body = suspension - w * w * p.sprung_mass;
  const std::complex<double> wheel = suspension + tyre - w * w * p.unsprung_mass;
  const std::complex<double> zs_over_zr =
      suspension * tyre / (body * wheel - suspension * suspension);
  return -w * w * zs_over_zr;
}

struct Fit {
  double gain = 0.0;   // |A_s| / road amplitude [1/s^2]
  double phase = 0.0;  // [rad], of A_s relative to the road's sin(w t)
};

/// Drives the model with r = amplitude sin(w t) at dt, lets transients decay, then projects the
/// sprung acceleration on sin / cos over whole periods.
Fit simulate_sine(const QuarterCarParams& p, double freq_hz, double amplitude, double dt) {
  const double w = 2.0 * kPi * freq_hz;
  const double period = 1.0 / freq_hz;
  QuarterCar car(p, 0.0);
  const double settle = 8.0;
  const double measure = period * std::ceil(4.0 / period);
  const auto steps = static_cast<int>(std::llround((settle + measure) / dt));
  const auto settle_steps = static_cast<int>(std::llround(settle / dt));
  double c = 0.0;
  double s = 0.0;
  int count = 0;
  for (int k = 1; k <= steps; ++k) {
    const double t = k * dt;
    const double a = car.step(amplitude * std::sin(w * t), dt);
    if (k > settle_steps) {
      c += a * std::cos(w * t);
      s += a * std::sin(w * t);
      ++count;
    }
  }
  c *= 2.0 / count;
  s *= 2.0 / count;
  Fit f;
  f.gain = std::hypot(c, s) / amplitude;
  f.phase = std::atan2(c, s);  // a = G sin(w t + phase) = G (cos(phase) sin + sin(phase) cos)
  return f;
}

}  // namespace

TEST_CASE("QuarterCarParams defaults are valid and bad fields are named", "[quarter_car]") {
  CHECK_NOTHROW(QuarterCarParams{}.validate());
  QuarterCarParams p;
  p.sprung_mass = 0.0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("sprung_mass"));
  p = {};
  p.damping = -1.0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("damping"));
  p = {};
  p.tyre_stiffness = std::nan("");
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("tyre_stiffness"));
  p = {};
  p.max_step = 0.0;
  CHECK_THROWS_AS(QuarterCar(p), std::invalid_argument);
  QuarterCar car;
  CHECK_THROWS_AS(car.step(0.0, 0.0), std::invalid_argument);
}

TEST_CASE("Sprung acceleration matches the analytic response to a sinusoidal road",
          "[quarter_car]") {
  const QuarterCarParams p;
  // Body mode ~1.7 Hz, wheel hop ~11.6 Hz: below, at and between the resonances, and above hop.
  const double freq = GENERATE(0.5, 1.0, 1.5, 1.7, 2.0, 4.0, 8.0, 12.0, 20.0);
  const double dt = GENERATE(1e-3, 1e-2);  // 10 ms: the road moves linearly inside 10 substeps
  const double amplitude = 0.002;          // small: the tyre never unloads
  const Fit f = simulate_sine(p, freq, amplitude, dt);
  const std::complex<double> h = analytic_acceleration_response(p, 2.0 * kPi * freq);
  INFO("f = " << freq << " Hz, dt = " << dt << ": simulated " << f.gain << ", analytic "
              << std::abs(h));
  // Linear road interpolation within a 10 ms step low-passes a 20 Hz road slightly, so the
  // coarse step is only checked up to 8 Hz.
  if (dt > 1e-3 && freq > 8.0) return;
  // Measured: <= 0.13 % at 1 ms (20 Hz worst), <= 1.9 % at 10 ms up to 8 Hz.
  CHECK(f.gain == Approx(std::abs(h)).epsilon(dt > 1e-3 ? 0.03 : 0.005));
  CHECK(std::abs(std::remainder(f.phase - std::arg(h), 2.0 * kPi)) < 0.03);
}

TEST_CASE("The body resonance sits near 1.7 Hz with these Gator-like values", "[quarter_car]") {
  const QuarterCarParams p;
  double best_f = 0.0;
  double best_gain = 0.0;
  for (double f = 0.5; f < 4.0; f += 0.01) {
    const double gain = std::abs(analytic_acceleration_response(p, 2.0 * kPi * f)) /
                        std::pow(2.0 * kPi * f, 2.0);  // displacement transmissibility
    if (gain > best_gain) {
      best_gain = gain;
      best_f = f;
    }
  }
  CHECK(best_f > 1.4);
  CHECK(best_f < 2.0);
  CHECK(best_gain > 1.2);  // under-damped (zeta ~ 0.4): a resonant peak, not overdamped
  CHECK(best_gain < 2.5);  // 2.1 at 1.66 Hz: the tyre in series weakens the damper
}

TEST_CASE("A car at rest on a level road stays at rest", "[quarter_car]") {
  QuarterCar car(QuarterCarParams{}, 0.35);
  for (int k = 0; k < 1000; ++k) CHECK(car.step(0.35, 1e-3) == 0.0);
  CHECK(car.state().sprung_z == 0.35);
  CHECK(car.tyre_force() == Approx((160.0 + 25.0) * 9.81));
  CHECK(car.in_contact());
}

TEST_CASE("A deep ditch lifts the wheel off unless lift-off is disabled", "[quarter_car]") {
  auto min_tyre_force = [](bool lift_off) {
    QuarterCarParams p;
    p.tyre_lift_off = lift_off;
    QuarterCar car(p, 0.0);
    double lowest = 1e9;
    bool left_ground = false;
    for (int k = 1; k <= 2000; ++k) {
      const double road = k < 100 ? 0.0 : -0.15;  // a 15 cm drop taken in 1 ms
      car.step(road, 1e-3);
      lowest = std::min(lowest, car.tyre_force());
      left_ground = left_ground || !car.in_contact();
      CHECK(std::isfinite(car.sprung_acceleration()));
    }
    CHECK(car.state().sprung_z == Approx(-0.15).margin(1e-3));  // settles on the new level
    return std::make_pair(lowest, left_ground);
  };
  const auto with = min_tyre_force(true);
  CHECK(with.first == 0.0);
  CHECK(with.second);
  const auto without = min_tyre_force(false);
  CHECK(without.first < -1000.0);  // the linear tyre "pulls" the wheel down
}

TEST_CASE("Corner accelerations combine as a rigid plane at the INS", "[quarter_car]") {
  using undergrowth::sim::body_vertical_acceleration;
  const std::vector<Position2> corners{{1.9, 0.62}, {1.9, -0.62}, {0.0, 0.62}, {0.0, -0.62}};
  auto plane = [](const Position2& c) {
    return 0.4 + 1.5 * c.x() - 2.0 * c.y();
  };
  std::vector<double> accel;
  for (const Position2& c : corners) accel.push_back(plane(c));
  const Position2 ins(0.8, 0.1);
  CHECK(body_vertical_acceleration(corners, accel, ins) == Approx(plane(ins)));
  // At the centroid it is the mean, whatever the field.
  const std::vector<double> warped{1.0, -2.0, 0.5, 3.0};
  CHECK(body_vertical_acceleration(corners, warped, Position2(0.95, 0.0)) == Approx(0.625));
  // Too few corners: the mean.
  CHECK(body_vertical_acceleration({{0, 0}, {1, 0}}, {1.0, 3.0}, Position2(5, 5)) == 2.0);
  CHECK_THROWS_AS(body_vertical_acceleration(corners, {1.0}, ins), std::invalid_argument);
}

TEST_CASE("Vehicle vertical dynamics steps every corner", "[quarter_car]") {
  const std::vector<Position2> wheels{{1.9, 0.62}, {1.9, -0.62}, {0.0, 0.62}, {0.0, -0.62}};
  undergrowth::sim::VehicleVerticalDynamics car(wheels, Position2(0.95, 0.0));
  car.reset({0.0, 0.0, 0.0, 0.0});
  // A bump under the front-left wheel only.
  double peak = 0.0;
  for (int k = 1; k <= 500; ++k) {
    const double t = k * 1e-3;
    const double bump = t < 0.2 ? 0.03 * std::sin(kPi * t / 0.2) : 0.0;
    peak = std::max(peak, std::abs(car.step({bump, 0.0, 0.0, 0.0}, 1e-3)));
  }
  CHECK(peak > 0.0);
  CHECK(car.corner_accelerations()[1] == 0.0);
  CHECK_THROWS_AS(car.step({0.0}, 1e-3), std::invalid_argument);
}
