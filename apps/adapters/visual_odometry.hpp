// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Stereo visual odometry on rectified pairs. Keyframe-based: corners (cv::goodFeaturesToTrack)
/// of a keyframe get their 3-D position from the keyframe's disparity, are tracked frame to frame
/// with pyramidal KLT (forward-backward checked), and each frame's pose relative to the keyframe
/// comes from cv::solvePnPRansac (EPnP) on those 3-D/2-D pairs, refined by cv::solvePnPRefineLM
/// on the inliers and verified by recounting them. A new keyframe starts when too few tracks
/// survive. Measuring against the keyframe rather than the previous frame keeps errors from
/// adding up every frame.
///
/// Robustness: a frame whose pose cannot be estimated (too few tracks or inliers) takes the
/// constant-velocity prediction and is counted (fallback_frames()). If that frame also yields too
/// few features for a new keyframe (blank, blurred, overexposed), the old tracks are kept and
/// tracked from their last good image into the next frame.
///
/// Poses are of the LEFT camera (OpenCV frame: x right, y down, z forward), relative to the
/// first frame: T_cam0_camk maps points of camera k into camera 0.

#include <cstddef>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "adapters/stereo_calibration.hpp"

namespace undergrowth::apps {

/// Visual-odometry parameters. Pixels are those of the rectified images.
struct VoParams {
  int max_features = 500;             ///< Corners detected per keyframe. > 0.
  double feature_quality = 0.01;      ///< goodFeaturesToTrack quality level, (0, 1).
  double min_feature_distance = 8.0;  ///< Minimum corner spacing [px]. > 0.
  int klt_window = 21;                ///< KLT window side [px]; odd, >= 5.
  /// KLT pyramid levels above the image. >= 0. 4 follows image motion of ~100 px per frame at
  /// 960 px width (a 3 m/s, 3.5 m-radius turn at 10 Hz moves the view ~50 px): with 3, rendered
  /// stubble lost track at every turn entry (32 of 200 frames on constant velocity), with 4 none.
  int klt_levels = 4;
  double max_flow_error = 0.5;             ///< Forward-backward KLT disagreement allowed [px]. > 0.
  double min_depth = 1.0;                  ///< Landmarks nearer than this are not used [m]. > 0.
  double max_depth = 20.0;                 ///< Landmarks farther than this are not used [m].
  double max_disparity_step = 1.0;         ///< Reject corners whose 2x2 disparity spread exceeds
                                           ///< this [px] (depth edges). > 0.
  double ransac_reprojection_error = 1.5;  ///< RANSAC inlier threshold [px]. > 0.
  int ransac_iterations = 200;             ///< RANSAC iterations. > 0.
  double ransac_confidence = 0.999;        ///< RANSAC confidence, (0, 1).
  int min_inliers = 15;                    ///< Fewer PnP inliers: constant-velocity fallback.
  bool refine = true;                      ///< Levenberg-Marquardt refinement on the inliers.
  int keyframe_min_tracks = 80;            ///< New keyframe when fewer tracks survive, or...
  double keyframe_min_fraction = 0.5;      ///< ...fewer than this fraction of the keyframe's.

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// The outcome of one frame.
struct VoFrame {
  Eigen::Isometry3d T_cam0_cam = Eigen::Isometry3d::Identity();  ///< Left camera k in camera 0.
  bool tracked = true;    ///< false: pose extrapolated at constant velocity.
  bool keyframe = false;  ///< A new keyframe started at this frame.
  int tracks = 0;         ///< Keyframe features still tracked into this frame.
  int inliers = 0;        ///< PnP inliers (0 when not tracked).
};

/// The visual odometry of one rig. Not thread-safe; one instance per image stream.
class StereoVisualOdometry {
 public:
  /// `camera` is the rectified model; `R_left_rect` (StereoRectifier::R_left_rect) rotates the
  /// rectified frame into the physical left camera frame, in which poses are reported.
  /// @throws std::invalid_argument on a bad camera or bad params.
  explicit StereoVisualOdometry(const RectifiedStereo& camera,
                                const VoParams& params = {},
                                const Eigen::Matrix3d& R_left_rect = Eigen::Matrix3d::Identity());

  /// Processes the next frame: its rectified left image (8-bit gray, BGR or BGRA) and its
  /// disparity (CV_32FC1 [px] of the same size, NaN or <= 0 where unknown), as
  /// StereoMatcher::compute returns them. The first frame defines camera 0.
  /// @throws std::runtime_error on a wrong image type or size.
  const VoFrame& process(const cv::Mat& left_rectified, const cv::Mat& disparity);

  [[nodiscard]] const std::vector<VoFrame>& frames() const noexcept { return frames_; }
  /// T_cam0_camk of every processed frame, in order.
  [[nodiscard]] std::vector<Eigen::Isometry3d> camera_poses() const;
  /// Frames that fell back to constant velocity.
  [[nodiscard]] std::size_t fallback_frames() const noexcept { return fallback_frames_; }

 private:
  struct Features {
    std::vector<cv::Point3f> landmarks;  ///< In the keyframe's rectified frame [m].
    std::vector<cv::Point2f> pixels;     ///< Where they were last seen, in source_gray_ [px].
  };
  [[nodiscard]] Features detect(const cv::Mat& gray, const cv::Mat& disparity) const;
  [[nodiscard]] static Features select(const Features& features, const std::vector<int>& indices);
  /// Pixel distance of each projected landmark from its track; infinity behind the camera.
  [[nodiscard]] std::vector<double> reprojection_errors(const Features& features,
                                                        const cv::Vec3d& rvec,
                                                        const cv::Vec3d& tvec) const;
  [[nodiscard]] double mean_reprojection_error(const Features& features,
                                               const cv::Vec3d& rvec,
                                               const cv::Vec3d& tvec) const;
  [[nodiscard]] std::vector<int> reprojection_inliers(const Features& features,
                                                      const cv::Vec3d& rvec,
                                                      const cv::Vec3d& tvec) const;
  const VoFrame& record(VoFrame frame, const Eigen::Isometry3d& T_rect0_current);

  RectifiedStereo camera_;
  VoParams params_;
  Eigen::Isometry3d T_left_rect_ = Eigen::Isometry3d::Identity();
  cv::Matx33d K_;

  Features tracked_;
  cv::Mat source_gray_;  ///< The image tracked_.pixels refer to (the last usable frame).
  std::size_t keyframe_features_ = 0;
  Eigen::Isometry3d T_rect0_keyframe_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_rect0_previous_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_previous_current_ = Eigen::Isometry3d::Identity();  ///< Last motion.

  std::vector<VoFrame> frames_;
  std::size_t fallback_frames_ = 0;
};

/// Base poses from camera motion (docs/dataset-format.md, "Frames"):
/// T_world_base(k) = T_world_base0 * T_base_sensor * T_cam0_camk * T_base_sensor^-1, where the
/// sensor is the left camera. T_world_base0 is the base pose at frame 0 (identity, or the first
/// pose of a reference trajectory).
std::vector<Eigen::Isometry3d> base_poses_from_camera(
    const std::vector<Eigen::Isometry3d>& T_cam0_cam,
    const Eigen::Isometry3d& T_base_sensor,
    const Eigen::Isometry3d& T_world_base0 = Eigen::Isometry3d::Identity());

/// Writes base poses as a TUM trajectory (dataset/dataset.hpp's write_tum_poses: atomic, full
/// precision), the k-th pose with the k-th timestamp [s].
/// @throws std::invalid_argument if the counts differ; std::runtime_error if the file cannot be
/// written.
void write_tum_trajectory(const std::filesystem::path& file,
                          const std::vector<double>& timestamps,
                          const std::vector<Eigen::Isometry3d>& T_world_base);

}  // namespace undergrowth::apps
