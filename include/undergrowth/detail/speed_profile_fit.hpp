// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Smoothed height, slope and second derivative of a height profile along arc length: a local
/// quadratic least-squares fit with Gaussian weights at every sample (not API).
///
/// Why this estimator. On uniformly spaced, complete data the fitted second derivative is exactly
/// the height convolved with the second derivative of the Gaussian (the normal equations decouple),
/// so it is "Gaussian smoothing, then differentiate". Unlike a convolution it needs no padding at
/// the path's ends (the fit simply becomes one-sided), it drops unknown (NaN) samples without
/// inventing values, and it is exact for any quadratic, so a circle's curvature is not biased by
/// the smoothing (only 4th and higher derivatives are; a sinusoid of wavenumber k loses a factor
/// exp(-k^2 sigma^2 / 2) of its curvature).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace undergrowth::detail {

/// Per-sample output of fit_height_profile. NaN where `known` is false.
struct SpeedProfileFit {
  std::vector<double> height;        ///< Smoothed height [m].
  std::vector<double> slope;         ///< dy/ds [-].
  std::vector<double> second;        ///< d2y/ds2 [1/m].
  std::vector<double> second_std;    ///< Std of d2y/ds2 from the height std [1/m]; 0 without.
  std::vector<unsigned char> known;  ///< 1 where the fit is trusted.
};

/// Gaussian sigma [m] of the weights for a smoothing window of width `window` [m]: the sigma of a
/// box (moving average) of that width, window / sqrt(12), so "a window of width W" has the same
/// second moment as a W-wide moving average.
[[nodiscard]] inline double speed_sigma_for_window(double window) noexcept {
  return window / std::sqrt(12.0);
}

/// Fits y(s) around every sample s_i with y ~ a + b u + c u^2 / 2, u = s_j - s_i, weights
/// exp(-u^2 / (2 sigma^2)) for |u| <= 3 sigma, sigma = speed_sigma_for_window(window).
///
/// Unknown ground: a sample is unknown when its height (or, with `height_std`, its std) is not
/// finite. Sample i is reported unknown when any sample with |u| <= window / 2 is unknown (the
/// contact patch touches unknown ground) or when fewer than 3 known samples remain in its window
/// or the fit is ill-conditioned. Otherwise unknown samples farther than window / 2 are left out of
/// its fit (they neither count nor are filled in).
///
/// Uncertainty: second_std = sqrt(sum_j l_j^2 std_j^2), where l_j is sample j's weight in the
/// fitted c (the fit is linear in the heights). This treats the samples as independent; samples
/// closer than a map cell share cells, so it understates the std of independent per-cell errors by
/// about sqrt(cell / ds) -- callers scale it with their own factor.
///
/// Context: only samples first .. last - 1 are fitted and reported; the others (e.g. ground just
/// beyond the ends of a path, which the contact patch and the window reach) are used in the fits
/// when known, but never reported and never make a sample unknown.
///
/// @param s arc lengths [m], non-decreasing.
/// @param h heights [m], same size as s; NaN = unknown.
/// @param height_std per-sample height std [m] or nullptr.
/// @param window smoothing window width [m], > 0.
/// @param first, last the reported samples [first, last); last = SIZE_MAX means s.size().
/// O(n * samples per window).
inline SpeedProfileFit fit_height_profile(
    const std::vector<double>& s,
    const std::vector<double>& h,
    const std::vector<double>* height_std,
    double window,
    std::size_t first = 0,
    std::size_t last = std::numeric_limits<std::size_t>::max()) {
  const std::size_t n = s.size();
  last = std::min(last, n);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SpeedProfileFit out;
  out.height.assign(n, nan);
  out.slope.assign(n, nan);
  out.second.assign(n, nan);
  out.second_std.assign(n, nan);
  out.known.assign(n, 0);

  const double sigma = speed_sigma_for_window(window);
  const double radius = 3.0 * sigma;
  const double contact_half = 0.5 * window;
  auto sample_known = [&](std::size_t j) {
    return std::isfinite(h[j]) && (height_std == nullptr || std::isfinite((*height_std)[j]));
  };

  std::size_t lo = 0;  // first sample with s >= s_i - radius
  std::size_t hi = 0;  // one past the last sample with s <= s_i + radius
  for (std::size_t i = first; i < last; ++i) {
    while (s[lo] < s[i] - radius) ++lo;
    if (hi < i + 1) hi = i + 1;
    while (hi < n && s[hi] <= s[i] + radius) ++hi;

    bool contact_unknown = false;
    for (std::size_t j = lo; j < hi && !contact_unknown; ++j) {
      const bool reported = j >= first && j < last;
      if (reported && std::abs(s[j] - s[i]) <= contact_half * (1.0 + 1e-9) && !sample_known(j)) {
        contact_unknown = true;
      }
    }
    if (contact_unknown) continue;  // sample i itself is within its own contact patch

    // Normal equations in the scaled coordinate t = u / sigma (keeps the 3x3 system O(1)), with
    // heights relative to h_i (world z can be large; the fit is translation invariant).
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    int count = 0;
    for (std::size_t j = lo; j < hi; ++j) {
      if (!sample_known(j)) continue;
      const double t = (s[j] - s[i]) / sigma;
      const double w = std::exp(-0.5 * t * t);
      const Eigen::Vector3d phi(1.0, t, 0.5 * t * t);
      a.noalias() += w * phi * phi.transpose();
      b.noalias() += (w * (h[j] - h[i])) * phi;
      ++count;
    }
    if (count < 3) continue;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(a);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || ldlt.rcond() < 1e-10) continue;
    const Eigen::Vector3d theta = ldlt.solve(b);
    out.height[i] = h[i] + theta(0);
    out.slope[i] = theta(1) / sigma;
    out.second[i] = theta(2) / (sigma * sigma);
    double var = 0.0;
    if (height_std != nullptr) {
      // l_j = w_j (A^-1 phi_j)_2 / sigma^2 = w_j phi_j . (A^-1 e_2) / sigma^2 (A is symmetric):
      // sample j's weight in the fitted second derivative.
      const Eigen::Vector3d row = ldlt.solve(Eigen::Vector3d::UnitZ());
      for (std::size_t j = lo; j < hi; ++j) {
        if (!sample_known(j)) continue;
        const double t = (s[j] - s[i]) / sigma;
        const double w = std::exp(-0.5 * t * t);
        const Eigen::Vector3d phi(1.0, t, 0.5 * t * t);
        const double l = w * phi.dot(row) / (sigma * sigma);
        var += l * l * (*height_std)[j] * (*height_std)[j];
      }
    }
    out.second_std[i] = std::sqrt(var);
    out.known[i] = 1;
  }
  return out;
}

}  // namespace undergrowth::detail
