// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/visual_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "adapters/stereo_points.hpp"
#include "dataset/dataset.hpp"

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

StereoVisualOdometry::Features StereoVisualOdometry::select(const Features& features,
                                                            const std::vector<int>& indices) {
  Features out;
  for (int i : indices) {
    out.landmarks.push_back(features.landmarks[static_cast<std::size_t>(i)]);
    out.pixels.push_back(features.pixels[static_cast<std::size_t>(i)]);
  }
  return out;
}

std::vector<double> StereoVisualOdometry::reprojection_errors(const Features& features,
                                                              const cv::Vec3d& rvec,
                                                              const cv::Vec3d& tvec) const {
  std::vector<double> errors(features.pixels.size(), std::numeric_limits<double>::infinity());
  if (features.pixels.empty()) return errors;
  std::vector<cv::Point2f> projected;
  cv::projectPoints(features.landmarks, rvec, tvec, K_, cv::noArray(), projected);
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  for (std::size_t i = 0; i < errors.size(); ++i) {
    const cv::Point3f& p = features.landmarks[i];
    const double z = R(2, 0) * p.x + R(2, 1) * p.y + R(2, 2) * p.z + tvec(2);
    if (!(z > 0.0)) continue;  // behind the camera: never an inlier
    errors[i] = cv::norm(projected[i] - features.pixels[i]);
  }
  return errors;
}

double StereoVisualOdometry::mean_reprojection_error(const Features& features,
                                                     const cv::Vec3d& rvec,
                                                     const cv::Vec3d& tvec) const {
  const std::vector<double> errors = reprojection_errors(features, rvec, tvec);
  double sum = 0.0;
  for (double e : errors) sum += e;
  return errors.empty() ? std::numeric_limits<double>::infinity()
                        : sum / static_cast<double>(errors.size());
}

std::vector<int> StereoVisualOdometry::reprojection_inliers(const Features& features,
                                                            const cv::Vec3d& rvec,
                                                            const cv::Vec3d& tvec) const {
  const std::vector<double> errors = reprojection_errors(features, rvec, tvec);
  std::vector<int> inliers;
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (errors[i] <= params_.ransac_reprojection_error) inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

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

StereoVisualOdometry::Features StereoVisualOdometry::detect(const cv::Mat& gray,
                                                            const cv::Mat& disparity) const {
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
  Features features;
  for (const cv::Point2f& p : corners) {
    const float d = sample_disparity(disparity, p, params_.max_disparity_step);
    if (!(d >= d_min && d <= d_max)) continue;
    // Rectified pinhole: z = fx B / d.
    const double z = fb / static_cast<double>(d);
    features.landmarks.emplace_back(static_cast<float>((p.x - camera_.cx) * z / camera_.fx),
                                    static_cast<float>((p.y - camera_.cy) * z / camera_.fy),
                                    static_cast<float>(z));
    features.pixels.push_back(p);
  }
  return features;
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
  if (frames_.empty()) {
    tracked_ = detect(gray, disparity);
    keyframe_features_ = tracked_.landmarks.size();
    source_gray_ = gray.clone();
    frame.keyframe = true;
    frame.tracks = static_cast<int>(tracked_.landmarks.size());
    return record(frame, Eigen::Isometry3d::Identity());
  }

  // KLT from the source image (where the tracks were last seen), kept only when tracking back
  // lands within max_flow_error of where it started.
  Features kept;
  if (!tracked_.pixels.empty()) {
    std::vector<cv::Point2f> forward, backward;
    std::vector<unsigned char> ok_forward, ok_backward;
    std::vector<float> error;
    const cv::Size window(params_.klt_window, params_.klt_window);
    const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    cv::calcOpticalFlowPyrLK(source_gray_, gray, tracked_.pixels, forward, ok_forward, error,
                             window, params_.klt_levels, stop);
    cv::calcOpticalFlowPyrLK(gray, source_gray_, forward, backward, ok_backward, error, window,
                             params_.klt_levels, stop);
    const float max_error2 = static_cast<float>(params_.max_flow_error * params_.max_flow_error);
    const cv::Rect inside(0, 0, gray.cols, gray.rows);
    for (std::size_t i = 0; i < tracked_.pixels.size(); ++i) {
      if (!ok_forward[i] || !ok_backward[i] || !inside.contains(forward[i])) continue;
      const cv::Point2f back = backward[i] - tracked_.pixels[i];
      if (back.dot(back) > max_error2) continue;
      kept.landmarks.push_back(tracked_.landmarks[i]);
      kept.pixels.push_back(forward[i]);
    }
  }
  frame.tracks = static_cast<int>(kept.pixels.size());
  frame.tracked = false;  // until the pose is verified

  // Constant-velocity prediction: the fallback, and PnP's starting point.
  const Eigen::Isometry3d T_rect0_predicted = T_rect0_previous_ * T_previous_current_;
  Eigen::Isometry3d T_rect0_current = T_rect0_predicted;
  if (static_cast<int>(kept.pixels.size()) >= params_.min_inliers) {
    // The predicted pose T_current_keyframe, as OpenCV's (rvec, tvec).
    cv::Vec3d predicted_r, predicted_t;
    rt_from_isometry(T_rect0_predicted.inverse() * T_rect0_keyframe_, predicted_r, predicted_t);
    cv::Vec3d rvec = predicted_r, tvec = predicted_t;
    std::vector<int> inliers;
    const bool solved = cv::solvePnPRansac(kept.landmarks, kept.pixels, K_, cv::noArray(), rvec,
                                           tvec, false, params_.ransac_iterations,
                                           static_cast<float>(params_.ransac_reprojection_error),
                                           params_.ransac_confidence, inliers, cv::SOLVEPNP_EPNP);
    if (solved && static_cast<int>(inliers.size()) >= params_.min_inliers) {
      // RANSAC's final fit can land in a wrong minimum (seen on near-planar ground scenes):
      // refine from whichever of its answer and the prediction explains the inliers better,
      // then recount the inliers under the refined pose.
      Features inlier = select(kept, inliers);
      const double error_ransac = mean_reprojection_error(inlier, rvec, tvec);
      const double error_predicted = mean_reprojection_error(inlier, predicted_r, predicted_t);
      if (!(error_ransac <= error_predicted)) {
        rvec = predicted_r;
        tvec = predicted_t;
      }
      if (params_.refine) {
        cv::solvePnPRefineLM(inlier.landmarks, inlier.pixels, K_, cv::noArray(), rvec, tvec);
      }
      inliers = reprojection_inliers(kept, rvec, tvec);
      if (static_cast<int>(inliers.size()) >= params_.min_inliers && cv::checkRange(rvec) &&
          cv::checkRange(tvec)) {
        // Outliers are bad tracks or moving things: drop them for good.
        frame.tracked = true;
        frame.inliers = static_cast<int>(inliers.size());
        T_rect0_current = T_rect0_keyframe_ * isometry_from_rt(rvec, tvec).inverse();
        tracked_ = select(kept, inliers);
        source_gray_ = gray.clone();
      }
    }
  }
  if (!frame.tracked) ++fallback_frames_;

  // A new keyframe when too few tracks survive (or tracking failed), provided this image gives
  // enough features; otherwise the old tracks stay, to be tracked from their source image into
  // the next frame (a blank or blurred frame is skipped over, not tracked from).
  const double needed =
      std::max(static_cast<double>(params_.keyframe_min_tracks),
               params_.keyframe_min_fraction * static_cast<double>(keyframe_features_));
  if (!frame.tracked || static_cast<double>(tracked_.pixels.size()) < needed) {
    Features fresh = detect(gray, disparity);
    if (static_cast<int>(fresh.pixels.size()) >= params_.min_inliers &&
        (!frame.tracked || fresh.pixels.size() > tracked_.pixels.size())) {
      tracked_ = std::move(fresh);
      keyframe_features_ = tracked_.pixels.size();
      T_rect0_keyframe_ = T_rect0_current;
      source_gray_ = gray.clone();
      frame.keyframe = true;
    }
  }
  return record(frame, T_rect0_current);
}

const VoFrame& StereoVisualOdometry::record(VoFrame frame,
                                            const Eigen::Isometry3d& T_rect0_current) {
  if (!frames_.empty()) T_previous_current_ = T_rect0_previous_.inverse() * T_rect0_current;
  T_rect0_previous_ = T_rect0_current;
  // Reported in the physical left camera frame: T_left0_leftk = T_left_rect T_rect0_rectk
  // T_left_rect^-1.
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

void write_tum_trajectory(const std::filesystem::path& file,
                          const std::vector<double>& timestamps,
                          const std::vector<Eigen::Isometry3d>& T_world_base) {
  if (timestamps.size() != T_world_base.size()) {
    throw std::invalid_argument("write_tum_trajectory: " + std::to_string(timestamps.size()) +
                                " timestamps for " + std::to_string(T_world_base.size()) +
                                " poses");
  }
  std::vector<TimedPose> poses(timestamps.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    poses[k].timestamp = timestamps[k];
    poses[k].T_world_base = T_world_base[k];
  }
  write_tum_poses(file, poses);
}

}  // namespace undergrowth::apps
