// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/curvature_speed_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "undergrowth/detail/speed_passes.hpp"
#include "undergrowth/detail/speed_profile_fit.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- analytic ground types: user map types adapted through traits::HeightField --------------

/// z = amplitude * sin(wavenumber * x).
struct SineGround {
  double amplitude = 0.05;
  double wavenumber = 1.0;
};
/// Upper half of a cylinder along y of radius R (a crest; curvature -1/R along x). NaN off it.
struct CylinderGround {
  double radius = 5.0;
  bool bowl = false;  ///< true: the lower half turned up (concave, curvature +1/R).
};
/// Upper half of a sphere of radius R centred at the origin.
struct SphereGround {
  double radius = 5.0;
};
/// z = amplitude * sin(n * atan2(y, x)): along any circle about the origin only the angle matters.
struct AngularSineGround {
  double amplitude = 0.05;
  double n = 6.0;
};
/// A smooth 2-D surface with a known Hessian.
struct SmoothGround {
  static double z(double x, double y) {
    return 0.3 * std::sin(0.7 * x + 0.2) * std::cos(0.4 * y) + 0.05 * x;
  }
  static Eigen::Vector2d gradient(double x, double y) {
    return {0.21 * std::cos(0.7 * x + 0.2) * std::cos(0.4 * y) + 0.05,
            -0.12 * std::sin(0.7 * x + 0.2) * std::sin(0.4 * y)};
  }
  static Eigen::Matrix2d hessian(double x, double y) {
    Eigen::Matrix2d h;
    h(0, 0) = -0.147 * std::sin(0.7 * x + 0.2) * std::cos(0.4 * y);
    h(0, 1) = -0.084 * std::cos(0.7 * x + 0.2) * std::sin(0.4 * y);
    h(1, 0) = h(0, 1);
    h(1, 1) = -0.048 * std::sin(0.7 * x + 0.2) * std::cos(0.4 * y);
    return h;
  }
};
/// Constant height std everywhere (for the uncertainty option); negative = NaN.
struct ConstantStd {
  double value = 0.0;
};

}  // namespace

namespace undergrowth::traits {
template <>
struct HeightField<SineGround> {
  static double height(const SineGround& g, const Position2& p) {
    return g.amplitude * std::sin(g.wavenumber * p.x());
  }
};
template <>
struct HeightField<CylinderGround> {
  static double height(const CylinderGround& g, const Position2& p) {
    const double r2 = g.radius * g.radius - p.x() * p.x();
    if (r2 < 0.0) return std::numeric_limits<double>::quiet_NaN();
    return g.bowl ? g.radius - std::sqrt(r2) : std::sqrt(r2);
  }
};
template <>
struct HeightField<SphereGround> {
  static double height(const SphereGround& g, const Position2& p) {
    const double r2 = g.radius * g.radius - p.squaredNorm();
    return r2 < 0.0 ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(r2);
  }
};
template <>
struct HeightField<AngularSineGround> {
  static double height(const AngularSineGround& g, const Position2& p) {
    return g.amplitude * std::sin(g.n * std::atan2(p.y(), p.x()));
  }
};
template <>
struct HeightField<SmoothGround> {
  static double height(const SmoothGround&, const Position2& p) {
    return SmoothGround::z(p.x(), p.y());
  }
};
template <>
struct HeightField<ConstantStd> {
  static double height(const ConstantStd& g, const Position2&) {
    return g.value < 0.0 ? std::numeric_limits<double>::quiet_NaN() : g.value;
  }
};
}  // namespace undergrowth::traits

static_assert(undergrowth::traits::is_height_field_v<SineGround>);
static_assert(undergrowth::traits::is_height_field_v<undergrowth::Grid<float>>);
static_assert(!undergrowth::traits::is_height_field_v<double>);

namespace {

using undergrowth::CurvatureSpeedLimiter;
using undergrowth::Grid;
using undergrowth::GridGeometry;
using undergrowth::PathPose;
using undergrowth::Position2;
using undergrowth::SpeedLimiterParams;
using undergrowth::SpeedLimitResult;
using undergrowth::VehicleGeometry;

VehicleGeometry single_wheel() {
  VehicleGeometry w;
  w.wheels = {Position2(0.0, 0.0)};
  w.contact_length = 0.15;
  return w;
}

std::vector<PathPose> straight(const Position2& a, const Position2& b) {
  return undergrowth::poses_from_polyline({a, b});
}

/// Grid of `cols` x `rows` cells of `res` from the origin with f(cell centre) in each cell.
template <typename T, typename F>
Grid<T> make_grid(int cols, int rows, double res, F f) {
  GridGeometry g;
  g.resolution = res;
  g.cols = cols;
  g.rows = rows;
  Grid<T> grid(g);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) grid(r, c) = static_cast<T>(f(g.cell_center({c, r})));
  }
  return grid;
}

std::size_t index_at(const SpeedLimitResult& r, double s) {
  const auto it = std::lower_bound(r.s.begin(), r.s.end(), s - 1e-9);
  return static_cast<std::size_t>(it - r.s.begin());
}

double min_over(const std::vector<double>& v, std::size_t a, std::size_t b) {
  return *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(a),
                           v.begin() + static_cast<std::ptrdiff_t>(b));
}

}  // namespace

// ---- parameters -------------------------------------------------------------------------------

/// The defaults with the smoothing window W = the wheels' contact length (smoothing_length 0;
/// 0.2 m for single_wheel(), the floor): the analytic checks below are made at that window.
SpeedLimiterParams contact_window() {
  SpeedLimiterParams p;
  p.smoothing_length = 0.0;
  return p;
}

TEST_CASE("SpeedLimiterParams defaults are valid and each bad field is named", "[limiter]") {
  CHECK_NOTHROW(SpeedLimiterParams{}.validate());
  auto expect_named = [](SpeedLimiterParams p, const char* field) {
    INFO(field);
    CHECK_THROWS_AS(p.validate(), std::invalid_argument);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(field));
  };
  SpeedLimiterParams p;
  p.a_max = 0.0;
  expect_named(p, "a_max");
  p = {};
  p.a_max = std::numeric_limits<double>::infinity();
  expect_named(p, "a_max");
  p = {};
  p.v_cap = -1.0;
  expect_named(p, "v_cap");
  p = {};
  p.accel = kNaN;
  expect_named(p, "accel");
  p = {};
  p.decel = 0.0;
  expect_named(p, "decel");
  p = {};
  p.ds = 0.0;
  expect_named(p, "ds");
  p = {};
  p.smoothing_length = -0.1;
  expect_named(p, "smoothing_length");
  p = {};
  p.min_smoothing_length = kNaN;
  expect_named(p, "min_smoothing_length");
  p = {};
  p.unknown_speed = -0.5;
  expect_named(p, "unknown_speed");
  p = {};
  p.unknown_speed = p.v_cap + 1.0;
  expect_named(p, "unknown_speed");
  p = {};
  p.uncertainty_k = -1.0;
  expect_named(p, "uncertainty_k");
}

TEST_CASE("CurvatureSpeedLimiter rejects bad wheels, a too coarse ds and bad speeds", "[limiter]") {
  SpeedLimiterParams p = contact_window();
  VehicleGeometry none;
  none.wheels.clear();
  CHECK_THROWS_WITH(CurvatureSpeedLimiter(p, none), Catch::Contains("wheels"));
  VehicleGeometry flat = single_wheel();
  flat.contact_length = 0.0;
  CHECK_THROWS_WITH(CurvatureSpeedLimiter(p, flat), Catch::Contains("contact_length"));
  p.ds = 0.15;  // window is max(0.15, 0.2) = 0.2: ds must be <= 0.1
  CHECK_THROWS_WITH(CurvatureSpeedLimiter(p, single_wheel()), Catch::Contains("ds"));

  const CurvatureSpeedLimiter limiter(contact_window(), single_wheel());
  CHECK(limiter.window() == Approx(0.2));
  CHECK(CurvatureSpeedLimiter(SpeedLimiterParams{}, single_wheel()).window() == Approx(0.5));
  const SineGround g;
  const std::vector<PathPose> path = straight({0, 0}, {1, 0});
  CHECK_THROWS_AS(limiter.limit(path, g, -1.0), std::invalid_argument);
  CHECK_THROWS_AS(limiter.limit(path, g, kNaN), std::invalid_argument);
  CHECK_THROWS_AS(limiter.limit(path, g, 1.0, -0.1), std::invalid_argument);
  CHECK_THROWS_AS(limiter.limit(std::vector<PathPose>{}, g, 1.0), std::invalid_argument);
}

TEST_CASE("The smoothing window follows the contact length and never drops below the floor",
          "[limiter]") {
  VehicleGeometry w = single_wheel();
  w.contact_length = 0.4;
  CHECK(CurvatureSpeedLimiter(contact_window(), w).window() == Approx(0.4));
  SpeedLimiterParams p;
  p.smoothing_length = 0.3;
  CHECK(CurvatureSpeedLimiter(p, w).window() == Approx(0.3));
  p.smoothing_length = 0.05;
  CHECK(CurvatureSpeedLimiter(p, w).window() == Approx(0.2));
}

// ---- analytic surfaces ------------------------------------------------------------------------

TEST_CASE("On y = A sin(kx) the crest speed is sqrt(a_max / (A k^2))", "[limiter]") {
  const double amplitude = GENERATE(0.02, 0.05, 0.1);
  const double wavelength = GENERATE(3.0, 4.0);
  SpeedLimiterParams p = contact_window();
  p.v_cap = 50.0;
  p.unknown_speed = 1.0;
  const CurvatureSpeedLimiter limiter(p, single_wheel());
  const SineGround ground{amplitude, 2.0 * kPi / wavelength};
  const SpeedLimitResult r = limiter.limit(straight({0, 0}, {3.0 * wavelength, 0}), ground, 50.0);
  const double k = ground.wavenumber;
  const double expected = std::sqrt(p.a_max / (amplitude * k * k));
  INFO("A = " << amplitude << ", wavelength = " << wavelength << ", expected " << expected);
  // Crests (x = wavelength/4 + j wavelength) and troughs (3/4): |y''| = A k^2 and y' = 0.
  for (double phase : {0.25, 0.75, 1.25, 1.75, 2.25, 2.75}) {
    const std::size_t i = index_at(r, phase * wavelength);
    CHECK(r.wheel_v_max(static_cast<Eigen::Index>(i), 0) == Approx(expected).epsilon(0.02));
    CHECK(r.v_max[i] == Approx(expected).epsilon(0.02));
    CHECK(std::abs(r.wheel_curvature(static_cast<Eigen::Index>(i), 0)) ==
          Approx(amplitude * k * k).epsilon(0.02));
  }
  // And no interior point is slower than the crests.
  CHECK(min_over(r.v_max, 10, r.v_max.size() - 10) >= expected * 0.98);
}

TEST_CASE("A cylinder or sphere of radius R has curvature 1/R and speed sqrt(a_max R)",
          "[limiter]") {
  const double radius = GENERATE(2.0, 5.0, 20.0);
  SpeedLimiterParams p = contact_window();
  p.v_cap = 100.0;
  INFO("R = " << radius);
  const double expected_v = std::sqrt(p.a_max * radius);

  SECTION("cylinder crest and bowl, single wheel") {
    const bool bowl = GENERATE(false, true);
    const CurvatureSpeedLimiter limiter(p, single_wheel());
    const double half = 0.6 * radius;  // slopes up to 0.75: exercises the (1 + y'^2) terms
    const SpeedLimitResult r =
        limiter.limit(straight({-half, 0}, {half, 0}), CylinderGround{radius, bowl}, 100.0);
    for (std::size_t i = 0; i < r.s.size(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      INFO("s = " << r.s[i] << ", bowl = " << bowl);
      REQUIRE(std::isfinite(r.wheel_curvature(row, 0)));
      CHECK(r.wheel_curvature(row, 0) == Approx((bowl ? 1.0 : -1.0) / radius).epsilon(0.01));
      CHECK(r.wheel_v_max(row, 0) == Approx(expected_v).epsilon(0.005));
    }
  }
  SECTION("sphere, wheels off the centre line") {
    VehicleGeometry axle;
    axle.wheels = {Position2(0.0, 0.62), Position2(0.0, -0.62)};
    const CurvatureSpeedLimiter limiter(p, axle);
    const SpeedLimitResult r =
        limiter.limit(straight({-0.5 * radius, 0}, {0.5 * radius, 0}), SphereGround{radius}, 100.0);
    // Each wheel rolls along the circle of radius sqrt(R^2 - 0.62^2) in its vertical plane.
    const double rw = std::sqrt(radius * radius - 0.62 * 0.62);
    for (Eigen::Index w = 0; w < 2; ++w) {
      for (Eigen::Index i = 0; i < r.wheel_v_max.rows(); ++i) {
        CHECK(r.wheel_curvature(i, w) == Approx(-1.0 / rw).epsilon(0.01));
        CHECK(r.wheel_v_max(i, w) == Approx(std::sqrt(p.a_max * rw)).epsilon(0.005));
      }
    }
    CHECK(*std::max_element(r.v_max.begin(), r.v_max.end()) <= std::sqrt(p.a_max * rw) * 1.005);
  }
}

TEST_CASE("Fitted curvature matches the analytic curvature of a smooth surface", "[limiter]") {
  const double heading = GENERATE(0.0, 0.7, 2.0);
  const double window = GENERATE(0.2, 0.5);
  SpeedLimiterParams p;
  p.v_cap = 100.0;
  p.smoothing_length = window;
  VehicleGeometry w;
  w.wheels = {Position2(0.0, 0.0), Position2(0.5, 0.8)};
  const CurvatureSpeedLimiter limiter(p, w);
  const Position2 start(-2.0, 1.0);
  const Position2 dir(std::cos(heading), std::sin(heading));
  const SpeedLimitResult r =
      limiter.limit(straight(start, start + 12.0 * dir), SmoothGround{}, 100.0);
  double worst = 0.0;
  for (Eigen::Index wheel = 0; wheel < 2; ++wheel) {
    for (Eigen::Index i = 0; i < r.wheel_curvature.rows(); ++i) {
      const double x = r.wheel_x(i, wheel);
      const double y = r.wheel_y(i, wheel);
      const double slope = SmoothGround::gradient(x, y).dot(dir);
      const double second = dir.dot(SmoothGround::hessian(x, y) * dir);
      const double kappa = second / std::pow(1.0 + slope * slope, 1.5);
      // The slope's smoothing bias is ~ y''' 3 sigma^2 / 6 (1e-3 at W = 0.5 m).
      CHECK(r.wheel_slope(i, wheel) == Approx(slope).margin(1.5e-3));
      worst = std::max(worst, std::abs(r.wheel_curvature(i, wheel) - kappa));
    }
  }
  INFO("heading " << heading << ", window " << window << ": worst |kappa error| " << worst);
  // Max |kappa| here is ~0.19 1/m; the fit's bias is ~ exp(-k^2 sigma^2 / 2) - 1 < 0.3 % of it.
  CHECK(worst < 2e-3);
}

TEST_CASE("The profile fit is exact for quadratics, also at the ends and across NaN gaps",
          "[limiter]") {
  std::vector<double> s;
  std::vector<double> h;
  for (int i = 0; i <= 100; ++i) {
    const double si = 0.05 * i;
    s.push_back(si);
    h.push_back(1000.0 + 0.3 * si - 0.7 * si * si);  // large offset: conditioning
  }
  h[50] = kNaN;  // one unknown sample at s = 2.5
  const undergrowth::detail::SpeedProfileFit fit =
      undergrowth::detail::fit_height_profile(s, h, nullptr, 0.2);
  for (std::size_t i = 0; i < s.size(); ++i) {
    INFO("s = " << s[i]);
    if (std::abs(s[i] - 2.5) <= 0.1 + 1e-12) {  // its contact window touches the NaN
      CHECK_FALSE(fit.known[i]);
      continue;
    }
    REQUIRE(fit.known[i]);
    CHECK(fit.height[i] == Approx(1000.0 + 0.3 * s[i] - 0.7 * s[i] * s[i]).epsilon(1e-12));
    CHECK(fit.slope[i] == Approx(0.3 - 1.4 * s[i]).margin(1e-6));
    CHECK(fit.second[i] == Approx(-1.4).epsilon(1e-6));
  }
}

TEST_CASE("The propagated std of y'' matches a brute-force perturbation of the fit", "[limiter]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(0.0, 0.02);
  std::uniform_real_distribution<double> sd(0.001, 0.05);
  std::vector<double> s;
  std::vector<double> h;
  std::vector<double> h_std;
  double x = 0.0;
  for (int i = 0; i < 60; ++i) {
    x += 0.03 + jitter(rng);  // non-uniform spacing
    s.push_back(x);
    h.push_back(0.1 * std::sin(3.0 * x));
    h_std.push_back(sd(rng));
  }
  h[30] = kNaN;  // a gap: dropped from the fits around it
  const double window = 0.25;
  const undergrowth::detail::SpeedProfileFit fit =
      undergrowth::detail::fit_height_profile(s, h, &h_std, window);
  // The fit is linear in h: every y''_i changes by l_ij when h_j changes by 1.
  std::vector<double> var(s.size(), 0.0);
  for (std::size_t j = 0; j < s.size(); ++j) {
    if (std::isnan(h[j])) continue;
    std::vector<double> bumped = h;
    bumped[j] += 1e-3;
    const undergrowth::detail::SpeedProfileFit f2 =
        undergrowth::detail::fit_height_profile(s, bumped, nullptr, window);
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (!fit.known[i]) continue;
      const double l = (f2.second[i] - fit.second[i]) / 1e-3;
      var[i] += l * l * h_std[j] * h_std[j];
    }
  }
  int checked = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!fit.known[i]) continue;
    INFO("i = " << i);
    CHECK(fit.second_std[i] == Approx(std::sqrt(var[i])).epsilon(1e-6));
    ++checked;
  }
  CHECK(checked > 40);
}

TEST_CASE("A constant slope is only capped, a step is limited hard", "[limiter]") {
  // A stiff configuration (a 0.2 m window, 0.2 g at the contact), not the defaults for
  // estimated maps, so that a 10 cm step binds far below the cap.
  SpeedLimiterParams p;
  p.v_cap = 5.0;
  p.smoothing_length = 0.2;
  p.a_max = 2.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());

  SECTION("tilted plane, Grid<float>") {
    const Grid<float> plane = make_grid<float>(
        200, 100, 0.1, [](const Position2& c) { return 2.0 + 0.3 * c.x() + 0.1 * c.y(); });
    const double heading = GENERATE(0.0, 0.4);
    const Position2 a(3.0, 3.0);
    const SpeedLimitResult r = limiter.limit(
        straight(a, a + 8.0 * Position2(std::cos(heading), std::sin(heading))), plane, 5.0);
    for (std::size_t i = 0; i < r.s.size(); ++i) {
      CHECK(r.v_max[i] == 5.0);
      CHECK(r.limiting_wheel[i] == -1);
      CHECK(r.profile[i] == 5.0);
    }
    CHECK(r.command == 5.0);
    CHECK(r.wheel_slope(10, 0) == Approx(0.3 * std::cos(heading) + 0.1 * std::sin(heading)));
  }
  SECTION("10 cm step, Grid<double>") {
    const Grid<double> step = make_grid<double>(
        200, 100, 0.1, [](const Position2& c) { return c.x() < 10.0 ? 0.0 : 0.1; });
    const SpeedLimitResult r = limiter.limit(straight({3, 5}, {13, 5}), step, 5.0);
    const double slowest = *std::min_element(r.v_max.begin(), r.v_max.end());
    CHECK(slowest < 1.0);  // "far below the cap" (5 m/s); ~0.5 m/s with W = 0.2 m
    CHECK(slowest > 0.0);
    // The front wheels reach the step 1.9 m before the rear ones.
    const std::size_t slow_front = index_at(r, 10.0 - 1.9 - 3.0);
    const std::size_t slow_rear = index_at(r, 10.0 - 3.0);
    // (Exactly at the ramp's middle y'' = 0: the limits sit at its two corners, 5 cm either side.)
    auto slowest_near = [&](std::size_t i, Eigen::Index wheel) {
      return r.wheel_v_max.col(wheel).segment(static_cast<Eigen::Index>(i) - 3, 7).minCoeff();
    };
    CHECK(slowest_near(slow_front, 0) < 1.0);
    CHECK(slowest_near(slow_rear, 2) < 1.0);
    CHECK(slowest_near(slow_rear, 0) == 5.0);
    // Braking for it begins well before.
    CHECK(r.profile[slow_front - 20] < 5.0);
  }
}

TEST_CASE("Scaling a bump up never raises the speed", "[limiter]") {
  SpeedLimiterParams p;
  p.v_cap = 8.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  const std::vector<PathPose> path = straight({2, 5}, {14, 5});
  std::vector<double> previous_v;
  std::vector<double> previous_profile;
  double previous_command = std::numeric_limits<double>::infinity();
  // Max slope of the biggest bump ~0.24 (pointwise monotonicity of Eq. 6 needs |y'| < 1/sqrt 2).
  for (double amplitude : {0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2}) {
    const Grid<float> bump = make_grid<float>(200, 100, 0.1, [amplitude](const Position2& c) {
      const Position2 d = c - Position2(10.0, 5.5);
      return amplitude * std::exp(-0.5 * d.squaredNorm() / 0.25);
    });
    const SpeedLimitResult r = limiter.limit(path, bump, 8.0);
    INFO("amplitude " << amplitude);
    if (!previous_v.empty()) {
      for (std::size_t i = 0; i < r.s.size(); ++i) {
        CHECK(r.v_max[i] <= previous_v[i] + 1e-12);
        CHECK(r.profile[i] <= previous_profile[i] + 1e-12);
      }
    }
    CHECK(r.command <= previous_command + 1e-12);
    previous_v = r.v_max;
    previous_profile = r.profile;
    previous_command = r.command;
  }
  CHECK(*std::min_element(previous_v.begin(), previous_v.end()) < 4.0);
}

// ---- acceleration limits, wheels, unknown ground, the command ----------------------------------

TEST_CASE("The limited profile is achievable and below every wheel's limit", "[limiter]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(0.0, 0.06);
  const Grid<float> rough =
      make_grid<float>(200, 100, 0.1, [&](const Position2&) { return noise(rng); });
  SpeedLimiterParams p;
  p.accel = GENERATE(0.3, 1.0);
  p.decel = GENERATE(0.5, 3.0);
  p.v_cap = 4.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  const std::vector<PathPose> path =
      undergrowth::poses_from_polyline({{2, 2}, {8, 3}, {12, 7}, {14, 8.5}});
  const double current = GENERATE(0.0, 1.5, 4.0);
  const SpeedLimitResult r = limiter.limit(path, rough, 4.0, current);
  REQUIRE(r.s.size() > 100);
  CHECK(r.profile[0] == Approx(std::min(current, r.command)));
  for (std::size_t i = 0; i + 1 < r.s.size(); ++i) {
    const double d = r.s[i + 1] - r.s[i];
    REQUIRE(d > 0.0);
    REQUIRE(d <= p.ds + 1e-12);
    const double v0 = r.profile[i];
    const double v1 = r.profile[i + 1];
    const double limit = v1 > v0 ? p.accel : p.decel;
    CHECK(std::abs(v1 * v1 - v0 * v0) <= 2.0 * limit * d * (1.0 + 1e-9));
  }
  for (std::size_t i = 0; i < r.s.size(); ++i) {
    CHECK(r.profile[i] <= r.v_max[i]);
    CHECK(r.v_max[i] == r.wheel_v_max.row(static_cast<Eigen::Index>(i)).minCoeff());
    CHECK(std::isfinite(r.v_max[i]));
  }
  CHECK(*std::min_element(r.v_max.begin(), r.v_max.end()) < 1.0);  // rough ground does limit
}

TEST_CASE("The passes keep |v1^2 - v0^2| <= 2 a ds on arbitrary profiles", "[limiter]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> speed(0.0, 10.0);
  std::uniform_real_distribution<double> step(0.001, 0.2);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<double> s{0.0};
    std::vector<double> v{speed(rng)};
    for (int i = 0; i < 200; ++i) {
      s.push_back(s.back() + step(rng));
      v.push_back(speed(rng));
    }
    const std::vector<double> raw = v;
    undergrowth::detail::speed_backward_pass(s, v, 1.7);
    undergrowth::detail::speed_forward_pass(s, v, 0.6, speed(rng));
    for (std::size_t i = 0; i + 1 < v.size(); ++i) {
      const double d = s[i + 1] - s[i];
      const double a = v[i + 1] > v[i] ? 0.6 : 1.7;
      CHECK(std::abs(v[i + 1] * v[i + 1] - v[i] * v[i]) <= 2.0 * a * d * (1.0 + 1e-9));
      CHECK(v[i] <= raw[i]);
    }
  }
}

TEST_CASE("A bump under only the left wheels limits the combined profile", "[limiter]") {
  SpeedLimiterParams p;
  p.v_cap = 5.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  // A 6 cm, 0.6 m long ridge across y in [5.4, 5.85] only: the left track (y = 5.62).
  const Grid<float> ridge = make_grid<float>(200, 100, 0.1, [](const Position2& c) {
    const bool under_left = c.y() > 5.4 && c.y() < 5.85;
    const double d = c.x() - 10.0;
    return under_left && std::abs(d) < 0.3 ? 0.03 * (1.0 + std::cos(kPi * d / 0.3)) : 0.0;
  });
  const SpeedLimitResult r = limiter.limit(straight({3, 5}, {13, 5}), ridge, 5.0);
  const double slowest = *std::min_element(r.v_max.begin(), r.v_max.end());
  CHECK(slowest < 2.5);
  CHECK(r.wheel_v_max.col(1).minCoeff() == 5.0);  // right wheels never see it
  CHECK(r.wheel_v_max.col(3).minCoeff() == 5.0);
  CHECK(r.wheel_v_max.col(0).minCoeff() == Approx(slowest));
  CHECK(r.wheel_v_max.col(2).minCoeff() == Approx(slowest));
  for (std::size_t i = 0; i < r.s.size(); ++i) {
    if (r.limiting_wheel[i] >= 0) {
      CHECK((r.limiting_wheel[i] == 0 || r.limiting_wheel[i] == 2));
    }
  }
  // The front-left wheel (0) limits first, 1.9 m of base travel before the rear-left (2).
  const std::size_t front = index_at(r, 10.0 - 1.9 - 3.0);
  const std::size_t rear = index_at(r, 10.0 - 3.0);
  CHECK(r.limiting_wheel[front] == 0);
  CHECK(r.limiting_wheel[rear] == 2);
}

TEST_CASE("On a turn each wheel's limit is converted to base speed", "[limiter]") {
  // z = A sin(n theta): a wheel on a circle of radius rho sees wavenumber n / rho and moves at
  // v_base rho / R, so every wheel gives v_base <= R sqrt(a_max / (A n^2)), whatever its rho.
  SpeedLimiterParams p;
  p.v_cap = 50.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  const double radius = 4.0;
  std::vector<Position2> arc;
  for (int i = 0; i <= 400; ++i) {
    const double t = 0.2 + 2.5 * i / 400.0;
    arc.emplace_back(radius * std::cos(t), radius * std::sin(t));
  }
  const AngularSineGround ground{0.05, 6.0};
  const SpeedLimitResult r = limiter.limit(undergrowth::poses_from_polyline(arc), ground, 50.0);
  const double expected = radius * std::sqrt(p.a_max / (0.05 * 36.0));
  const std::size_t a = 20;
  const std::size_t b = r.s.size() - 20;
  CHECK(min_over(r.v_max, a, b) == Approx(expected).epsilon(0.02));
  for (Eigen::Index w = 0; w < 4; ++w) {
    INFO("wheel " << w);
    CHECK(r.wheel_v_max.col(w)
              .segment(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b - a))
              .minCoeff() == Approx(expected).epsilon(0.02));
  }

  SECTION("flat ground on the same turn is not limited") {
    const Grid<float> flat = make_grid<float>(120, 120, 0.1, [](const Position2&) { return 0.0; });
    std::vector<Position2> shifted = arc;
    for (Position2& q : shifted) q += Position2(6.0, 6.0);
    const SpeedLimitResult f = limiter.limit(undergrowth::poses_from_polyline(shifted), flat, 3.0);
    for (double v : f.v_max) CHECK(v == 3.0);
  }
}

TEST_CASE("Unknown ground gets the unknown speed and the vehicle slows down before it",
          "[limiter]") {
  SpeedLimiterParams p = contact_window();
  p.v_cap = 4.0;
  p.unknown_speed = GENERATE(0.0, 1.0);
  p.decel = 1.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  Grid<float> map = make_grid<float>(200, 100, 0.1, [](const Position2&) { return 0.0; });
  map(56, 80) = std::numeric_limits<float>::quiet_NaN();  // cell centre (8.05, 5.65): left track
  const SpeedLimitResult r = limiter.limit(straight({2, 5}, {12, 5}), map, 4.0);
  // The rear-left wheel is at x = 2 + s; bilinear NaN covers x in (7.95, 8.15), and the
  // contact window (W/2 = 0.1 m) widens that to (7.85, 8.25).
  for (std::size_t i = 0; i < r.s.size(); ++i) {
    const double x_rear = 2.0 + r.s[i];
    const double v = r.wheel_v_max(static_cast<Eigen::Index>(i), 2);
    INFO("x_rear = " << x_rear);
    if (x_rear > 7.96 && x_rear < 8.14) {
      CHECK(v == p.unknown_speed);
      CHECK(std::isnan(r.wheel_curvature(static_cast<Eigen::Index>(i), 2)));
    }
    if (x_rear < 7.8 || x_rear > 8.3) {
      CHECK(v == 4.0);  // NaN farther than W/2 is dropped from the fit, not spread
    }
    CHECK(r.v_max[i] >= 0.0);
    CHECK(r.v_max[i] <= 4.0);
    // Braking at decel reaches unknown_speed at the first unknown point.
  }
  CHECK(r.wheel_v_max.col(1).minCoeff() == 4.0);  // right wheels never touch it

  SECTION("leaving the map") {
    const SpeedLimitResult out = limiter.limit(straight({12, 5}, {19, 5}), map, 4.0);
    // Front wheels leave the map (x = 20) at s = 20 - 12 - 1.9 - 0.05 (half a cell).
    const std::size_t edge = index_at(out, 20.0 - 0.05 - 12.0 - 1.9);
    for (std::size_t i = edge + 2; i < out.s.size(); ++i) {
      CHECK(out.v_max[i] == p.unknown_speed);
      CHECK(out.profile[i] <= p.unknown_speed);
    }
    for (std::size_t i = 0; i < edge; ++i) {
      const double distance = out.s[edge] - out.s[i];
      CHECK(out.profile[i] <=
            std::sqrt(p.unknown_speed * p.unknown_speed + 2.0 * p.decel * (distance + 0.2)) + 1e-9);
    }
  }
}

TEST_CASE("The command is never above the planner's speed", "[limiter]") {
  SpeedLimiterParams p;
  p.v_cap = 4.0;
  const CurvatureSpeedLimiter limiter(p, undergrowth::example_vehicle());
  const Grid<float> bump = make_grid<float>(200, 100, 0.1, [](const Position2& c) {
    return 0.05 * std::exp(-0.5 * (c - Position2(7.0, 5.0)).squaredNorm() / 0.09);
  });
  const double planner = GENERATE(0.0, 0.5, 2.0, 4.0, 10.0);
  const double start_x = GENERATE(2.0, 4.5, 6.5);
  INFO("planner " << planner << ", start " << start_x);
  const SpeedLimitResult r =
      limiter.limit(straight({start_x, 5}, {start_x + 6.0, 5}), bump, planner);
  CHECK(r.command <= planner);
  for (double v : r.profile) CHECK(v <= planner);
  // command = the backward-limited value at the current position
  std::vector<double> backward = r.v_max;
  undergrowth::detail::speed_backward_pass(r.s, backward, p.decel);
  CHECK(r.command == Approx(std::min(planner, backward[0])));
  CHECK(r.command == r.profile[0]);
}

TEST_CASE("Uncertain ground lowers the speed only when asked to", "[limiter]") {
  const Grid<float> flat = make_grid<float>(100, 100, 0.1, [](const Position2&) { return 0.0; });
  const std::vector<PathPose> path = straight({3, 5}, {6, 5});
  SpeedLimiterParams p = contact_window();
  p.v_cap = 5.0;
  p.a_max = 2.0;  // so that a 1 mm std already binds below the cap
  const CurvatureSpeedLimiter off(p, undergrowth::example_vehicle());
  CHECK(off.limit(path, flat, ConstantStd{0.05}, 5.0).command == 5.0);
  p.use_uncertainty = true;
  const CurvatureSpeedLimiter on(p, undergrowth::example_vehicle());
  CHECK(on.limit(path, flat, ConstantStd{0.0}, 5.0).command == 5.0);
  double previous = 5.0;
  for (double sd : {0.001, 0.005, 0.02, 0.05}) {
    const SpeedLimitResult r = on.limit(path, flat, ConstantStd{sd}, 5.0);
    INFO("std " << sd << ": v " << r.v_max[30]);
    CHECK(r.v_max[30] < previous);
    previous = r.v_max[30];
  }
  // A NaN std is unknown ground.
  const SpeedLimitResult unknown = on.limit(path, flat, ConstantStd{-1.0}, 5.0);
  for (double v : unknown.v_max) CHECK(v == p.unknown_speed);
  // k scales the inflation: a larger k is slower.
  p.uncertainty_k = 3.0;
  const CurvatureSpeedLimiter strict(p, undergrowth::example_vehicle());
  CHECK(strict.limit(path, flat, ConstantStd{0.005}, 5.0).v_max[30] <
        on.limit(path, flat, ConstantStd{0.005}, 5.0).v_max[30]);
}

TEST_CASE("A zero-length path gives one point at the cap", "[limiter]") {
  const CurvatureSpeedLimiter limiter(SpeedLimiterParams{}, undergrowth::example_vehicle());
  const Grid<float> flat = make_grid<float>(100, 100, 0.1, [](const Position2&) { return 0.0; });
  PathPose pose;
  pose.position = Position2(4.0, 4.0);
  const SpeedLimitResult r = limiter.limit({pose, pose}, flat, 2.0);
  REQUIRE(r.s.size() == 1);
  CHECK(r.command == 2.0);
}

// ---- wheel paths --------------------------------------------------------------------------------

TEST_CASE("Wheel contact points follow the base pose", "[limiter][wheel_paths]") {
  PathPose pose;
  pose.position = Position2(1.0, 2.0);
  pose.yaw = kPi / 2.0;
  const Position2 p = undergrowth::world_point(pose, Position2(1.9, 0.62));
  CHECK(p.x() == Approx(1.0 - 0.62));
  CHECK(p.y() == Approx(2.0 + 1.9));
}

TEST_CASE("Polylines get headings along the path and resample at ds", "[limiter][wheel_paths]") {
  const std::vector<PathPose> poses =
      undergrowth::poses_from_polyline({{0, 0}, {1, 0}, {1, 0}, {1, 1}});
  REQUIRE(poses.size() == 3);  // duplicate dropped
  CHECK(poses[0].yaw == Approx(0.0).margin(1e-12));
  CHECK(poses[1].yaw == Approx(kPi / 4.0));
  CHECK(poses[2].yaw == Approx(kPi / 2.0));

  const undergrowth::ResampledPath rp = undergrowth::resample_path(poses, 0.3);
  CHECK(rp.s.front() == 0.0);
  CHECK(rp.s.back() == Approx(2.0));
  for (std::size_t i = 0; i + 1 < rp.s.size(); ++i) {
    CHECK(rp.s[i + 1] - rp.s[i] <= 0.3 + 1e-12);
    CHECK(rp.s[i + 1] - rp.s[i] > 0.0);
  }
  CHECK(rp.pose.back().position.isApprox(Position2(1.0, 1.0)));
  CHECK(rp.pose[2].position.isApprox(Position2(0.6, 0.0)));
  CHECK_THROWS_AS(undergrowth::resample_path(poses, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(undergrowth::poses_from_polyline({}), std::invalid_argument);
}

TEST_CASE("path_ahead crops the plan from the vehicle's projection", "[limiter][wheel_paths]") {
  // An out-and-back path: the segment hint keeps the return leg from matching too early.
  const std::vector<PathPose> plan =
      undergrowth::poses_from_polyline({{0, 0}, {10, 0}, {10, 1}, {0, 1}});
  const undergrowth::PathAhead a = undergrowth::path_ahead(plan, Position2(3.0, 0.2), 4.0);
  CHECK(a.segment == 0);
  CHECK(a.lateral_error == Approx(0.2));
  REQUIRE(a.poses.size() == 2);
  CHECK(a.poses.front().position.isApprox(Position2(3.0, 0.0)));
  CHECK(a.poses.back().position.isApprox(Position2(7.0, 0.0)));

  const undergrowth::PathAhead b = undergrowth::path_ahead(plan, Position2(3.0, 0.8), 20.0, 2);
  CHECK(b.segment == 2);
  CHECK(b.poses.front().position.isApprox(Position2(3.0, 1.0)));
  CHECK(b.poses.back().position.isApprox(Position2(0.0, 1.0)));

  const undergrowth::PathAhead c = undergrowth::path_ahead(plan, Position2(9.5, 0.0), 1.0);
  REQUIRE(c.poses.size() == 3);  // crosses the corner at (10, 0)
  CHECK(c.poses.back().position.isApprox(Position2(10.0, 0.5)));
  CHECK_THROWS_AS(undergrowth::path_ahead(plan, Position2::Zero(), 0.0), std::invalid_argument);
}

TEST_CASE("Limiter benchmark", "[.benchmark][limiter]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(0.0, 0.03);
  const Grid<float> rough =
      make_grid<float>(100, 100, 0.1, [&](const Position2&) { return noise(rng); });
  const CurvatureSpeedLimiter limiter(SpeedLimiterParams{}, undergrowth::example_vehicle());
  const std::vector<PathPose> path = straight({1, 5}, {9, 5});
  BENCHMARK("8 m path, 4 wheels") {
    return limiter.limit(path, rough, 3.0).command;
  };
}
