// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/odometry_drift.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace undergrowth::apps {
namespace {

constexpr double kDegPerRad = 57.29577951308232;

// Error of the estimated motion from frame i to frame j: translation [m], rotation [deg].
void motion_error(const std::vector<Eigen::Isometry3d>& truth,
                  const std::vector<Eigen::Isometry3d>& estimate,
                  std::size_t i,
                  std::size_t j,
                  double& translation,
                  double& rotation_deg) {
  const Eigen::Isometry3d true_motion = truth[i].inverse() * truth[j];
  const Eigen::Isometry3d estimated_motion = estimate[i].inverse() * estimate[j];
  const Eigen::Isometry3d e = true_motion.inverse() * estimated_motion;
  translation = e.translation().norm();
  rotation_deg = Eigen::AngleAxisd(Eigen::Matrix3d(e.linear())).angle() * kDegPerRad;
}

}  // namespace

OdometryDrift odometry_drift(const std::vector<Eigen::Isometry3d>& truth,
                             const std::vector<Eigen::Isometry3d>& estimate,
                             double segment_length) {
  if (truth.size() != estimate.size() || truth.size() < 2) {
    throw std::invalid_argument(
        "odometry_drift: need the same number (>= 2) of true and "
        "estimated poses, got " +
        std::to_string(truth.size()) + " and " + std::to_string(estimate.size()));
  }
  if (!(segment_length > 0.0) || !std::isfinite(segment_length)) {
    throw std::invalid_argument("odometry_drift: segment_length must be finite and > 0");
  }
  std::vector<double> s(truth.size(), 0.0);  // true distance driven up to each frame [m]
  for (std::size_t k = 1; k < truth.size(); ++k) {
    s[k] = s[k - 1] + (truth[k].translation() - truth[k - 1].translation()).norm();
  }
  if (!(s.back() > 0.0)) {
    throw std::invalid_argument("odometry_drift: the true trajectory does not move");
  }
  OdometryDrift d;
  d.distance = s.back();
  double t = 0.0, r = 0.0;
  motion_error(truth, estimate, 0, truth.size() - 1, t, r);
  d.end_translation = t / d.distance;
  d.end_rotation_deg_per_m = r / d.distance;
  double t_sum = 0.0, r_sum = 0.0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    j = std::max(j, i);
    while (j < truth.size() && s[j] - s[i] < segment_length) ++j;
    if (j == truth.size()) break;
    motion_error(truth, estimate, i, j, t, r);
    t_sum += t / (s[j] - s[i]);
    r_sum += r / (s[j] - s[i]);
    ++d.segments;
  }
  if (d.segments > 0) {
    d.segment_translation = t_sum / static_cast<double>(d.segments);
    d.segment_rotation_deg_per_m = r_sum / static_cast<double>(d.segments);
  }
  return d;
}

}  // namespace undergrowth::apps
