// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Planned paths and the paths their wheels trace (paper §3.3: "the path of each of the wheels
/// through the ground height map is calculated using their known offset from the robot").
///
/// All positions are world-frame x, y [m]; yaw is the heading of the base frame's x axis, counter-
/// clockwise from world +x [rad]. Arc lengths are horizontal (x, y) distances [m]. The wheels'
/// base-frame contact points are VehicleGeometry::wheels (vehicle.hpp).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "undergrowth/types.hpp"

namespace undergrowth {

/// One pose of the planned path: the base frame's origin and heading in the world frame.
struct PathPose {
  Position2 position = Position2::Zero();  ///< World x, y of the base origin [m].
  double yaw = 0.0;                        ///< Heading of base +x, CCW from world +x [rad].
};

/// World position of a base-frame point `offset` when the base is at `pose`.
[[nodiscard]] inline Position2 world_point(const PathPose& pose, const Position2& offset) noexcept {
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  return pose.position +
         Position2(c * offset.x() - s * offset.y(), s * offset.x() + c * offset.y());
}

/// Wraps an angle to (-pi, pi].
[[nodiscard]] inline double wrap_angle(double a) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

/// Poses along a polyline, each heading along the path: at an interior vertex the heading bisects
/// the two adjacent segments; at the ends it is the end segment's direction. Consecutive duplicate
/// points are dropped. A single point gets yaw 0.
/// @throws std::invalid_argument for an empty polyline or a non-finite point.
inline std::vector<PathPose> poses_from_polyline(const std::vector<Position2>& polyline) {
  if (polyline.empty()) throw std::invalid_argument("poses_from_polyline: empty polyline");
  std::vector<Position2> pts;
  pts.reserve(polyline.size());
  for (const Position2& p : polyline) {
    if (!p.allFinite()) throw std::invalid_argument("poses_from_polyline: non-finite point");
    if (pts.empty() || (p - pts.back()).norm() > 0.0) pts.push_back(p);
  }
  std::vector<PathPose> poses(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Position2 dir = Position2::Zero();
    if (i + 1 < pts.size()) dir += (pts[i + 1] - pts[i]).normalized();
    if (i > 0) dir += (pts[i] - pts[i - 1]).normalized();
    poses[i].position = pts[i];
    // A reversal (dir == 0) keeps the incoming direction.
    if (dir.norm() < 1e-12 && i > 0) dir = pts[i] - pts[i - 1];
    poses[i].yaw = dir.norm() > 0.0 ? std::atan2(dir.y(), dir.x()) : 0.0;
  }
  return poses;
}

/// Cumulative horizontal arc length of a sequence of points: out[0] = 0.
inline std::vector<double> cumulative_arc_length(const std::vector<Position2>& pts) {
  std::vector<double> s(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
  return s;
}

/// Samples of a path at a fixed arc-length step.
struct ResampledPath {
  std::vector<double> s;       ///< Arc length from the first pose [m]: 0, ds, 2 ds, ..., length.
  std::vector<PathPose> pose;  ///< Pose at each s (position linear, yaw by the shorter way).
};

/// Resamples `path` at arc lengths 0, ds, 2 ds, ... and always includes the end (so the last step
/// may be shorter than ds, never longer; a remainder under 1e-9 m is merged into the last step).
/// Consecutive poses at the same position are collapsed (the later yaw wins). A path of zero length
/// gives one sample.
/// @throws std::invalid_argument for an empty path, a non-finite pose, or ds <= 0.
inline ResampledPath resample_path(const std::vector<PathPose>& path, double ds) {
  if (path.empty()) throw std::invalid_argument("resample_path: empty path");
  if (!(ds > 0.0) || !std::isfinite(ds)) {
    throw std::invalid_argument("resample_path: ds must be finite and > 0");
  }
  std::vector<PathPose> poses;
  poses.reserve(path.size());
  for (const PathPose& p : path) {
    if (!p.position.allFinite() || !std::isfinite(p.yaw)) {
      throw std::invalid_argument("resample_path: non-finite pose");
    }
    if (!poses.empty() && (p.position - poses.back().position).norm() == 0.0) {
      poses.back().yaw = p.yaw;
    } else {
      poses.push_back(p);
    }
  }
  std::vector<Position2> pts(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) pts[i] = poses[i].position;
  const std::vector<double> cum = cumulative_arc_length(pts);
  const double length = cum.back();

  ResampledPath out;
  const auto n_full = static_cast<std::size_t>(std::floor(length / ds + 1e-12));
  out.s.reserve(n_full + 2);
  for (std::size_t k = 0; k <= n_full; ++k) out.s.push_back(static_cast<double>(k) * ds);
  if (length - out.s.back() > 1e-9) {
    out.s.push_back(length);
  } else {
    out.s.back() = length;
  }
  out.pose.resize(out.s.size());
  std::size_t seg = 0;
  for (std::size_t k = 0; k < out.s.size(); ++k) {
    const double sk = out.s[k];
    if (poses.size() == 1) {
      out.pose[k] = poses[0];
      continue;
    }
    while (seg + 2 < poses.size() && cum[seg + 1] < sk) ++seg;
    const double seg_len = cum[seg + 1] - cum[seg];
    const double t = std::clamp((sk - cum[seg]) / seg_len, 0.0, 1.0);
    out.pose[k].position = (1.0 - t) * poses[seg].position + t * poses[seg + 1].position;
    out.pose[k].yaw =
        wrap_angle(poses[seg].yaw + t * wrap_angle(poses[seg + 1].yaw - poses[seg].yaw));
  }
  return out;
}

/// The part of a planned path ahead of the vehicle (what the limiter gets each control step).
struct PathAhead {
  std::vector<PathPose> poses;  ///< Starts at the projection of the vehicle onto the path.
  std::size_t segment = 0;      ///< Segment of the input path holding that projection.
  double lateral_error = 0.0;   ///< Distance from the vehicle to its projection [m].
};

/// Crops `path` to the `length` metres ahead of `position`: finds the closest point on segments
/// first_segment, first_segment + 1, ... (pass the previous call's `segment` so that a path that
/// loops back on itself is followed in order), starts there with the path's interpolated yaw, and
/// ends `length` metres of arc later (or at the path's end). O(number of segments searched).
/// @throws std::invalid_argument for an empty path, length <= 0, or first_segment past the end.
inline PathAhead path_ahead(const std::vector<PathPose>& path,
                            const Position2& position,
                            double length,
                            std::size_t first_segment = 0) {
  if (path.empty()) throw std::invalid_argument("path_ahead: empty path");
  if (!(length > 0.0)) throw std::invalid_argument("path_ahead: length must be > 0");
  if (first_segment >= path.size()) {
    throw std::invalid_argument("path_ahead: first_segment past the end of the path");
  }
  PathAhead out;
  if (path.size() == 1) {
    out.poses = path;
    out.lateral_error = (position - path[0].position).norm();
    return out;
  }
  double best = std::numeric_limits<double>::infinity();
  double best_t = 0.0;
  for (std::size_t i = first_segment; i + 1 < path.size(); ++i) {
    const Position2 a = path[i].position;
    const Position2 d = path[i + 1].position - a;
    const double len2 = d.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((position - a).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double dist = (a + t * d - position).norm();
    if (dist < best) {
      best = dist;
      best_t = t;
      out.segment = i;
    }
  }
  if (!std::isfinite(best)) {  // first_segment was the last pose
    out.segment = first_segment;
    out.poses = {path[first_segment]};
    out.lateral_error = (position - path[first_segment].position).norm();
    return out;
  }
  out.lateral_error = best;
  const PathPose& p0 = path[out.segment];
  const PathPose& p1 = path[out.segment + 1];
  PathPose start;
  start.position = (1.0 - best_t) * p0.position + best_t * p1.position;
  start.yaw = wrap_angle(p0.yaw + best_t * wrap_angle(p1.yaw - p0.yaw));
  out.poses.push_back(start);
  double remaining = length;
  for (std::size_t i = out.segment + 1; i < path.size() && remaining > 0.0; ++i) {
    const PathPose& prev = out.poses.back();
    const double seg = (path[i].position - prev.position).norm();
    if (seg <= remaining) {
      out.poses.push_back(path[i]);
      remaining -= seg;
    } else {
      const double t = remaining / seg;
      PathPose end;
      end.position = (1.0 - t) * prev.position + t * path[i].position;
      end.yaw = wrap_angle(prev.yaw + t * wrap_angle(path[i].yaw - prev.yaw));
      out.poses.push_back(end);
      remaining = 0.0;
    }
  }
  return out;
}

}  // namespace undergrowth
