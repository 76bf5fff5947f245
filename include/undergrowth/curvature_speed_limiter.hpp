// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Speed limits for a planned path from the vertical curvature of the ground under each wheel
/// (paper §3.3, Eq. 6).
///
/// Pipeline, per call:
///  1. Resample the base path at arc-length step ds (wheel_paths.hpp).
///  2. For each wheel: its world path (base pose composed with its contact point), resampled at ds
///     along the wheel's own arc length; ground height at each sample through
///     traits::HeightField (any map type; Grid<float> is shipped).
///  3. Slope y' and second derivative y'' along the wheel's arc length from a Gaussian-weighted
///     local quadratic fit (detail/speed_profile_fit.hpp). The window is
///         W = max(smoothing_length, or the contact length when that is 0; min_smoothing_length)
///     with Gaussian sigma = W / sqrt(12) (the second moment of a W-wide moving average; the tyre
///     averages the ground over its contact patch) and weights cut at +-3 sigma. The floor
///     min_smoothing_length = 0.2 m (two cells of the 0.1 m map) exists because a bilinearly
///     interpolated grid is piecewise linear: its y'' is a train of spikes at cell boundaries, and
///     only a window spanning >= 2 cells turns those into the cells' second differences (on a
///     0.1 m grid of a parabola the remaining ripple in y'' is about 0.3 %). Each wheel's path is
///     continued straight for 3 sigma beyond both ends (ground the window reaches; behind the
///     wheel it is ground its contact patch covers) so the fit is two-sided at the current
///     position.
///  4. Eq. 6, written from the curvature: kappa = y'' / (1 + y'^2)^(3/2), a = kappa v^2, so
///         v_max = sqrt(a_max / |kappa|) = (1 + y'^2)^(3/4) sqrt(a_max / |y''|).
///     The paper's Eq. 5 prints a = (1 + y'^2)^(+3/2) y'' v^2; that is a typo (curvature divides
///     by (1 + y'^2)^(3/2)), and Eq. 6 is consistent with the corrected form implemented here.
///     y'' = 0 gives no limit: the value is the cap, never infinite.
///  5. Convert each wheel's limit (a speed of its contact point) to base speed by the local ratio
///     of base to wheel arc length (on a turn the outer wheels move faster than the base; on a
///     straight path the ratio is 1). Cap at min(v_cap, planner speed).
///  6. Combine wheels by the minimum at each base point; then the backward (decel) and forward
///     (accel) passes of detail/speed_passes.hpp.
///
/// Unknown ground (NaN heights, e.g. outside the map): a wheel sample whose contact patch
/// (|u| <= W/2) touches a NaN sample gets `unknown_speed` (a wheel-contact speed, converted like
/// any other); NaN samples farther than W/2 but inside the fit window are dropped from that
/// sample's fit. Because of the backward pass the vehicle is down to unknown_speed by the time a
/// wheel reaches unknown ground (e.g. the edge of the map).
///
/// Uncertain ground (optional, `use_uncertainty` plus a std field): the std of the fitted y'' is
/// propagated from the per-sample height std through the (linear) fit, treating samples as
/// independent, and |y''| is inflated to |y''| + uncertainty_k * std(y'') before Eq. 6.
///
/// Typical use, once per control step:
///
///     const undergrowth::CurvatureSpeedLimiter limiter(params, undergrowth::example_vehicle());
///     const undergrowth::PathAhead ahead = undergrowth::path_ahead(plan, vehicle_xy, 8.0, seg);
///     seg = ahead.segment;
///     const undergrowth::SpeedLimitResult r =
///         limiter.limit(ahead.poses, ground_grid, planner_speed, current_speed);
///     send(r.command);

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/detail/speed_interpolate.hpp"
#include "undergrowth/detail/speed_passes.hpp"
#include "undergrowth/detail/speed_profile_fit.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace undergrowth {

/// Parameters of CurvatureSpeedLimiter. Plain aggregate; SI units. The defaults are for maps that
/// come from the estimator (0.1 m cells, a few mm to a cm of cell-to-cell noise) and a field
/// vehicle of the paper's size; `undergrowth drive` uses them too.
struct SpeedLimiterParams {
  /// Allowed vertical acceleration of a wheel contact [m/s^2] (Eq. 6). > 0. Default 6 (0.6 g at
  /// the contact; the sprung mass sees far less): ruts and washouts bind at 1.0-1.3 m/s while
  /// smooth ground allows 2.5-3 m/s. 2 slows an estimated flat field to about 0.6x of what its
  /// true ground allows, since the map's cell-to-cell noise becomes curvature.
  double a_max = 6.0;
  double v_cap = 3.0;  ///< Speed where nothing limits (flat ground) [m/s]. > 0.
  double accel = 1.0;  ///< Longitudinal acceleration limit, forward pass [m/s^2]. > 0.
  double decel = 2.0;  ///< Braking limit, backward pass [m/s^2]. > 0.
  double ds = 0.05;    ///< Arc-length step of the base and wheel paths [m]. > 0, <= window / 2.
  /// Smoothing window width W [m]; 0 means the wheels' contact length. >= 0. Default 0.5: a
  /// 0.6 m wheel rolls over the 0.1 m map's cell-to-cell noise, seed furrows and clods (which a
  /// 0.2 m window turns into curvature) but not over ruts (0.4 m wide) or washouts (0.7 m).
  double smoothing_length = 0.5;
  /// Lower bound on W [m]; at least 2 cells of the height map (0.2 m for the 0.1 m grid). >= 0.
  double min_smoothing_length = 0.2;
  /// Wheel-contact speed where the ground under the contact patch is unknown [m/s]. 0..v_cap.
  double unknown_speed = 1.0;
  /// Use the std field passed to limit() to lower speeds on uncertain ground.
  bool use_uncertainty = false;
  /// |y''| is inflated by uncertainty_k * std(y'') when use_uncertainty is set [-]. >= 0.
  double uncertainty_k = 1.0;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Output of CurvatureSpeedLimiter::limit for n base-path points and W wheels. Per-wheel matrices
/// are n x W (column w = VehicleGeometry::wheels[w]). Speeds are base (vehicle) speeds [m/s],
/// always finite.
struct SpeedLimitResult {
  std::vector<double> s;            ///< Base arc length from the path's first pose [m].
  std::vector<double> x;            ///< World x of the base [m].
  std::vector<double> y;            ///< World y of the base [m].
  std::vector<double> yaw;          ///< Base heading [rad].
  Eigen::MatrixXd wheel_x;          ///< World x of each wheel's contact [m].
  Eigen::MatrixXd wheel_y;          ///< World y of each wheel's contact [m].
  Eigen::MatrixXd wheel_height;     ///< Smoothed ground height under the wheel [m]; NaN unknown.
  Eigen::MatrixXd wheel_slope;      ///< dy/ds along the wheel's path [-]; NaN unknown.
  Eigen::MatrixXd wheel_curvature;  ///< Vertical curvature kappa (signed, + concave up) [1/m].
  Eigen::MatrixXd wheel_v_max;      ///< Each wheel's limit as a base speed [m/s].
  std::vector<double> v_max;        ///< Minimum over the wheels [m/s].
  std::vector<int> limiting_wheel;  ///< Wheel giving v_max, or -1 where the cap applies.
  std::vector<double> profile;      ///< v_max after the decel and accel passes [m/s].
  /// Speed to command at the current position (the path's first pose) [m/s]: the backward-limited
  /// v_max there, i.e. the fastest speed from which every limit ahead can still be met braking at
  /// `decel`. Never above the planner's speed. Equals profile[0] unless a current speed below it
  /// was given (profile[0] is then the current speed, the start of the predicted profile).
  double command = 0.0;
  double window = 0.0;  ///< Smoothing window W actually used [m].
};

/// Curvature-based speed limiter for a fixed vehicle and parameters. It uses the vehicle's
/// wheels (contact points) and contact_length; wheel_width and contact_height do not enter
/// (paths are planar poses and the ground height under each contact is read from the map).
/// limit() is const and keeps no state: safe to call from several threads. It keeps no reference
/// to the path or the height fields.
class CurvatureSpeedLimiter {
 public:
  /// @throws std::invalid_argument for invalid params or vehicle, or ds > window / 2.
  CurvatureSpeedLimiter(const SpeedLimiterParams& params, const VehicleGeometry& vehicle);

  /// Speed limits along `path` (its first pose is the vehicle's current pose) over `ground`.
  /// @param ground any type with a traits::HeightField specialisation (world z [m], NaN unknown).
  /// @param planner_speed the planner's speed [m/s], >= 0: nothing returned exceeds it.
  /// @param current_speed the vehicle's speed now [m/s], >= 0; seeds the forward pass.
  /// @throws std::invalid_argument for an empty or non-finite path or a bad speed.
  /// O(n W (samples per window)); n = path length / ds.
  template <typename HeightFieldT>
  [[nodiscard]] SpeedLimitResult limit(const std::vector<PathPose>& path,
                                       const HeightFieldT& ground,
                                       double planner_speed,
                                       std::optional<double> current_speed = std::nullopt) const {
    traits::require_height_field<HeightFieldT>();
    return compute(path, ground, static_cast<const HeightFieldT*>(nullptr), planner_speed,
                   current_speed);
  }

  /// As above, with a per-cell height std field [m] (another HeightField, NaN = unknown) used
  /// when params.use_uncertainty is set (ignored otherwise).
  template <typename HeightFieldT,
            typename StdFieldT,
            typename = std::enable_if_t<traits::is_height_field_v<StdFieldT>>>
  [[nodiscard]] SpeedLimitResult limit(const std::vector<PathPose>& path,
                                       const HeightFieldT& ground,
                                       const StdFieldT& ground_std,
                                       double planner_speed,
                                       std::optional<double> current_speed = std::nullopt) const {
    traits::require_height_field<HeightFieldT>();
    return compute(path, ground, params_.use_uncertainty ? &ground_std : nullptr, planner_speed,
                   current_speed);
  }

  [[nodiscard]] const SpeedLimiterParams& params() const noexcept { return params_; }
  [[nodiscard]] const VehicleGeometry& vehicle() const noexcept { return vehicle_; }
  /// Smoothing window W [m] (see the file comment).
  [[nodiscard]] double window() const noexcept { return window_; }

 private:
  template <typename HeightFieldT, typename StdFieldT>
  SpeedLimitResult compute(const std::vector<PathPose>& path,
                           const HeightFieldT& ground,
                           const StdFieldT* ground_std,
                           double planner_speed,
                           std::optional<double> current_speed) const;

  SpeedLimiterParams params_;
  VehicleGeometry vehicle_;
  double window_ = 0.0;
};

// ---- implementation ---------------------------------------------------------------------------

inline void SpeedLimiterParams::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("SpeedLimiterParams: ") + name +
                                  " must be finite and > 0, got " + std::to_string(v));
    }
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("SpeedLimiterParams: ") + name +
                                  " must be finite and >= 0, got " + std::to_string(v));
    }
  };
  positive(a_max, "a_max");
  positive(v_cap, "v_cap");
  positive(accel, "accel");
  positive(decel, "decel");
  positive(ds, "ds");
  non_negative(smoothing_length, "smoothing_length");
  non_negative(min_smoothing_length, "min_smoothing_length");
  non_negative(unknown_speed, "unknown_speed");
  if (unknown_speed > v_cap) {
    throw std::invalid_argument("SpeedLimiterParams: unknown_speed must be <= v_cap, got " +
                                std::to_string(unknown_speed) + " > " + std::to_string(v_cap));
  }
  non_negative(uncertainty_k, "uncertainty_k");
}

inline CurvatureSpeedLimiter::CurvatureSpeedLimiter(const SpeedLimiterParams& params,
                                                    const VehicleGeometry& vehicle)
    : params_(params), vehicle_(vehicle) {
  params_.validate();
  vehicle_.validate();
  const double requested =
      params_.smoothing_length > 0.0 ? params_.smoothing_length : vehicle_.contact_length;
  window_ = std::max(requested, params_.min_smoothing_length);
  if (params_.ds > 0.5 * window_) {
    throw std::invalid_argument("SpeedLimiterParams: ds must be <= half the smoothing window (" +
                                std::to_string(0.5 * window_) + " m), got " +
                                std::to_string(params_.ds));
  }
}

template <typename HeightFieldT, typename StdFieldT>
SpeedLimitResult CurvatureSpeedLimiter::compute(const std::vector<PathPose>& path,
                                                const HeightFieldT& ground,
                                                const StdFieldT* ground_std,
                                                double planner_speed,
                                                std::optional<double> current_speed) const {
  if (!(planner_speed >= 0.0) || !std::isfinite(planner_speed)) {
    throw std::invalid_argument(
        "CurvatureSpeedLimiter::limit: planner_speed must be finite and "
        ">= 0");
  }
  if (current_speed && (!(*current_speed >= 0.0) || !std::isfinite(*current_speed))) {
    throw std::invalid_argument(
        "CurvatureSpeedLimiter::limit: current_speed must be finite and "
        ">= 0");
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double cap = std::min(params_.v_cap, planner_speed);
  const ResampledPath base = resample_path(path, params_.ds);
  const std::size_t n = base.s.size();
  const auto num_wheels = static_cast<Eigen::Index>(vehicle_.wheels.size());
  const auto rows = static_cast<Eigen::Index>(n);

  SpeedLimitResult r;
  r.window = window_;
  r.s = base.s;
  r.x.resize(n);
  r.y.resize(n);
  r.yaw.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.x[i] = base.pose[i].position.x();
    r.y[i] = base.pose[i].position.y();
    r.yaw[i] = base.pose[i].yaw;
  }
  r.wheel_x.resize(rows, num_wheels);
  r.wheel_y.resize(rows, num_wheels);
  r.wheel_height.setConstant(rows, num_wheels, nan);
  r.wheel_slope.setConstant(rows, num_wheels, nan);
  r.wheel_curvature.setConstant(rows, num_wheels, nan);
  r.wheel_v_max.setConstant(rows, num_wheels, cap);

  for (Eigen::Index w = 0; w < num_wheels; ++w) {
    const Position2& offset = vehicle_.wheels[static_cast<std::size_t>(w)];
    // Wheel contact at every base sample, and the wheel's own arc length there.
    std::vector<PathPose> track(n);
    std::vector<Position2> track_xy(n);
    for (std::size_t i = 0; i < n; ++i) {
      track_xy[i] = world_point(base.pose[i], offset);
      track[i].position = track_xy[i];
      const auto row = static_cast<Eigen::Index>(i);
      r.wheel_x(row, w) = track_xy[i].x();
      r.wheel_y(row, w) = track_xy[i].y();
    }
    const std::vector<double> s_track = cumulative_arc_length(track_xy);

    // The wheel's path at a fixed step along its own arc length, and the ground under it.
    const ResampledPath wheel = resample_path(track, params_.ds);
    const std::size_t m = wheel.s.size();

    // Context: the fit window (3 sigma) continued straight beyond both ends of the wheel's path,
    // so that the fits at the ends -- the first one is the current position -- stay two-sided
    // (a one-sided quadratic fit is biased by the third derivative). The ground just behind the
    // wheel is what its contact patch covers anyway. Context samples are used only where known.
    const std::size_t pad = m > 1 ? static_cast<std::size_t>(std::ceil(
                                        3.0 * detail::speed_sigma_for_window(window_) / params_.ds))
                                  : 0;
    std::vector<double> fs(m + 2 * pad);
    std::vector<Position2> fp(m + 2 * pad);
    for (std::size_t k = 0; k < m; ++k) {
      fs[pad + k] = wheel.s[k];
      fp[pad + k] = wheel.pose[k].position;
    }
    if (pad > 0) {
      const Position2 d0 = (wheel.pose[1].position - wheel.pose[0].position).normalized();
      const Position2 d1 = (wheel.pose[m - 1].position - wheel.pose[m - 2].position).normalized();
      for (std::size_t j = 1; j <= pad; ++j) {
        const double e = static_cast<double>(j) * params_.ds;
        fs[pad - j] = wheel.s.front() - e;
        fp[pad - j] = wheel.pose.front().position - e * d0;
        fs[pad + m - 1 + j] = wheel.s.back() + e;
        fp[pad + m - 1 + j] = wheel.pose.back().position + e * d1;
      }
    }
    std::vector<double> h(fs.size());
    std::vector<double> h_std;
    for (std::size_t k = 0; k < fs.size(); ++k) h[k] = traits::height(ground, fp[k]);
    if (ground_std != nullptr) {
      h_std.resize(fs.size());
      for (std::size_t k = 0; k < fs.size(); ++k) {
        const double sd = traits::height(*ground_std, fp[k]);
        h_std[k] = sd >= 0.0 ? sd : nan;  // a negative or NaN std marks the ground unknown
      }
    }

    // Wheel-contact speed limit (Eq. 6) at each wheel sample; +inf where nothing limits.
    std::vector<double> v_wheel(m, inf);
    std::vector<double> kappa(m, nan);
    std::vector<double> height(m, nan);
    std::vector<double> slope(m, nan);
    if (m == 1) {  // the wheel does not move along this path: nothing to limit
      if (!std::isfinite(h[0])) v_wheel[0] = params_.unknown_speed;
      height[0] = h[0];
    } else {
      const detail::SpeedProfileFit fit = detail::fit_height_profile(
          fs, h, ground_std != nullptr ? &h_std : nullptr, window_, pad, pad + m);
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t q = pad + k;
        if (!fit.known[q]) {
          v_wheel[k] = params_.unknown_speed;
          continue;
        }
        const double grade = 1.0 + fit.slope[q] * fit.slope[q];
        const double norm = grade * std::sqrt(grade);  // (1 + y'^2)^(3/2)
        kappa[k] = fit.second[q] / norm;
        height[k] = fit.height[q];
        slope[k] = fit.slope[q];
        double second = std::abs(fit.second[q]);
        if (ground_std != nullptr) second += params_.uncertainty_k * fit.second_std[q];
        const double kappa_abs = second / norm;
        if (kappa_abs > 0.0) v_wheel[k] = std::sqrt(params_.a_max / kappa_abs);  // Eq. 6
      }
    }

    // Back to the base samples. Base sample i owns the wheel samples whose arc length lies within
    // half a base step of s_track[i]; its limit is the minimum over them (so no minimum between
    // base samples is lost when the wheel moves faster than the base) and the interpolated value
    // at s_track[i]. Then wheel speed -> base speed: v_base = v_wheel * ds_base / ds_wheel.
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      const double here = s_track[i];
      const double lo = i == 0 ? here : 0.5 * (s_track[i - 1] + here);
      const double hi = i + 1 == n ? here : 0.5 * (here + s_track[i + 1]);
      while (k < m && wheel.s[k] < lo - 1e-9) ++k;
      double v = inf;
      for (std::size_t j = k; j < m && wheel.s[j] <= hi + 1e-9; ++j) v = std::min(v, v_wheel[j]);
      v = std::min(v, detail::speed_interpolate(wheel.s, v_wheel, here));
      r.wheel_height(row, w) = detail::speed_interpolate(wheel.s, height, here);
      r.wheel_slope(row, w) = detail::speed_interpolate(wheel.s, slope, here);
      r.wheel_curvature(row, w) = detail::speed_interpolate(wheel.s, kappa, here);

      double ratio = 1.0;  // d s_wheel / d s_base
      if (n > 1) {
        const std::size_t a = i == 0 ? 0 : i - 1;
        const std::size_t b = i + 1 == n ? n - 1 : i + 1;
        ratio = (s_track[b] - s_track[a]) / (base.s[b] - base.s[a]);
        if (std::abs(ratio - 1.0) < 1e-9) ratio = 1.0;  // straight driving: exact, not 1 +- ulp
      }
      const double v_base = ratio > 1e-9 ? v / ratio : inf;
      r.wheel_v_max(row, w) = std::min(cap, v_base);
    }
  }

  // Combine the wheels, then make the profile achievable.
  r.v_max.assign(n, cap);
  r.limiting_wheel.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    for (Eigen::Index w = 0; w < num_wheels; ++w) {
      if (r.wheel_v_max(row, w) < r.v_max[i]) {
        r.v_max[i] = r.wheel_v_max(row, w);
        r.limiting_wheel[i] = static_cast<int>(w);
      }
    }
  }
  r.profile = r.v_max;
  detail::speed_backward_pass(r.s, r.profile, params_.decel);
  r.command = std::min(planner_speed, r.profile.front());
  detail::speed_forward_pass(r.s, r.profile, params_.accel,
                             current_speed ? *current_speed : r.profile.front());
  return r;
}

}  // namespace undergrowth
