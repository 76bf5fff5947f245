// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/visual_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "adapters/stereo_points.hpp"

namespace undergrowth::apps {
namespace {

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

// x_cam = R * x_object + t  <->  T_cam_object.
Eigen::Isometry3d isometry_from_rt(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R(r, c);
    T.translation()(r) = tvec(r);
  }
  return T;
}

void rt_from_isometry(const Eigen::Isometry3d& T, cv::Vec3d& rvec, cv::Vec3d& tvec) {
  cv::Matx33d R;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = T.linear()(r, c);
    tvec(r) = T.translation()(r);
  }
  cv::Rodrigues(R, rvec);
}

// Disparity at a sub-pixel position by bilinear interpolation of the 2x2 neighbours; NaN if any
// is unknown or they straddle a depth edge (spread > max_step).
float sample_disparity(const cv::Mat& disparity, const cv::Point2f& p, double max_step) {
  const int c0 = static_cast<int>(std::floor(p.x));
  const int r0 = static_cast<int>(std::floor(p.y));
  if (c0 < 0 || r0 < 0 || c0 + 1 >= disparity.cols || r0 + 1 >= disparity.rows)
    return std::numeric_limits<float>::quiet_NaN();
  const float d00 = disparity.at<float>(r0, c0), d01 = disparity.at<float>(r0, c0 + 1);
  const float d10 = disparity.at<float>(r0 + 1, c0), d11 = disparity.at<float>(r0 + 1, c0 + 1);
  if (!(d00 > 0.0f && d01 > 0.0f && d10 > 0.0f && d11 > 0.0f))
    return std::numeric_limits<float>::quiet_NaN();  // NaN too
  const float lo = std::min(std::min(d00, d01), std::min(d10, d11));
  const float hi = std::max(std::max(d00, d01), std::max(d10, d11));
  if (static_cast<double>(hi - lo) > max_step) return std::numeric_limits<float>::quiet_NaN();
  const float ax = p.x - static_cast<float>(c0), ay = p.y - static_cast<float>(r0);
  return (1.0f - ay) * ((1.0f - ax) * d00 + ax * d01) + ay * ((1.0f - ax) * d10 + ax * d11);
}

}  // namespace

void VoParams::validate() const {
  require(max_features > 0, "VoParams: max_features must be > 0");
  require(feature_quality > 0.0 && feature_quality < 1.0, "VoParams: feature_quality in (0, 1)");
  require(min_feature_distance > 0.0, "VoParams: min_feature_distance must be > 0 [px]");
  require(klt_window >= 5 && klt_window % 2 == 1, "VoParams: klt_window must be odd and >= 5");
  require(klt_levels >= 0, "VoParams: klt_levels must be >= 0");
  require(max_flow_error > 0.0, "VoParams: max_flow_error must be > 0 [px]");
  require(min_depth > 0.0 && max_depth > min_depth, "VoParams: need 0 < min_depth < max_depth");
  require(max_disparity_step > 0.0, "VoParams: max_disparity_step must be > 0 [px]");
  require(ransac_reprojection_error > 0.0, "VoParams: ransac_reprojection_error must be > 0");
  require(ransac_iterations > 0, "VoParams: ransac_iterations must be > 0");
  require(ransac_confidence > 0.0 && ransac_confidence < 1.0,
          "VoParams: ransac_confidence in (0, 1)");
  require(min_inliers >= 6, "VoParams: min_inliers must be >= 6");
  require(keyframe_min_tracks >= 0, "VoParams: keyframe_min_tracks must be >= 0");
  require(keyframe_min_fraction >= 0.0 && keyframe_min_fraction < 1.0,
          "VoParams: keyframe_min_fraction in [0, 1)");
}

StereoVisualOdometry::StereoVisualOdometry(const RectifiedStereo& camera,
                                           const VoParams& params,
                                           const Eigen::Matrix3d& R_left_rect)
    : camera_(camera), params_(params) {
  camera_.validate();
  params_.validate();
  T_left_rect_.linear() = R_left_rect;
  K_ = cv::Matx33d(camera_.fx, 0.0, camera_.cx, 0.0, camera_.fy, camera_.cy, 0.0, 0.0, 1.0);
}

void StereoVisualOdometry::start_keyframe(const cv::Mat& gray, const cv::Mat& disparity) {
  // Corners only where the disparity gives a depth in [min_depth, max_depth].
  const double fb = camera_.fx * camera_.baseline;
  const float d_min = static_cast<float>(fb / params_.max_depth);
  const float d_max = static_cast<float>(fb / params_.min_depth);
  cv::Mat mask(disparity.size(), CV_8UC1);
  for (int r = 0; r < disparity.rows; ++r) {
    const auto* d = disparity.ptr<float>(r);
    auto* m = mask.ptr<unsigned char>(r);
    for (int c = 0; c < disparity.cols; ++c) m[c] = (d[c] >= d_min && d[c] <= d_max) ? 255 : 0;
  }
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, params_.max_features, params_.feature_quality,
                          params_.min_feature_distance, mask, 3);
  landmarks_.clear();
  tracks_.clear();
  for (const cv::Point2f& p : corners) {
    const float d = sample_disparity(disparity, p, params_.max_disparity_step);
    if (!(d >= d_min && d <= d_max)) continue;
    const double z = fb / static_cast<double>(d);
    landmarks_.emplace_back(static_cast<float>((p.x - camera_.cx) * z / camera_.fx),
                            static_cast<float>((p.y - camera_.cy) * z / camera_.fy),
                            static_cast<float>(z));
    tracks_.push_back(p);
  }
  keyframe_features_ = landmarks_.size();
}

const VoFrame& StereoVisualOdometry::process(const cv::Mat& left_rectified,
                                             const cv::Mat& disparity) {
  const std::string name = "visual odometry frame " + std::to_string(frames_.size());
  const cv::Mat gray = to_gray8(left_rectified, name + " (left)");
  if (gray.size() != camera_.size() || disparity.size() != camera_.size()) {
    throw std::runtime_error(name + ": image and disparity must be " +
                             std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  }
  if (disparity.type() != CV_32FC1) {
    throw std::runtime_error(name + ": disparity must be CV_32FC1 [px]");
  }

  VoFrame frame;
  Eigen::Isometry3d T_rect0_current = Eigen::Isometry3d::Identity();
  if (frames_.empty()) {
    start_keyframe(gray, disparity);
    frame.keyframe = true;
    frame.tracks = static_cast<int>(tracks_.size());
  } else {
    // KLT from the previous image, kept only when tracking back lands where it started.
    std::vector<cv::Point2f> forward, backward;
    std::vector<unsigned char> ok_forward, ok_backward;
    std::vector<float> error;
    const cv::Size window(params_.klt_window, params_.klt_window);
    const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    if (!tracks_.empty()) {
      cv::calcOpticalFlowPyrLK(previous_gray_, gray, tracks_, forward, ok_forward, error, window,
                               params_.klt_levels, stop);
      cv::calcOpticalFlowPyrLK(gray, previous_gray_, forward, backward, ok_backward, error, window,
                               params_.klt_levels, stop);
    }
    std::vector<cv::Point3f> kept_landmarks;
    std::vector<cv::Point2f> kept_tracks;
    const float max_error2 = static_cast<float>(params_.max_flow_error * params_.max_flow_error);
    const cv::Rect inside(0, 0, gray.cols, gray.rows);
    for (std::size_t i = 0; i < tracks_.size(); ++i) {
      if (!ok_forward[i] || !ok_backward[i] || !inside.contains(forward[i])) continue;
      const cv::Point2f back = backward[i] - tracks_[i];
      if (back.dot(back) > max_error2) continue;
      kept_landmarks.push_back(landmarks_[i]);
      kept_tracks.push_back(forward[i]);
    }
    landmarks_.swap(kept_landmarks);
    tracks_.swap(kept_tracks);
    frame.tracks = static_cast<int>(tracks_.size());

    // Constant-velocity prediction: the fallback and PnP's starting point.
    const Eigen::Isometry3d T_rect0_predicted = T_rect0_previous_ * T_previous_current_;
    bool tracked = false;
    if (static_cast<int>(tracks_.size()) >= params_.min_inliers) {
      const Eigen::Isometry3d T_current_keyframe = T_rect0_predicted.inverse() * T_rect0_keyframe_;
      cv::Vec3d rvec, tvec;
      rt_from_isometry(T_current_keyframe, rvec, tvec);
      std::vector<int> inliers;
      const bool solved = cv::solvePnPRansac(
          landmarks_, tracks_, K_, cv::noArray(), rvec, tvec, true, params_.ransac_iterations,
          static_cast<float>(params_.ransac_reprojection_error), params_.ransac_confidence, inliers,
          cv::SOLVEPNP_ITERATIVE);
      if (solved && static_cast<int>(inliers.size()) >= params_.min_inliers &&
          cv::checkRange(rvec) && cv::checkRange(tvec)) {
        // Outliers are bad tracks or moving things: drop them for good.
        std::vector<cv::Point3f> inlier_landmarks;
        std::vector<cv::Point2f> inlier_tracks;
        for (int i : inliers) {
          inlier_landmarks.push_back(landmarks_[static_cast<std::size_t>(i)]);
          inlier_tracks.push_back(tracks_[static_cast<std::size_t>(i)]);
        }
        landmarks_.swap(inlier_landmarks);
        tracks_.swap(inlier_tracks);
        if (params_.refine) {
          cv::solvePnPRefineLM(landmarks_, tracks_, K_, cv::noArray(), rvec, tvec);
        }
        tracked = true;
        frame.inliers = static_cast<int>(inliers.size());
        T_rect0_current = T_rect0_keyframe_ * isometry_from_rt(rvec, tvec).inverse();
      }
    }
    if (!tracked) {
      T_rect0_current = T_rect0_predicted;
      ++fallback_frames_;
    }
    frame.tracked = tracked;

    const double needed =
        std::max(static_cast<double>(params_.keyframe_min_tracks),
                 params_.keyframe_min_fraction * static_cast<double>(keyframe_features_));
    if (!tracked || static_cast<double>(tracks_.size()) < needed) {
      T_rect0_keyframe_ = T_rect0_current;
      start_keyframe(gray, disparity);
      frame.keyframe = true;
    }
    T_previous_current_ = T_rect0_previous_.inverse() * T_rect0_current;
  }
  if (frames_.empty()) T_rect0_keyframe_ = T_rect0_current;
  T_rect0_previous_ = T_rect0_current;
  previous_gray_ = gray.clone();

  // Report in the physical left camera frame: T_left0_leftk = T_left_rect T_rect0_rectk
  // T_rect_left.
  frame.T_cam0_cam = T_left_rect_ * T_rect0_current * T_left_rect_.inverse();
  frames_.push_back(frame);
  return frames_.back();
}

std::vector<Eigen::Isometry3d> StereoVisualOdometry::camera_poses() const {
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(frames_.size());
  for (const VoFrame& f : frames_) poses.push_back(f.T_cam0_cam);
  return poses;
}

std::vector<Eigen::Isometry3d> base_poses_from_camera(
    const std::vector<Eigen::Isometry3d>& T_cam0_cam,
    const Eigen::Isometry3d& T_base_sensor,
    const Eigen::Isometry3d& T_world_base0) {
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(T_cam0_cam.size());
  const Eigen::Isometry3d T_sensor_base = T_base_sensor.inverse();
  for (const Eigen::Isometry3d& T : T_cam0_cam) {
    poses.push_back(T_world_base0 * T_base_sensor * T * T_sensor_base);
  }
  return poses;
}

}  // namespace undergrowth::apps
