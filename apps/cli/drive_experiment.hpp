// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The closed-loop speed-control experiment of paper 4.2 / 5.2 (Figure 6), as functions that the
/// `undergrowth drive` command and its tests call. Header-only (apps code: depends on the
/// simulator and the core).
///
/// One run drives the simulated vehicle along a fixed route (perfect path following: the base
/// origin is on the route at arc length s, heading along it). Per dynamics step dt:
///   - the longitudinal speed moves towards the commanded speed within the vehicle's own
///     acceleration / braking limits, and s advances by the trapezoidal rule;
///   - each corner's quarter-car (sim/quarter_car.hpp) is driven by the true ground under its
///     wheel: the envelope of a rigid wheel of radius wheel_radius rolling over Field's exact
///     terrain (wheel_road_height), so a wheel spans a rut narrower than itself instead of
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
/// paper's median baseline, built online); control on the true ground (oracle).
///
/// Statistics are weighted by distance travelled (each dt sample by the distance it covers), so a
/// slower run is not credited for the extra time it spends on smooth ground.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/field_simulator.hpp"
#include "sim/quarter_car.hpp"
#include "sim/routes.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_paths.hpp"

namespace undergrowth::cli {

/// Which map, if any, the speed limiter reads.
enum class SpeedControl {
  kConstant,  ///< No control: the planner's speed throughout.
  kProposed,  ///< The online ground estimator's map (paper 3.2), updated from the run's frames.
  kMedian,    ///< Per-cell median of every point the run's frames saw so far (paper 4.1).
  kOracle,    ///< The true ground (Field::ground_height).
};

/// "constant", "proposed", "median", "oracle".
[[nodiscard]] inline const char* to_string(SpeedControl c) noexcept {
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

/// The four runs in the order the experiment reports them.
[[nodiscard]] inline std::vector<SpeedControl> all_speed_controls() {
  return {SpeedControl::kConstant, SpeedControl::kProposed, SpeedControl::kMedian,
          SpeedControl::kOracle};
}

/// Limiter parameters for the drive (see DriveParams::limiter), chosen on the stubble traverse's
/// true ground at the 3 m/s planner speed:
///  - smoothing_length 0.5 m: wider than the 0.2 m default floor, which turns the 0.1 m map's
///    cell-to-cell noise, the 0.27 m seed furrows and the 0.35 m clods into curvature (a 0.6 m
///    wheel rolls over them); narrower than the features that shake the vehicle (ruts 0.44 m
///    wide, the washout 0.7 m).
///  - a_max 6 m/s^2 (wheel contact, Eq. 6): on the true ground the smooth stretches then allow
///    2.5-3 m/s while the ruts and the washout bind at 1.0-1.3 m/s. 4 m/s^2 slows the smooth
///    stretches to ~1.9 m/s as well; 8 m/s^2 barely slows for the ruts.
///  - decel 2 m/s^2 (planning; the vehicle brakes at 3), accel 1 m/s^2.
[[nodiscard]] inline SpeedLimiterParams default_drive_limiter() {
  SpeedLimiterParams p;
  p.a_max = 6.0;
  p.v_cap = 3.0;
  p.accel = 1.0;
  p.decel = 2.0;
  p.ds = 0.05;
  p.smoothing_length = 0.5;
  p.unknown_speed = 3.0;
  return p;
}

/// Parameters of the experiment. SI units. Plain aggregate; validate() checks it.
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
  /// wheel's envelope (wheel_road_height). 0: the contact patch's highest point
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
  void validate() const {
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

  /// The limiter's parameters as used: v_cap = planner_speed.
  [[nodiscard]] SpeedLimiterParams limiter_params() const {
    SpeedLimiterParams l = limiter;
    l.v_cap = planner_speed;
    return l;
  }
};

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

// ---- maps the limiter reads --------------------------------------------------------------

/// The true ground as a height field (the oracle run). Non-owning: the field must outlive it.
struct TrueGround {
  const sim::Field* field = nullptr;
};

/// Per-cell median of every observed point height, maintained online on a fixed world grid: the
/// paper's median baseline as a map a controller can read at any time. insert() appends each point
/// to its cell (O(n)); a cell's median is recomputed only when it is read after new points arrived
/// (O(points in the cell)), so reading the cells along the route ahead stays cheap.
/// Small holes can be filled (fill_radius > 0): value() of a cell without observations is the
/// mean of the medians of the observed cells within fill_radius cells (Chebyshev), the way the
/// proposed map bridges obscured cells; otherwise NaN. Without it, every unobserved cell (the
/// shadowed near wall of a ditch, say) makes the limiter treat the ground under a wheel as
/// unknown. Not thread-safe (reads update the cache).
class OnlineMedianMap {
 public:
  /// @throws std::invalid_argument for an invalid geometry or fill_radius outside [0, 100].
  explicit OnlineMedianMap(const GridGeometry& geometry, int fill_radius = 0)
      : geometry_((geometry.validate(), geometry)),
        fill_radius_(fill_radius),
        heights_(geometry.size()),
        median_(geometry.size(), std::numeric_limits<float>::quiet_NaN()),
        dirty_(geometry.size(), 0) {
    if (fill_radius < 0 || fill_radius > 100) {
      throw std::invalid_argument("OnlineMedianMap: fill_radius must be in [0, 100]");
    }
  }

  /// Adds points in the WORLD frame; non-finite points and points outside the grid are ignored.
  /// Returns how many were added.
  template <typename Source>
  std::size_t insert(const Source& points_world) {
    traits::require_point_source<Source>();
    std::size_t added = 0;
    for (std::size_t i = 0; i < traits::size(points_world); ++i) {
      const Eigen::Vector3d p = traits::point(points_world, i);
      if (!p.allFinite()) continue;
      const std::optional<CellIndex> c = geometry_.cell_of(p.head<2>());
      if (!c) continue;
      const std::size_t k = geometry_.linear_index(*c);
      heights_[k].push_back(static_cast<float>(p.z()));
      dirty_[k] = 1;
      ++added;
    }
    return added;
  }

  /// Median of a cell's observations [m] (mean of the two middle ones for an even count); NaN
  /// for a cell without observations or outside the grid.
  [[nodiscard]] double cell(int row, int col) const {
    if (!geometry_.contains({col, row})) return std::numeric_limits<double>::quiet_NaN();
    const std::size_t k = geometry_.linear_index({col, row});
    if (dirty_[k] != 0) {
      scratch_ = heights_[k];
      const std::size_t mid = scratch_.size() / 2;
      const auto mid_it = scratch_.begin() + static_cast<std::ptrdiff_t>(mid);
      std::nth_element(scratch_.begin(), mid_it, scratch_.end());
      double m = static_cast<double>(*mid_it);
      if (scratch_.size() % 2 == 0) {
        m = 0.5 * (m + static_cast<double>(*std::max_element(scratch_.begin(), mid_it)));
      }
      median_[k] = static_cast<float>(m);
      dirty_[k] = 0;
    }
    return static_cast<double>(median_[k]);
  }

  /// The map's value of a cell [m]: its median, or (without observations) the hole filling
  /// described above; NaN when neither exists or outside the grid.
  [[nodiscard]] double value(int row, int col) const {
    const double m = cell(row, col);
    if (!std::isnan(m) || fill_radius_ == 0 || !geometry_.contains({col, row})) return m;
    double sum = 0.0;
    int count = 0;
    for (int r = std::max(0, row - fill_radius_);
         r <= std::min(geometry_.rows - 1, row + fill_radius_); ++r) {
      for (int c = std::max(0, col - fill_radius_);
           c <= std::min(geometry_.cols - 1, col + fill_radius_); ++c) {
        const double v = cell(r, c);
        if (std::isnan(v)) continue;
        sum += v;
        ++count;
      }
    }
    return count > 0 ? sum / count : std::numeric_limits<double>::quiet_NaN();
  }

  /// Bilinear between cell values (value()) at cell centres, as traits::HeightField<Grid<float>>:
  /// NaN unless the four surrounding cells all have a value.
  [[nodiscard]] double height(const Position2& p) const {
    return bilinear(geometry_, p, [this](int row, int col) { return value(row, col); });
  }

  /// The whole map (value() of every cell).
  [[nodiscard]] Grid<float> grid() const {
    Grid<float> out(geometry_);
    for (int r = 0; r < geometry_.rows; ++r) {
      for (int c = 0; c < geometry_.cols; ++c) out(r, c) = static_cast<float>(value(r, c));
    }
    return out;
  }

  [[nodiscard]] const GridGeometry& geometry() const noexcept { return geometry_; }
  [[nodiscard]] int fill_radius() const noexcept { return fill_radius_; }

 private:
  GridGeometry geometry_;
  int fill_radius_ = 0;
  std::vector<std::vector<float>> heights_;
  mutable std::vector<float> median_;
  mutable std::vector<std::uint8_t> dirty_;
  mutable std::vector<float> scratch_;
};

}  // namespace undergrowth::cli

namespace undergrowth::traits {
template <>
struct HeightField<cli::TrueGround> {
  static double height(const cli::TrueGround& g, const Position2& p) {
    return g.field->ground_height(p.x(), p.y());
  }
};
template <>
struct HeightField<cli::OnlineMedianMap> {
  static double height(const cli::OnlineMedianMap& m, const Position2& p) { return m.height(p); }
};
}  // namespace undergrowth::traits

namespace undergrowth::cli {

namespace detail {

/// The route as the limiter's planned path: poses every `spacing` metres.
inline std::vector<PathPose> plan_poses(const sim::Path& route, double spacing) {
  std::vector<PathPose> plan;
  for (const Eigen::Vector3d& q : route.sample_distance(spacing)) {
    PathPose p;
    p.position = q.head<2>();
    p.yaw = q.z();
    plan.push_back(p);
  }
  return plan;
}

/// World x, y box of the route grown by `margin` [m], on the 0.1 m lattice anchored at 0.
inline GridGeometry route_grid(const sim::Path& route, double margin, double resolution) {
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

inline std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace detail

/// Road height [m] for a quarter-car whose wheel (radius r, contact patch width w) stands at world
/// (x, y) heading `yaw`: the height of the lowest wheel-centre position that clears the ground,
/// minus r -- the rigid-wheel envelope max_d [h(x + d) + sqrt(r^2 - d^2)] - r over |d| <= r along
/// the heading, h the highest of 5 points across the patch width. On flat ground it is the ground;
/// a wheel spanning a rut narrower than its diameter does not drop to the rut's bottom. Sampled
/// every r / 12 along the heading (25 x 5 Field::ground_height calls). r == 0:
/// Field::contact_height.
[[nodiscard]] inline double wheel_road_height(
    const sim::Field& field, double x, double y, double yaw, double radius) {
  if (radius <= 0.0) return field.contact_height(x, y, yaw);
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  const double width = field.vehicle_params().wheel_width;
  constexpr int kAlong = 12;
  double best = -std::numeric_limits<double>::infinity();
  for (int i = -kAlong; i <= kAlong; ++i) {
    const double d = radius * static_cast<double>(i) / kAlong;
    const double lift = std::sqrt(std::max(0.0, radius * radius - d * d)) - radius;
    for (int j = -2; j <= 2; ++j) {
      const double across = 0.25 * width * static_cast<double>(j);
      best = std::max(best,
                      field.ground_height(x + c * d - s * across, y + s * d + c * across) + lift);
    }
  }
  return best;
}

/// The map grid used by the median run: the route's box grown by 4 m (everything the wheels and
/// the limiter's smoothing window can reach), 0.1 m cells on the estimator's lattice.
[[nodiscard]] inline GridGeometry median_map_geometry(const sim::Path& route) {
  return detail::route_grid(route, 4.0, 0.1);
}

/// Drives one run along `route` over `field` (see the file comment).
/// @param seed keys the stereo frames' randomness (frame k of a run: mix(seed, control, k)) and
///        the estimator's sampler.
/// @param progress called now and then with the distance covered [m]; may be empty.
/// @throws std::invalid_argument for invalid params; std::runtime_error when the vehicle stalls.
inline DriveRun simulate_drive(const sim::Field& field,
                               const sim::Path& route,
                               SpeedControl control,
                               const DriveParams& params,
                               std::uint64_t seed,
                               const std::function<void(double)>& progress = {}) {
  params.validate();
  const double length = route.length();
  if (!(length > 0.0)) throw std::invalid_argument("simulate_drive: the route has zero length");
  using Clock = std::chrono::steady_clock;

  const sim::VehicleParams& vehicle = field.vehicle_params();
  std::vector<Position2> wheels(vehicle.wheels.begin(), vehicle.wheels.end());
  Position2 ins = Position2::Zero();
  for (const Position2& w : wheels) ins += w;
  ins /= static_cast<double>(wheels.size());
  if (params.ins) ins = *params.ins;
  sim::VehicleVerticalDynamics dynamics(wheels, ins, params.suspension);

  WheelLayout layout;
  layout.contact_points = wheels;
  layout.contact_length = vehicle.contact_length;
  const CurvatureSpeedLimiter limiter(params.limiter_params(), layout);
  const std::vector<PathPose> plan = detail::plan_poses(route, params.plan_spacing);

  // The run's map.
  const bool sensing = control == SpeedControl::kProposed || control == SpeedControl::kMedian;
  std::optional<OnlineGroundEstimator<>> estimator;
  std::optional<OnlineMedianMap> median;
  if (control == SpeedControl::kProposed) {
    VehicleGeometry geometry;
    geometry.wheels = vehicle.wheels;
    geometry.wheel_width = vehicle.wheel_width;
    geometry.contact_length = vehicle.contact_length;
    EstimatorParams ep = params.estimator;
    ep.grid.threads = 1;
    ep.grid.seed = detail::mix_seed(seed, 17);
    estimator.emplace(geometry, ep);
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
      out[i] = wheel_road_height(field, q.x() + c * w.x() - sn * w.y(),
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
          field.sense(T_world_sensor,
                      detail::mix_seed(detail::mix_seed(seed, static_cast<std::uint64_t>(control)),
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

// ---- hazards and statistics ---------------------------------------------------------------

/// A stretch of the route [s0, s1] around one kind of hazard.
struct HazardInterval {
  std::string kind;    ///< "rut", "cross_track", "ditch".
  double s0 = 0.0;     ///< [m]
  double s1 = 0.0;     ///< [m]
  double depth = 0.0;  ///< Deepest point of the merged hazards [m].
};

/// Each hazard (where a wheel path enters a feature, Field::hazards_along) as the stretch
/// [s - before, s + after] of the base's arc length, clipped to [0, length]; overlapping
/// stretches of the same kind are merged. `after` covers the wheel crossing the feature and the
/// body's response (a ~1.7 Hz heave mode damped at 0.4 rings for ~0.6 s). Sorted by s0.
[[nodiscard]] inline std::vector<HazardInterval> hazard_intervals(
    const std::vector<sim::Hazard>& hazards,
    double length,
    double before = 0.3,
    double after = 2.0) {
  std::vector<HazardInterval> out;
  std::vector<sim::Hazard> sorted = hazards;
  std::sort(sorted.begin(), sorted.end(),
            [](const sim::Hazard& a, const sim::Hazard& b) { return a.s < b.s; });
  for (const sim::Hazard& h : sorted) {
    const double s0 = std::max(0.0, h.s - before);
    const double s1 = std::min(length, h.s + after);
    bool merged = false;
    for (auto it = out.rbegin(); it != out.rend(); ++it) {
      if (it->kind == h.kind && s0 <= it->s1) {
        it->s1 = std::max(it->s1, s1);
        it->depth = std::max(it->depth, h.depth);
        merged = true;
        break;
      }
    }
    if (!merged) out.push_back({h.kind, s0, s1, h.depth});
  }
  std::sort(out.begin(), out.end(),
            [](const HazardInterval& a, const HazardInterval& b) { return a.s0 < b.s0; });
  return out;
}

/// |vertical acceleration| over part of a run.
struct AccelerationStats {
  double peak = 0.0;       ///< Largest |a| [m/s^2]; NaN when no sample is selected.
  double p95 = 0.0;        ///< 95th percentile of |a|, weighted by distance [m/s^2]; NaN if none.
  double rms = 0.0;        ///< Distance-weighted RMS of a [m/s^2].
  double distance = 0.0;   ///< Distance covered by the selected samples [m].
  double time = 0.0;       ///< Time spent in them [s].
  double min_speed = 0.0;  ///< Lowest speed among them [m/s].
};

/// Statistics of the samples whose distance lies in any of `stretches` ([s0, s1] pairs); an
/// empty list selects the whole run. Each sample i >= 1 is weighted by the distance covered in
/// the step that ends at it.
[[nodiscard]] inline AccelerationStats acceleration_stats(
    const DriveRun& run, const std::vector<std::pair<double, double>>& stretches = {}) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<double, double>> values;  // (|a|, weight)
  AccelerationStats st;
  st.min_speed = std::numeric_limits<double>::infinity();
  double sum_sq = 0.0;
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const DriveSample& p = run.samples[i];
    bool in = stretches.empty();
    for (const auto& [s0, s1] : stretches) in = in || (p.distance >= s0 && p.distance <= s1);
    if (!in) continue;
    const double w = p.distance - run.samples[i - 1].distance;
    const double a = std::abs(p.acceleration);
    values.emplace_back(a, w);
    st.peak = std::max(st.peak, a);
    st.distance += w;
    st.time += p.time - run.samples[i - 1].time;
    st.min_speed = std::min(st.min_speed, p.speed);
    sum_sq += w * a * a;
  }
  if (values.empty()) return {nan, nan, nan, 0.0, 0.0, nan};
  st.rms = st.distance > 0.0 ? std::sqrt(sum_sq / st.distance) : nan;
  std::sort(values.begin(), values.end());
  const double target = 0.95 * st.distance;
  double cumulative = 0.0;
  st.p95 = values.back().first;
  for (const auto& [a, w] : values) {
    cumulative += w;
    if (cumulative >= target) {
      st.p95 = a;
      break;
    }
  }
  return st;
}

/// The stretches of `intervals` of one kind, for acceleration_stats.
[[nodiscard]] inline std::vector<std::pair<double, double>> stretches_of(
    const std::vector<HazardInterval>& intervals, const std::string& kind) {
  std::vector<std::pair<double, double>> out;
  for (const HazardInterval& h : intervals) {
    if (h.kind == kind) out.emplace_back(h.s0, h.s1);
  }
  return out;
}

/// A run resampled on distance bins of `spacing` metres (for figures and JSON): bin k covers
/// [k spacing, (k + 1) spacing) of arc length; empty bins (none when spacing exceeds the distance
/// of one dynamics step) are left out.
struct DecimatedRun {
  std::vector<double> distance;      ///< Bin centre [m].
  std::vector<double> time;          ///< Time of the bin's first sample [s].
  std::vector<double> speed;         ///< Mean speed in the bin [m/s].
  std::vector<double> command;       ///< Lowest command in force in the bin [m/s].
  std::vector<double> acceleration;  ///< Signed acceleration of largest magnitude in the bin.
  std::vector<double> max_abs_acceleration;  ///< Largest |a| in the bin [m/s^2].
};

/// @throws std::invalid_argument for spacing <= 0.
[[nodiscard]] inline DecimatedRun decimate(const DriveRun& run, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) {
    throw std::invalid_argument("decimate: spacing must be finite and > 0");
  }
  DecimatedRun out;
  long bin = -1;
  double speed_sum = 0.0;
  std::size_t count = 0;
  const auto flush = [&]() {
    if (count > 0) out.speed.push_back(speed_sum / static_cast<double>(count));
  };
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const DriveSample& p = run.samples[i];
    const auto b = static_cast<long>(std::floor(p.distance / spacing));
    if (b != bin) {
      flush();
      bin = b;
      speed_sum = 0.0;
      count = 0;
      out.distance.push_back((static_cast<double>(b) + 0.5) * spacing);
      out.time.push_back(p.time);
      out.command.push_back(p.command);
      out.acceleration.push_back(p.acceleration);
      out.max_abs_acceleration.push_back(std::abs(p.acceleration));
    }
    speed_sum += p.speed;
    ++count;
    out.command.back() = std::min(out.command.back(), p.command);
    if (std::abs(p.acceleration) > out.max_abs_acceleration.back()) {
      out.max_abs_acceleration.back() = std::abs(p.acceleration);
      out.acceleration.back() = p.acceleration;
    }
  }
  flush();
  return out;
}

/// Runs `controls` on up to `threads` worker threads (each run is independent; the results do
/// not depend on the thread count). `progress` receives (distance covered summed over the runs,
/// total distance) and is called under a lock.
/// @throws whatever a run throws (the first failure, after all workers stopped).
inline std::vector<DriveRun> run_drive_experiment(
    const sim::Field& field,
    const sim::Path& route,
    const std::vector<SpeedControl>& controls,
    const DriveParams& params,
    std::uint64_t seed,
    int threads = 2,
    const std::function<void(double, double)>& progress = {}) {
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
  const auto worker = [&]() {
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
  };
  const auto n = std::min<std::size_t>(static_cast<std::size_t>(threads), controls.size());
  std::vector<std::thread> pool;
  for (std::size_t k = 1; k < n; ++k) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return runs;
}

}  // namespace undergrowth::cli
