// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Stereo calibrations and rectification. Three ways in:
///  (a) an already rectified pair described by the dataset's `stereo` block
///  (docs/dataset-format.md):
///      `RectifiedStereo`, no resampling at all;
///  (b) a raw pair with the full calibration of both cameras in an OpenCV FileStorage YAML file
///      (K1, D1, K2, D2, R, T, image size): `load_opencv_stereo_calibration`, rectified with
///      cv::stereoRectify;
///  (c) a raw pair described by two ROS camera_info YAML files (camera_calibration_parsers format),
///      which already carry the rectification R and projection P of each camera:
///      `load_ros_stereo_calibration`.
/// `StereoRectifier` turns any of them into remap tables and a `RectifiedStereo` model.
///
/// Frames follow OpenCV: x right, y down, z forward. The "left camera frame" is the physical left
/// camera; the "rectified frame" is the left camera rotated by the rectification (identity for
/// (a)).

#include <optional>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace undergrowth::apps {

struct StereoCalibration;  // dataset/dataset.hpp: the dataset's `stereo` block

/// Pinhole model of a rectified, horizontal stereo pair (the dataset's `stereo` block). The right
/// camera sits at +baseline along the left camera's x axis; a point at depth z [m] seen at left
/// column u appears at right column u - d with disparity d = fx * baseline / z [px].
struct RectifiedStereo {
  int width = 0;          ///< Image width [px]. > 0.
  int height = 0;         ///< Image height [px]. > 0.
  double fx = 0.0;        ///< Focal length along x [px]. > 0.
  double fy = 0.0;        ///< Focal length along y [px]. > 0.
  double cx = 0.0;        ///< Principal point x [px] (the same in both rectified images).
  double cy = 0.0;        ///< Principal point y [px].
  double baseline = 0.0;  ///< Distance between the optical centres [m]. > 0.

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
  [[nodiscard]] cv::Size size() const noexcept { return {width, height}; }
};

/// The dataset's `stereo` block (dataset/dataset.hpp) as a RectifiedStereo.
/// @throws std::invalid_argument on a bad block (RectifiedStereo::validate).
RectifiedStereo rectified_stereo(const StereoCalibration& block);

/// Distortion models understood for raw pairs.
enum class DistortionModel {
  kPlumbBob,     ///< OpenCV's radial-tangential model (4, 5, 8, 12 or 14 coefficients).
  kEquidistant,  ///< Fisheye (cv::fisheye), 4 coefficients.
};

/// One camera of a raw pair.
struct RawCamera {
  cv::Matx33d K = cv::Matx33d::eye();                  ///< Camera matrix [px].
  cv::Mat D;                                           ///< Distortion, 1xN CV_64F; may be empty.
  DistortionModel model = DistortionModel::kPlumbBob;  ///< How D is interpreted.
  std::optional<cv::Matx33d> R_rect_camera;            ///< Rectification rotation (ROS R).
  std::optional<cv::Matx34d> P_rect;                   ///< Rectified projection (ROS P) [px].
};

/// Full calibration of a raw (unrectified) stereo pair.
struct RawStereoCalibration {
  cv::Size image_size;  ///< Raw image size [px]; both cameras.
  RawCamera left;       ///< The left (reference) camera.
  RawCamera right;      ///< The right camera.
  /// Extrinsics in cv::stereoCalibrate's convention: p_right = R * p_left + T, T in metres.
  /// Unused when both cameras carry R_rect_camera and P_rect (ROS files).
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d T = cv::Vec3d(0.0, 0.0, 0.0);
  std::string source;  ///< File(s) it was read from, for error messages.
};

/// Reads an OpenCV FileStorage YAML file holding K1, D1, K2, D2, R, T and the image size
/// (`image_size: [w, h]`, or `image_width` + `image_height`, or `width` + `height`). Also accepts
/// OpenCV's stereo_calib sample names (M1, M2 for K1, K2) and the split into an intrinsics file
/// and an extrinsics file (give both). The `%YAML:1.0` first line may be missing. T must be in
/// metres: every distance downstream (points, baseline) comes out in T's unit.
/// @throws std::runtime_error naming the file and the missing or malformed entry.
RawStereoCalibration load_opencv_stereo_calibration(const std::string& path,
                                                    const std::string& extrinsics_path = {});

/// Reads a pair of ROS camera_info YAML files (image_width, image_height, camera_matrix,
/// distortion_model, distortion_coefficients, rectification_matrix, projection_matrix).
/// The baseline is -P_right(0,3) / P_right(0,0) [m].
/// @throws std::runtime_error naming the file and the missing or malformed entry.
RawStereoCalibration load_ros_stereo_calibration(const std::string& left_path,
                                                 const std::string& right_path);

/// Maps raw (or already rectified) image pairs onto a rectified pair and owns the resulting
/// pinhole model. Immutable after construction: `rectify` is const and safe from several threads.
class StereoRectifier {
 public:
  /// Identity rectifier for pairs that are already rectified (validates the model).
  /// @throws std::invalid_argument on a bad model.
  explicit StereoRectifier(const RectifiedStereo& rectified);

  /// Rectifier for a raw pair. Without ROS R/P the rectification comes from cv::stereoRectify
  /// (CALIB_ZERO_DISPARITY, `alpha` as there: 0 keeps only valid pixels, 1 keeps all of them).
  /// @throws std::runtime_error (naming calibration.source) on a non-horizontal or degenerate rig.
  explicit StereoRectifier(const RawStereoCalibration& calibration, double alpha = 0.0);

  /// The rectified pinhole model (its size is the rectified image size).
  [[nodiscard]] const RectifiedStereo& rectified() const noexcept { return rectified_; }
  /// Size the input images must have (raw size; equal to the rectified size for identity).
  [[nodiscard]] cv::Size input_size() const noexcept { return input_size_; }
  /// Rotation from the rectified left frame to the physical left camera frame:
  /// p_left = R_left_rect * p_rect. Identity for already rectified pairs.
  [[nodiscard]] const Eigen::Matrix3d& R_left_rect() const noexcept { return R_left_rect_; }
  [[nodiscard]] bool is_identity() const noexcept { return identity_; }

  /// Rectifies one image of the pair (bilinear remap; identity rectifiers return the input,
  /// sharing its pixels). `name` labels the image in error messages (e.g. its file name).
  /// @throws std::runtime_error naming `name` if the image size differs from input_size().
  [[nodiscard]] cv::Mat rectify_left(const cv::Mat& image, const std::string& name = "left") const;
  [[nodiscard]] cv::Mat rectify_right(const cv::Mat& image,
                                      const std::string& name = "right") const;

 private:
  void check_size(const cv::Mat& image, const std::string& name) const;

  RectifiedStereo rectified_;
  cv::Size input_size_;
  Eigen::Matrix3d R_left_rect_ = Eigen::Matrix3d::Identity();
  bool identity_ = true;
  cv::Mat map_left_x_, map_left_y_, map_right_x_, map_right_y_;
};

}  // namespace undergrowth::apps
