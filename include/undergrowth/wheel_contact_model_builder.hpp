// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// WheelContactModelBuilder: learns the height model M(dz) from wheel contacts (paper section
/// 3.1). Points observed ahead of the wheels are tracked in the world frame until a wheel's
/// contact patch passes over them; the ground height there is then known mechanically, and
/// dz = z_point - z_contact goes into the model. Points that fall behind the vehicle (or drift far
/// outside the wheel corridors) without being driven over are discarded, and the model's counts
/// are forgotten exponentially with time so it follows changes of vegetation.
///
/// Frames: world z up. Base frame x forward, y left, z up; the wheels touch the ground on its
/// plane z = vehicle.contact_height (0: origin on the ground). Internally every base pose becomes
/// the contact frame (VehicleGeometry::contact_pose: the base frame moved along its z onto that
/// plane), so a base origin 0.3 m above the ground with contact_height -0.3 learns exactly what
/// a base on the ground does. z_contact of a point is the world z of the contact plane at the
/// point's world x, y, so dz is the point's height above the contact plane measured along world
/// z; the point is under a patch when the foot of that vertical (on the plane) lies inside the
/// patch rectangle (see vehicle.hpp).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/detail/random.hpp"
#include "undergrowth/traits/height_model.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_checked_error.hpp"

namespace undergrowth {

/// Parameters of WheelContactModelBuilder. Lengths [m], times [s].
struct ModelBuilderParams {
  /// Hard bound on the number of tracked points (memory: about 37 bytes per point, see
  /// WheelContactModelBuilder). When full, new points only replace tracked ones in their cell.
  std::size_t max_tracked_points = 100000;
  /// Side of the world-aligned cells of the spatial hash that stores tracked points. > 0.
  double cell_size = 0.05;
  /// At most this many points per hash cell; beyond it the cell keeps a uniform random subset
  /// (reservoir sampling) of every point offered to it, so the subsample is unbiased in height.
  std::size_t max_points_per_cell = 16;
  /// A point is tracked when it lies in a wheel's corridor ahead: within wheel_width / 2 +
  /// corridor_margin of the wheel's line (base y) ...
  double corridor_margin = 0.05;
  /// ... and at most this far ahead of the frontmost patch (farther points are seen again later).
  double look_ahead = 10.0;
  /// Points closer than this to a wheel's current patch are not tracked (they may be the tyre).
  double wheel_clearance = 0.1;
  /// Points farther than this above or below the current contact plane are not tracked.
  double height_band = 3.0;
  /// Tracked points this far behind the rear edge of the rearmost patch are dropped.
  double drop_behind_margin = 0.1;
  /// Tracked points that drift (by turning) this far laterally outside every corridor, or this far
  /// beyond the look-ahead, are dropped.
  double retain_margin = 0.5;
  /// Half-life of the model's counts [s]: each update multiplies them by 0.5^(dt / half_life).
  /// +infinity disables forgetting. > 0.
  double forgetting_half_life = 30.0;
  /// The forgetting clock runs only while the vehicle moves (some wheel moved at least
  /// stationary_distance since the previous update): standing still brings no new samples, so it
  /// must not wash out the model either. true: forget with wall time regardless.
  bool forget_when_stationary = false;
  /// [m] >= 0, see forget_when_stationary.
  double stationary_distance = 1e-3;
  /// Between two updates each patch is swept along the motion (the interpolated poses lie at most
  /// half a patch length apart), unless a wheel moved farther than this: then the move is taken
  /// as a jump (relocalisation) and only the current patches apply. > 0.
  double max_sweep_distance = 5.0;
  /// Seed of the reservoir subsampling (results are deterministic for a given seed).
  std::uint64_t seed = 0;
  /// [m] >= 0; 0: off (the paper's samples: against the contact plane alone). Used when update()
  /// is given the ground map's heights. A tyre rests on the mean height of the ground under its
  /// patch, while each point's own ground lies above or below that mean by the soil's relief
  /// within the patch (clods, a rut's wall), which the samples would otherwise learn as spread.
  /// So the samples of one wheel at one swept pose are each shifted by the map's height at the
  /// point less the mean of the map's heights at that batch's points (before the cap the shifts
  /// sum to zero: the level stays the tyre's), each shift capped at +-relief_cap (a map cell
  /// that is wrong, e.g. under a canopy, moves its sample by at most this). Default 0.1 m: the
  /// few centimetres of clods and rut walls within a patch pass; 0.05, 0.1 and 0.2 m were
  /// within 2 % of each other over the evaluate matrix but for one grass field (docs/method.md).
  double relief_cap = 0.1;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    const auto require = [](bool ok, const char* what) {
      if (!ok) throw std::invalid_argument(std::string("ModelBuilderParams.") + what);
    };
    const auto in = [](double v, double lo, double hi) {
      return v >= lo && v <= hi;  // false for NaN
    };
    require(max_tracked_points >= 1 && max_tracked_points <= 10000000,
            "max_tracked_points must be in [1, 1e7]");
    require(in(cell_size, 1e-3, 100.0), "cell_size must be in [0.001, 100]");
    require(max_points_per_cell >= 1 && max_points_per_cell <= 1000000,
            "max_points_per_cell must be in [1, 1e6]");
    require(in(corridor_margin, 0.0, 100.0), "corridor_margin must be in [0, 100]");
    require(look_ahead > 0.0 && look_ahead <= 1000.0, "look_ahead must be in (0, 1000]");
    require(in(wheel_clearance, 0.0, 100.0), "wheel_clearance must be in [0, 100]");
    require(height_band > 0.0 && height_band <= 1000.0, "height_band must be in (0, 1000]");
    require(in(drop_behind_margin, 0.0, 1000.0), "drop_behind_margin must be in [0, 1000]");
    require(in(retain_margin, 0.0, 1000.0), "retain_margin must be in [0, 1000]");
    require(forgetting_half_life > 0.0, "forgetting_half_life must be > 0 (+inf: never forget)");
    require(in(stationary_distance, 0.0, 1000.0), "stationary_distance must be in [0, 1000]");
    require(max_sweep_distance > 0.0 && max_sweep_distance <= 1e4,
            "max_sweep_distance must be in (0, 1e4]");
    require(in(relief_cap, 0.0, 10.0), "relief_cap must be in [0, 10]");
  }
};

/// Builds the height model from wheel contacts (paper section 3.1).
///
/// `Model` is a learnable model (traits/height_model.hpp): `add_samples(dz, weights)` (two
/// std::vector<double>, returning the number of samples used) and `decay(double factor)` with
/// factor in (0, 1] (HeightModel has both). update() hands it each update's samples as one batch,
/// in the order they were found.
///
/// Memory: at most params.max_tracked_points points whatever the drive, and in practice at most
/// max_points_per_cell points per hash cell of the wheel corridors. Measured: about 37 bytes per
/// tracked point all included (a 32-byte point plus its share of the cell and hash table), so at
/// most about 4 MB for the default cap of 100,000; with example_vehicle() and the defaults the
/// corridors saturate at about 55,000 points (2 MB) even at 200,000 points per frame. Cost:
/// track() is O(points in) with one hash look-up per point inside a corridor; update() is
/// O(tracked cells + points under the swept patches).
/// Not thread-safe; one builder per vehicle.
template <typename Model>
class WheelContactModelBuilder {
  static_assert(traits::is_learnable_model_v<Model>,
                "WheelContactModelBuilder<Model>: Model must provide add_samples(const "
                "std::vector<double>& dz, const std::vector<double>& weights) returning the "
                "number of samples used, and decay(double factor), as HeightModel does");

 public:
  /// @throws std::invalid_argument for an invalid vehicle or params.
  WheelContactModelBuilder(const VehicleGeometry& vehicle, const ModelBuilderParams& params)
      : vehicle_(vehicle), params_(params) {
    vehicle_.validate();
    params_.validate();
    rear_limit_ = vehicle_.rear_x() - 0.5 * vehicle_.contact_length;
    front_limit_ = vehicle_.front_x() + 0.5 * vehicle_.contact_length + params_.look_ahead;
    check_delay_ = vehicle_.front_x() - vehicle_.rear_x() + vehicle_.contact_length;
    for (const Position2& w : vehicle_.wheels) wheel_y_.push_back(w.y());
    lateral_keep_ = 0.5 * vehicle_.wheel_width + params_.corridor_margin + params_.retain_margin;
  }

  [[nodiscard]] const VehicleGeometry& vehicle() const noexcept { return vehicle_; }
  [[nodiscard]] const ModelBuilderParams& params() const noexcept { return params_; }
  /// Points currently tracked (<= params().max_tracked_points).
  [[nodiscard]] std::size_t tracked() const noexcept { return tracked_; }
  /// Non-empty hash cells (<= tracked()).
  [[nodiscard]] std::size_t tracked_cells() const noexcept { return cells_.size(); }
  /// Samples added to a model since construction.
  [[nodiscard]] std::size_t samples_added() const noexcept { return samples_added_; }
  /// The map's error at the wheels, from every update() given a map (forgotten as the model).
  [[nodiscard]] const WheelCheckedError& map_error() const noexcept { return map_error_; }
  /// How far the wheels travel before the map is checked where a patch passed [m]: the length
  /// of the vehicle over its patches (rearmost patch's rear edge to frontmost's front edge), so
  /// every wheel has passed the place and the model has learned from it first (the map behind
  /// the wheels follows the model as it changes; checked sooner, a map that is about to be
  /// corrected would be scored).
  [[nodiscard]] double check_delay() const noexcept { return check_delay_; }
  /// Bytes held by the tracked points and the hash table (capacities included; the node size is
  /// estimated as the key, the cell and two pointers).
  [[nodiscard]] std::size_t memory_bytes() const noexcept {
    std::size_t total = cells_.bucket_count() * sizeof(void*) +
                        cells_.size() * (sizeof(std::uint64_t) + sizeof(Cell) + 2 * sizeof(void*));
    for (const auto& kv : cells_) total += kv.second.points.capacity() * sizeof(TrackedPoint);
    return total;
  }

  /// Forgets every tracked point and the previous pose and time (the model is not touched).
  void clear() {
    cells_.clear();
    tracked_ = 0;
    has_previous_ = false;
  }

  /// Offers WORLD-frame points seen at base pose `T_world_base`; keeps those in a wheel corridor
  /// ahead (see ModelBuilderParams), subsampled per hash cell. Non-finite points, points of weight
  /// <= 0 and, when the vehicle is tipped more than 60 degrees, every point are skipped.
  /// @return the number of points offered to the store (kept or competing for a cell's reservoir).
  template <typename Source>
  std::size_t track(const Source& world_points, const Pose3& T_world_base) {
    traits::require_point_source<Source>();
    const ContactPlane plane(vehicle_.contact_pose(T_world_base));
    if (!plane.valid) return 0;
    const double half_w = 0.5 * vehicle_.wheel_width;
    const double half_l = 0.5 * vehicle_.contact_length;
    std::size_t offered = 0;
    const std::size_t n = traits::size(world_points);
    for (std::size_t i = 0; i < n; ++i) {
      const Position3 p = traits::point(world_points, i);
      if (!p.allFinite()) continue;
      const double w = traits::weight(world_points, i);
      if (!(w > 0.0) || !std::isfinite(w)) continue;
      const double z_contact = plane.z_at(p);
      if (!(std::abs(p.z() - z_contact) <= params_.height_band)) continue;
      const Position2 q = plane.foot_in_base(p);
      if (q.x() > front_limit_) continue;
      bool in_corridor = false;
      bool near_wheel = false;
      for (const Position2& wheel : vehicle_.wheels) {
        const double dy = std::abs(q.y() - wheel.y());
        const double dx = q.x() - wheel.x();
        if (dy <= half_w + params_.corridor_margin && dx >= half_l + params_.wheel_clearance) {
          in_corridor = true;
        }
        if (dy <= half_w + params_.wheel_clearance &&
            std::abs(dx) <= half_l + params_.wheel_clearance) {
          near_wheel = true;
        }
      }
      if (!in_corridor || near_wheel) continue;
      if (insert(p, w)) ++offered;
    }
    return offered;
  }

  /// The ground map's height [m] at a world x, y; NaN where the map has none.
  using MapHeight = std::function<double(const Position2&)>;

  /// Moves the vehicle to `T_world_base` at `time` [s] and learns from the wheels:
  /// 1. forgets: model.decay(0.5^(dt / half_life)) for the time since the previous update
  ///    (nothing on the first update, when time did not advance, or, unless
  ///    params.forget_when_stationary, when no wheel moved params.stationary_distance);
  /// 2. every tracked point under a contact patch anywhere along the motion from the previous
  ///    pose to this one (patches swept through interpolated poses at most half a patch length
  ///    apart) is dropped, and its z_point - z_contact with its weight goes to the model (one
  ///    model.add_samples() call for the whole update, in the order found);
  /// 3. points behind the rearmost patch or far outside the corridors are dropped.
  /// @return the number of samples the model accepted.
  /// @throws std::invalid_argument for a non-finite time or pose.
  std::size_t update(const Pose3& T_world_base, double time, Model& model) {
    return update(T_world_base, time, model, MapHeight{});
  }

  /// update() with the ground map's heights: with a non-empty `map_height`, each patch (one
  /// wheel at one swept pose) with at least three points where the map has a height checks the
  /// map (map_error()) once the vehicle has travelled check_delay() since, and with
  /// relief_cap > 0 (ModelBuilderParams::relief_cap) its samples
  /// are corrected for the map's relief within the patch; samples whose point has no map height
  /// (NaN) are not shifted, and a batch with fewer than two such points is left as it is.
  std::size_t update(const Pose3& T_world_base,
                     double time,
                     Model& model,
                     const MapHeight& map_height) {
    if (!std::isfinite(time)) {
      throw std::invalid_argument("WheelContactModelBuilder::update: time must be finite");
    }
    if (!T_world_base.matrix().allFinite()) {
      throw std::invalid_argument("WheelContactModelBuilder::update: pose must be finite");
    }
    const Pose3 T_world_contact = vehicle_.contact_pose(T_world_base);
    const double moved = has_previous_ ? wheel_displacement(T_world_contact) : 0.0;
    const bool moving = params_.forget_when_stationary || moved >= params_.stationary_distance;
    if (has_previous_ && time > previous_time_ && moving &&
        std::isfinite(params_.forgetting_half_life)) {
      const double factor = std::exp2(-(time - previous_time_) / params_.forgetting_half_life);
      const double kept = std::max(factor, 1e-12);  // 1e-12: forgotten, yet still a valid factor
      model.decay(kept);
      map_error_.decay(kept);
    }
    batch_dz_.clear();
    batch_w_.clear();
    odometer_ += moved;
    if (map_height) run_checks(map_height);
    const MapHeight* map = map_height ? &map_height : nullptr;
    for (const Pose3& pose : sweep_poses(T_world_contact, moved)) {
      consume_under_patches(pose, map);
    }
    const std::size_t added =
        batch_dz_.empty() ? 0 : static_cast<std::size_t>(model.add_samples(batch_dz_, batch_w_));
    drop_outside(T_world_contact);
    if (!has_previous_ || time > previous_time_) previous_time_ = time;
    previous_pose_ = T_world_contact;
    has_previous_ = true;
    samples_added_ += added;
    return added;
  }

 private:
  struct TrackedPoint {
    Position3 p;  ///< World frame [m].
    double w;     ///< Weight from the point source.
  };
  struct Cell {
    double centre_x = 0.0;  ///< World x, y of the cell's centre [m].
    double centre_y = 0.0;
    std::vector<TrackedPoint> points;
    std::uint64_t seen = 0;  ///< Points ever offered to this cell (the reservoir's stream length).
  };
  struct KeyHash {
    std::size_t operator()(std::uint64_t k) const noexcept {
      return static_cast<std::size_t>(detail::mix64(k));
    }
  };

  /// The contact frame's z = 0 plane at one pose, and the vertical projection onto it. The foot's
  /// base x, y is an affine function of the point's world x, y (the plane's z is), precomputed
  /// as a 2x2 matrix so the per-point work is a few scalar operations.
  struct ContactPlane {
    explicit ContactPlane(const Pose3& T_world_contact) {
      const Eigen::Matrix3d R = T_world_contact.linear();
      tx = T_world_contact.translation().x();
      ty = T_world_contact.translation().y();
      tz = T_world_contact.translation().z();
      nz = R(2, 2);
      valid = nz > 0.5;  // tipped less than 60 degrees
      if (!valid) return;
      gx = -R(0, 2) / nz;  // the plane's world slopes dz/dx, dz/dy
      gy = -R(1, 2) / nz;
      // q = R^T (foot - t) with foot - t = (dx, dy, gx dx + gy dy).
      m00 = R(0, 0) + R(2, 0) * gx;
      m01 = R(1, 0) + R(2, 0) * gy;
      m10 = R(0, 1) + R(2, 1) * gx;
      m11 = R(1, 1) + R(2, 1) * gy;
    }
    /// World z of the plane at p's world x, y.
    [[nodiscard]] double z_at(const Position3& p) const {
      return tz + gx * (p.x() - tx) + gy * (p.y() - ty);
    }
    /// Contact-frame (= base-frame) x, y of the foot of p's vertical on the plane.
    [[nodiscard]] Position2 foot_in_base(const Position3& p) const {
      const double dx = p.x() - tx;
      const double dy = p.y() - ty;
      return {m00 * dx + m01 * dy, m10 * dx + m11 * dy};
    }
    double tx = 0.0, ty = 0.0, tz = 0.0;  ///< Contact frame origin in the world [m].
    double nz = 1.0;                      ///< World z of the base z axis.
    double gx = 0.0, gy = 0.0;            ///< Plane slopes along world x, y.
    double m00 = 1.0, m01 = 0.0, m10 = 0.0, m11 = 1.0;
    bool valid = false;
  };

  [[nodiscard]] std::int64_t cell_coord(double v) const {
    return static_cast<std::int64_t>(std::floor(v / params_.cell_size));
  }
  [[nodiscard]] static std::uint64_t key_of(std::int64_t cx, std::int64_t cy) noexcept {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(cx)) << 32U) |
           static_cast<std::uint64_t>(static_cast<std::uint32_t>(cy));
  }
  [[nodiscard]] bool in_key_range(double x, double y) const {
    constexpr double kLimit = 2.0e9;  // cell coordinates must fit in 32 bits
    return std::abs(x / params_.cell_size) < kLimit && std::abs(y / params_.cell_size) < kLimit;
  }

  /// Reservoir insert into p's cell; false when the store is full and p's cell does not exist.
  bool insert(const Position3& p, double w) {
    if (!in_key_range(p.x(), p.y())) return false;
    const std::uint64_t key = key_of(cell_coord(p.x()), cell_coord(p.y()));
    auto it = cells_.find(key);
    if (it == cells_.end()) {
      if (tracked_ >= params_.max_tracked_points) return false;
      const auto cx = static_cast<double>(cell_coord(p.x()));
      const auto cy = static_cast<double>(cell_coord(p.y()));
      Cell fresh;
      fresh.centre_x = (cx + 0.5) * params_.cell_size;
      fresh.centre_y = (cy + 0.5) * params_.cell_size;
      it = cells_.emplace(key, std::move(fresh)).first;
    }
    Cell& cell = it->second;
    ++cell.seen;
    if (cell.points.size() < params_.max_points_per_cell && tracked_ < params_.max_tracked_points) {
      cell.points.push_back({p, w});
      ++tracked_;
      return true;
    }
    // Algorithm R: the new point replaces a uniformly chosen slot with probability size / seen.
    const std::uint64_t r = detail::mix64(params_.seed ^ detail::mix64(key ^ (cell.seen << 1U)));
    const std::uint64_t j = r % cell.seen;
    if (j < cell.points.size()) cell.points[static_cast<std::size_t>(j)] = {p, w};
    return true;
  }

  /// Largest displacement of a wheel's contact point since the previous update [m].
  [[nodiscard]] double wheel_displacement(const Pose3& T_world_contact) const {
    double moved = 0.0;
    for (const Position2& w : vehicle_.wheels) {
      const Eigen::Vector3d c(w.x(), w.y(), 0.0);  // contact frame
      const Position3 a = previous_pose_ * c;
      const Position3 b = T_world_contact * c;
      moved = std::max(moved, (b - a).norm());
    }
    return moved;
  }

  /// Contact-frame poses along the motion since the previous update (`moved`:
  /// wheel_displacement()), the current one last.
  std::vector<Pose3> sweep_poses(const Pose3& T_world_contact, double moved) const {
    std::vector<Pose3> poses;
    if (has_previous_) {
      if (moved <= params_.max_sweep_distance) {
        const double step = 0.5 * vehicle_.contact_length;
        const auto n = static_cast<int>(std::ceil(moved / step));
        const Eigen::Quaterniond q0(previous_pose_.linear());
        const Eigen::Quaterniond q1(T_world_contact.linear());
        const Position3 t0 = previous_pose_.translation();
        const Position3 t1 = T_world_contact.translation();
        for (int k = 0; k < n; ++k) {  // k = 0 is the previous pose (points tracked since then)
          const double s = static_cast<double>(k) / static_cast<double>(n);
          Pose3 pose = Pose3::Identity();
          pose.linear() = q0.slerp(s, q1).toRotationMatrix();
          pose.translation() = (1.0 - s) * t0 + s * t1;
          poses.push_back(pose);
        }
      }
    }
    poses.push_back(T_world_contact);
    return poses;
  }

  /// Drops the tracked points under every wheel's patch at `pose`, appending their samples to
  /// batch_dz_ / batch_w_; with `map_height` (if not null) each wheel's patch checks the map and,
  /// with relief_cap > 0, its samples are corrected for the map's relief.
  void consume_under_patches(const Pose3& pose, const MapHeight* map_height) {
    const ContactPlane plane(pose);
    if (!plane.valid || cells_.empty()) return;
    const double half_w = 0.5 * vehicle_.wheel_width;
    const double half_l = 0.5 * vehicle_.contact_length;
    for (const Position2& wheel : vehicle_.wheels) {
      const std::size_t batch_begin = batch_dz_.size();
      map_z_.clear();
      point_z_.clear();
      point_xy_.clear();
      // World x, y bounding box of the patch (the plane's vertical projection keeps x, y).
      Position2 lo = Position2::Constant(std::numeric_limits<double>::infinity());
      Position2 hi = -lo;
      for (const double sx : {-1.0, 1.0}) {
        for (const double sy : {-1.0, 1.0}) {
          const Eigen::Vector3d corner(wheel.x() + sx * half_l, wheel.y() + sy * half_w, 0.0);
          const Position3 c = pose * corner;
          lo = lo.cwiseMin(c.head<2>());
          hi = hi.cwiseMax(c.head<2>());
        }
      }
      if (!in_key_range(lo.x(), lo.y()) || !in_key_range(hi.x(), hi.y())) continue;
      for (std::int64_t cx = cell_coord(lo.x()); cx <= cell_coord(hi.x()); ++cx) {
        for (std::int64_t cy = cell_coord(lo.y()); cy <= cell_coord(hi.y()); ++cy) {
          const auto it = cells_.find(key_of(cx, cy));
          if (it == cells_.end()) continue;
          std::vector<TrackedPoint>& pts = it->second.points;
          for (std::size_t i = 0; i < pts.size();) {
            const double z_contact = plane.z_at(pts[i].p);
            const Position2 q = plane.foot_in_base(pts[i].p);
            if (std::abs(q.x() - wheel.x()) <= half_l && std::abs(q.y() - wheel.y()) <= half_w) {
              batch_dz_.push_back(pts[i].p.z() - z_contact);
              batch_w_.push_back(pts[i].w);
              if (map_height != nullptr) {
                point_xy_.emplace_back(pts[i].p.x(), pts[i].p.y());
                map_z_.push_back((*map_height)(Position2(pts[i].p.x(), pts[i].p.y())));
                point_z_.push_back(pts[i].p.z());
              }
              pts[i] = pts.back();
              pts.pop_back();
              --tracked_;
            } else {
              ++i;
            }
          }
          if (pts.empty()) cells_.erase(it);
        }
      }
      if (map_height != nullptr) {
        queue_check(batch_begin);
        if (params_.relief_cap > 0.0) correct_relief(batch_begin);
      }
    }
  }

  /// Queues the check of the map (WheelCheckedError) by the batch from batch_begin on (one
  /// wheel at one pose; map_z_ and point_z_ / point_xy_ hold each sample's map height and its
  /// point): its points where the map has a height, if at least three.
  void queue_check(std::size_t batch_begin) {
    PendingCheck c;
    c.odometer = odometer_;
    for (std::size_t k = 0; k < map_z_.size(); ++k) {
      if (!std::isfinite(map_z_[k])) continue;
      c.xy.push_back(point_xy_[k]);
      c.point_z.push_back(point_z_[k]);
      c.contact_z.push_back(point_z_[k] - batch_dz_[batch_begin + k]);
    }
    if (c.xy.size() >= 3) pending_checks_.push_back(std::move(c));
  }

  /// Checks the map with every queued patch whose wheel has travelled check_delay() since: the
  /// mean of map - contact and the median of point - map over its points where the map has a
  /// height, if at least three.
  void run_checks(const MapHeight& map_height) {
    while (!pending_checks_.empty() &&
           odometer_ - pending_checks_.front().odometer >= check_delay()) {
      const PendingCheck& c = pending_checks_.front();
      double error_sum = 0.0;
      depth_.clear();
      for (std::size_t k = 0; k < c.xy.size(); ++k) {
        const double m = map_height(c.xy[k]);
        if (!std::isfinite(m)) continue;
        error_sum += m - c.contact_z[k];
        depth_.push_back(c.point_z[k] - m);
      }
      if (depth_.size() >= 3) {
        const auto mid = depth_.begin() + static_cast<std::ptrdiff_t>(depth_.size() / 2);
        std::nth_element(depth_.begin(), mid, depth_.end());
        map_error_.add(*mid, error_sum / static_cast<double>(depth_.size()));
      }
      pending_checks_.pop_front();
    }
  }

  /// Shifts the samples from batch_begin on (one wheel at one pose; map_z_ holds the map's
  /// height at each one's point) by the map's height less the batch's mean map height, each
  /// shift capped at +-relief_cap; samples without a map height stay.
  void correct_relief(std::size_t batch_begin) {
    double sum = 0.0;
    std::size_t known = 0;
    for (const double z : map_z_) {
      if (std::isfinite(z)) {
        sum += z;
        ++known;
      }
    }
    if (known < 2) return;
    const double mean = sum / static_cast<double>(known);
    const double cap = params_.relief_cap;
    for (std::size_t k = 0; k < map_z_.size(); ++k) {
      if (std::isfinite(map_z_[k])) {
        batch_dz_[batch_begin + k] -= std::clamp(map_z_[k] - mean, -cap, cap);
      }
    }
  }

  /// Whether base-frame foot (qx, qy) is to be dropped at the current pose, with `slack` [m] of
  /// tolerance added to the kept region (slack > 0: "surely dropped", slack < 0: "maybe").
  [[nodiscard]] bool outside(double qx, double qy, double slack) const {
    if (qx < rear_limit_ - params_.drop_behind_margin - slack) return true;
    if (qx > front_limit_ + params_.retain_margin + slack) return true;
    const double lateral = lateral_keep_ + slack;
    for (const double wy : wheel_y_) {
      if (std::abs(qy - wy) <= lateral) return false;
    }
    return true;
  }

  /// Drops points behind the rearmost patch or far outside the corridors; whole cells at a time
  /// where the cell is entirely outside or inside, point by point near the boundary.
  void drop_outside(const Pose3& T_world_contact) {
    const ContactPlane plane(T_world_contact);
    if (!plane.valid) return;
    // Slack covering a cell: half its diagonal, stretched by the plane's tilt.
    const double slack = params_.cell_size / std::sqrt(2.0) / plane.nz;
    for (auto it = cells_.begin(); it != cells_.end();) {
      Cell& cell = it->second;
      const double dx = cell.centre_x - plane.tx;
      const double dy = cell.centre_y - plane.ty;
      const double qx = plane.m00 * dx + plane.m01 * dy;
      const double qy = plane.m10 * dx + plane.m11 * dy;
      if (outside(qx, qy, slack)) {
        tracked_ -= cell.points.size();
        it = cells_.erase(it);
        continue;
      }
      if (outside(qx, qy, -slack)) {
        std::vector<TrackedPoint>& pts = cell.points;
        for (std::size_t i = 0; i < pts.size();) {
          const Position2 q = plane.foot_in_base(pts[i].p);
          if (outside(q.x(), q.y(), 0.0)) {
            pts[i] = pts.back();
            pts.pop_back();
            --tracked_;
          } else {
            ++i;
          }
        }
      }
      if (cell.points.empty()) {
        it = cells_.erase(it);
      } else {
        ++it;
      }
    }
  }

  VehicleGeometry vehicle_;
  ModelBuilderParams params_;
  std::vector<double> wheel_y_;  ///< Base y of each wheel [m].
  double lateral_keep_ = 0.0;    ///< Half-width of the retained band around a wheel line [m].
  double rear_limit_ = 0.0;      ///< Base x of the rearmost patch's rear edge [m].
  double front_limit_ = 0.0;     ///< Base x of the end of the look-ahead [m].
  std::unordered_map<std::uint64_t, Cell, KeyHash> cells_;
  std::vector<double> map_z_;        ///< update(): the map's height at each sample of one batch.
  std::vector<double> point_z_;      ///< update(): each sample's point height, with map_z_ ...
  std::vector<Position2> point_xy_;  ///< ... and its world x, y.
  std::vector<double> depth_;        ///< run_checks() scratch.
  /// A patch's check waiting for its delay: each point's world x, y, height and contact height.
  struct PendingCheck {
    double odometer = 0.0;  ///< odometer_ when the wheel passed [m].
    std::vector<Position2> xy;
    std::vector<double> point_z;
    std::vector<double> contact_z;
  };
  std::deque<PendingCheck> pending_checks_;
  double odometer_ = 0.0;     ///< Largest-wheel distance travelled since construction [m].
  double check_delay_ = 0.0;  ///< See check_delay().
  WheelCheckedError map_error_;
  std::vector<double> batch_dz_;  ///< This update's samples for the model [m] (reused buffers).
  std::vector<double> batch_w_;   ///< Their weights.
  std::size_t tracked_ = 0;
  std::size_t samples_added_ = 0;
  bool has_previous_ = false;
  Pose3 previous_pose_ = Pose3::Identity();  ///< Contact frame at the previous update.
  double previous_time_ = 0.0;
};

}  // namespace undergrowth

// The default type is compiled into the undergrowth library (src/core): link
// undergrowth::undergrowth, or define UNDERGROWTH_HEADER_ONLY to instantiate it from this header
// instead.
#ifndef UNDERGROWTH_HEADER_ONLY
#include "undergrowth/height_model.hpp"
namespace undergrowth {
extern template class WheelContactModelBuilder<HeightModel<double>>;
}  // namespace undergrowth
#endif
