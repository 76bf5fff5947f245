// SPDX-License-Identifier: BSD-3-Clause
#include "sim/routes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace undergrowth::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

double mod_two_pi(double a) {
  double r = std::fmod(a, kTwoPi);
  if (r < 0.0) r += kTwoPi;
  if (r >= kTwoPi - 1e-12) r = 0.0;
  return r;
}

Eigen::Vector2d left_normal(double heading) {
  return {-std::sin(heading), std::cos(heading)};
}

}  // namespace

double wrap_angle(double a) {
  double r = std::fmod(a + kPi, kTwoPi);
  if (r <= 0.0) r += kTwoPi;
  return r - kPi;
}

Path::Path(const Eigen::Vector3d& start) : start_(start) {
  if (!start.allFinite()) throw std::invalid_argument("Path: start pose must be finite");
}

void Path::append(PathSegment seg) {
  if (!(seg.speed > 0.0) || !std::isfinite(seg.speed)) {
    throw std::invalid_argument("Path: segment speed must be finite and > 0");
  }
  const Eigen::Vector3d end = end_pose();
  seg.start = end.head<2>();
  seg.heading = end.z();
  length_ += seg.length;
  segments_.push_back(seg);
}

void Path::line(double length, double speed, bool recorded) {
  if (!(length >= 0.0) || !std::isfinite(length)) {
    throw std::invalid_argument("Path::line: length must be finite and >= 0");
  }
  PathSegment seg;
  seg.length = length;
  seg.curvature = 0.0;
  seg.speed = speed;
  seg.recorded = recorded;
  append(seg);
}

void Path::arc(double radius, double angle, double speed, bool recorded) {
  if (!(radius > 0.0) || !std::isfinite(radius) || !std::isfinite(angle)) {
    throw std::invalid_argument("Path::arc: radius must be finite and > 0, angle finite");
  }
  PathSegment seg;
  seg.length = radius * std::abs(angle);
  seg.curvature = (angle >= 0.0 ? 1.0 : -1.0) / radius;
  seg.speed = speed;
  seg.recorded = recorded;
  append(seg);
}

void Path::line_to(const Eigen::Vector2d& p, double speed, bool recorded) {
  const Eigen::Vector3d end = end_pose();
  const Eigen::Vector2d delta = p - end.head<2>();
  const double along = delta.dot(Eigen::Vector2d(std::cos(end.z()), std::sin(end.z())));
  if (along < -1e-9 || std::abs(delta.norm() - std::abs(along)) > 1e-6 * std::max(1.0, along)) {
    throw std::invalid_argument("Path::line_to: the point is not ahead on the current heading");
  }
  line(std::max(0.0, along), speed, recorded);
}

void Path::connect(const Eigen::Vector3d& goal, double radius, double speed, bool recorded) {
  if (!(radius > 0.0)) throw std::invalid_argument("Path::connect: radius must be > 0");
  const Eigen::Vector3d a = end_pose();
  double best = std::numeric_limits<double>::infinity();
  double best_a1 = 0.0;
  double best_l = 0.0;
  double best_a2 = 0.0;
  int best_s1 = 1;
  int best_s2 = 1;
  // Circle centres c = p + s R n(heading); on the tangent of heading phi, the vehicle leaves
  // circle 1 at c1 - s1 R n(phi) and meets circle 2 at c2 - s2 R n(phi).
  for (const int s1 : {1, -1}) {
    for (const int s2 : {1, -1}) {
      const Eigen::Vector2d c1 = a.head<2>() + s1 * radius * left_normal(a.z());
      const Eigen::Vector2d c2 = goal.head<2>() + s2 * radius * left_normal(goal.z());
      const Eigen::Vector2d delta = c2 - c1;
      const double dist = delta.norm();
      double phi = 0.0;
      double len = 0.0;
      if (s1 == s2) {
        len = dist;
        phi = dist > 1e-12 ? std::atan2(delta.y(), delta.x()) : a.z();
      } else {
        if (dist < 2.0 * radius) continue;
        len = std::sqrt(dist * dist - 4.0 * radius * radius);
        phi = std::atan2(delta.y(), delta.x()) + s1 * std::atan2(2.0 * radius, len);
      }
      const double a1 = mod_two_pi(s1 * (phi - a.z()));
      const double a2 = mod_two_pi(s2 * (goal.z() - phi));
      const double total = radius * (a1 + a2) + len;
      if (total < best) {
        best = total;
        best_a1 = a1;
        best_l = len;
        best_a2 = a2;
        best_s1 = s1;
        best_s2 = s2;
      }
    }
  }
  if (!std::isfinite(best)) {
    throw std::invalid_argument("Path::connect: no arc-line-arc connection (goal too close)");
  }
  if (best_a1 > 1e-12) arc(radius, best_s1 * best_a1, speed, recorded);
  if (best_l > 1e-12) line(best_l, speed, recorded);
  if (best_a2 > 1e-12) arc(radius, best_s2 * best_a2, speed, recorded);
}

Eigen::Vector3d Path::pose_on(const PathSegment& seg, double s) {
  const double k = seg.curvature;
  const double h0 = seg.heading;
  if (std::abs(k) < 1e-12) {
    return {seg.start.x() + s * std::cos(h0), seg.start.y() + s * std::sin(h0), wrap_angle(h0)};
  }
  const double h = h0 + k * s;
  return {seg.start.x() + (std::sin(h) - std::sin(h0)) / k,
          seg.start.y() - (std::cos(h) - std::cos(h0)) / k, wrap_angle(h)};
}

Eigen::Vector3d Path::end_pose() const {
  if (segments_.empty()) return start_;
  const PathSegment& last = segments_.back();
  return pose_on(last, last.length);
}

Eigen::Vector3d Path::pose_at(double s) const {
  if (segments_.empty()) return start_;
  s = std::clamp(s, 0.0, length_);
  for (const PathSegment& seg : segments_) {
    if (s <= seg.length) return pose_on(seg, s);
    s -= seg.length;
  }
  return end_pose();
}

std::vector<Eigen::Vector3d> Path::sample_time(double rate, std::vector<double>* times) const {
  if (!(rate > 0.0)) throw std::invalid_argument("Path::sample_time: rate must be > 0");
  std::vector<Eigen::Vector3d> poses;
  if (times != nullptr) times->clear();
  const double dt = 1.0 / rate;
  double seg_t0 = 0.0;  // time at the start of the segment
  // Frame k is at time k * dt; walk the segments once.
  long k = 0;
  for (const PathSegment& seg : segments_) {
    const double duration = seg.length / seg.speed;
    const double seg_t1 = seg_t0 + duration;
    while (static_cast<double>(k) * dt < seg_t1 - 1e-9) {
      const double t = static_cast<double>(k) * dt;
      if (seg.recorded) {
        poses.push_back(pose_on(seg, (t - seg_t0) * seg.speed));
        if (times != nullptr) times->push_back(t);
      }
      ++k;
    }
    seg_t0 = seg_t1;
  }
  if (segments_.empty() ||
      (segments_.back().recorded && std::abs(static_cast<double>(k) * dt - seg_t0) < 1e-9)) {
    poses.push_back(end_pose());
    if (times != nullptr) times->push_back(static_cast<double>(k) * dt);
  }
  return poses;
}

std::vector<Eigen::Vector3d> Path::sample_distance(double spacing) const {
  if (!(spacing > 0.0)) throw std::invalid_argument("Path::sample_distance: spacing must be > 0");
  std::vector<Eigen::Vector3d> poses;
  const auto n = static_cast<long>(std::floor(length_ / spacing));
  for (long i = 0; i <= n; ++i) poses.push_back(pose_at(static_cast<double>(i) * spacing));
  if (length_ - static_cast<double>(n) * spacing > 1e-9) poses.push_back(end_pose());
  return poses;
}

}  // namespace undergrowth::sim
