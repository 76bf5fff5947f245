// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Vehicle routes: paths of straight lines and circular arcs with a speed per segment, sampled
/// at the sensor rate into (x, y, yaw) poses of the base origin. World frame, metres, radians.

#include <vector>

#include <Eigen/Core>

namespace undergrowth::sim {

/// One piece of a path: a line (curvature 0) or an arc (curvature +-1/R, > 0 turns left).
struct PathSegment {
  Eigen::Vector2d start{0.0, 0.0};  ///< [m]
  double heading = 0.0;             ///< At the start [rad].
  double length = 0.0;              ///< [m], >= 0
  double curvature = 0.0;           ///< [1/m]
  double speed = 1.0;               ///< Travel speed along the segment [m/s], > 0
  bool recorded = true;  ///< false: driven but no frames recorded (time passes, no poses).
};

/// A continuous (G1) path from a start pose. Built by appending; queries are const.
class Path {
 public:
  /// @param start (x, y, yaw) [m, m, rad]
  explicit Path(const Eigen::Vector3d& start);

  /// Appends a straight segment. @throws std::invalid_argument for length < 0 or speed <= 0.
  void line(double length, double speed, bool recorded = true);
  /// Appends an arc of `radius` turning by `angle` (> 0 left). @throws std::invalid_argument.
  void arc(double radius, double angle, double speed, bool recorded = true);
  /// Appends the shortest arc-line-arc (Dubins CSC) connection to `goal` (x, y, yaw) with
  /// turning `radius`. @throws std::invalid_argument when no CSC word exists (goal too close).
  void connect(const Eigen::Vector3d& goal, double radius, double speed, bool recorded = true);
  /// Appends a straight segment to the point `p`, which must lie ahead on the current heading
  /// (vehicles cannot turn in place). @throws std::invalid_argument otherwise.
  void line_to(const Eigen::Vector2d& p, double speed, bool recorded = true);

  [[nodiscard]] double length() const noexcept { return length_; }
  /// (x, y, yaw) at arc length s, clamped to [0, length()].
  [[nodiscard]] Eigen::Vector3d pose_at(double s) const;
  [[nodiscard]] Eigen::Vector3d end_pose() const;
  [[nodiscard]] const std::vector<PathSegment>& segments() const noexcept { return segments_; }

  /// Poses every 1/rate seconds of travel (at each segment's speed), on recorded segments
  /// only, starting at time 0 at the path start. `times` (optional) receives each pose's time
  /// [s]: gaps where unrecorded segments were driven.
  [[nodiscard]] std::vector<Eigen::Vector3d> sample_time(
      double rate, std::vector<double>* times = nullptr) const;
  /// Poses every `spacing` metres of arc length (the last one at the end).
  [[nodiscard]] std::vector<Eigen::Vector3d> sample_distance(double spacing) const;

 private:
  [[nodiscard]] static Eigen::Vector3d pose_on(const PathSegment& seg, double s);
  void append(PathSegment seg);

  Eigen::Vector3d start_;
  std::vector<PathSegment> segments_;
  double length_ = 0.0;
};

/// Wraps an angle to (-pi, pi].
[[nodiscard]] double wrap_angle(double a);

}  // namespace undergrowth::sim
