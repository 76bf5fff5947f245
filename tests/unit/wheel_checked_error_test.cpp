// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/wheel_checked_error.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <stdexcept>

#include <catch2/catch.hpp>

using undergrowth::WheelCheckedError;

namespace {

// Adds n checks at depth d with errors N(0, sigma^2) (fixed seed).
void add_gaussian(WheelCheckedError& t, double depth, double sigma, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> e(0.0, sigma);
  for (int i = 0; i < n; ++i) t.add(depth, e(rng));
}

}  // namespace

TEST_CASE("WheelCheckedError sorts depths into classes", "[wheel_checked_error]") {
  CHECK(WheelCheckedError::depth_class(-0.3) == 0);
  CHECK(WheelCheckedError::depth_class(0.0199) == 0);
  CHECK(WheelCheckedError::depth_class(0.02) == 1);
  CHECK(WheelCheckedError::depth_class(0.25) == 5);
  CHECK(WheelCheckedError::depth_class(0.5) == WheelCheckedError::kClasses - 1);
  CHECK(WheelCheckedError::depth_class(7.0) == WheelCheckedError::kClasses - 1);
  CHECK(WheelCheckedError::depth_class(std::numeric_limits<double>::quiet_NaN()) == 0);
}

TEST_CASE("WheelCheckedError measures a Gaussian-consistent std from the median |error|",
          "[wheel_checked_error]") {
  WheelCheckedError t;
  CHECK(t.error_std(0.25) == 0.0);  // nothing measured yet
  CHECK_FALSE(t.has_floor());
  add_gaussian(t, 0.005, 0.04, 4000, 6);  // seen ground alone sets no floor
  CHECK_FALSE(t.has_floor());
  t = WheelCheckedError{};
  add_gaussian(t, 0.25, 0.04, 4000, 1);
  CHECK(t.has_floor());
  CHECK(t.weight(5) == 4000.0);
  CHECK(t.mean_depth(5) == Approx(0.25));
  CHECK(t.median_abs_error(5) == Approx(0.6745 * 0.04).epsilon(0.05));
  CHECK(std::isnan(t.median_abs_error(4)));
  // No seen-ground class: nothing is taken out, and every depth takes the one measured class.
  CHECK(t.error_std(0.25) == Approx(0.04).epsilon(0.05));
  CHECK(t.error_std(0.0) == Approx(0.04).epsilon(0.05));
  CHECK(t.error_std(0.9) == Approx(0.04).epsilon(0.05));
  CHECK(t.error_std(std::numeric_limits<double>::quiet_NaN()) == 0.0);
  // A few wild checks do not move a median-based std (a mean square would be 0.26 m here).
  for (int i = 0; i < 100; ++i) t.add(0.25, 2.0);
  CHECK(t.error_std(0.25) == Approx(0.04).epsilon(0.1));
}

TEST_CASE("WheelCheckedError takes the seen-ground error out in quadrature and interpolates",
          "[wheel_checked_error]") {
  WheelCheckedError t;
  add_gaussian(t, 0.005, 0.02, 4000, 2);  // the contact reference's own error, seen ground
  add_gaussian(t, 0.25, std::hypot(0.02, 0.06), 4000, 3);
  CHECK(t.error_std(0.0) == 0.0);
  const double deep = t.error_std(0.25);
  CHECK(deep == Approx(0.06).epsilon(0.06));
  CHECK(t.error_std(0.125) == Approx(0.5 * deep).epsilon(1e-9));  // linear from (0, 0)
  CHECK(t.error_std(0.01) == Approx(0.04 * deep).epsilon(1e-9));
  CHECK(t.error_std(0.4) == deep);  // held beyond
  SECTION("a class with fewer than kMinWeight checks is not used") {
    add_gaussian(t, 0.4, 0.5, 50, 4);
    CHECK(t.error_std(0.4) == deep);
    add_gaussian(t, 0.4, 0.5, 60, 5);
    CHECK(t.error_std(0.4) > 0.3);
  }
  SECTION("forgetting scales every weight, not the measured std") {
    t.decay(0.5);
    CHECK(t.weight(5) == 2000.0);
    CHECK(t.error_std(0.25) == Approx(deep).epsilon(1e-12));
    t.decay(0.01);  // 20 checks left per class: too few
    CHECK(t.error_std(0.25) == 0.0);
    CHECK_THROWS_AS(t.decay(0.0), std::invalid_argument);
    CHECK_THROWS_AS(t.decay(1.5), std::invalid_argument);
  }
  SECTION("non-finite or non-positive checks are ignored") {
    const double before = t.weight(5);
    t.add(0.25, std::numeric_limits<double>::infinity());
    t.add(std::numeric_limits<double>::quiet_NaN(), 0.1);
    t.add(0.25, 0.1, 0.0);
    t.add(0.25, 0.1, -1.0);
    CHECK(t.weight(5) == before);
    CHECK(t.weight(0) == 4000.0);
  }
}
