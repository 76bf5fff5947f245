// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Stereo pairs to point clouds: rectification (StereoRectifier), cv::StereoSGBM disparity,
/// filtering (SGBM's uniqueness and speckle filters, left-right check, a texture and a
/// left-border filter, a range window) and
/// reprojection to 3-D points in the LEFT camera frame (OpenCV: x right, y down, z forward).
///
/// The returned `std::vector<Eigen::Vector3f>` is a point source through
/// undergrowth/traits/eigen.hpp; transform it with T_world_sensor before giving it to the
/// estimator, whose grid is z-up.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "adapters/stereo_calibration.hpp"

namespace cv {
class StereoSGBM;
}

namespace undergrowth::apps {

/// cv::StereoSGBM's parameters. Disparities are in pixels of the image SGBM sees (after
/// `StereoParams::downscale`). Defaults suit a 0.75 m-baseline rig at ~600 px focal length
/// (d = fx * B / z = 450 px / z): disparities [16, 240) px cover depths 1.9 m to 28 m, so the
/// 2-20 m working range is inside with margin.
struct SgbmParams {
  enum class Mode { kSgbm, kHh, kSgbm3Way, kHh4 };

  int min_disparity = 16;     ///< Smallest disparity searched [px] (sets the far limit).
  int num_disparities = 224;  ///< Search width [px]; > 0, a multiple of 16 (sets the near limit).
  int block_size = 5;         ///< Matching block side [px]; odd, 1..11 (5-7 for field texture).
  /// Smoothness penalties for disparity changes of 1 px (P1) and > 1 px (P2), summed over the
  /// block; 0 = OpenCV's recommended 8 (P1) and 32 (P2) * channels * block_size^2. P2 > P1.
  int p1 = 0;
  int p2 = 0;
  int disp12_max_diff = 1;        ///< Left-right consistency [px]; < 0 disables the check.
  int pre_filter_cap = 63;        ///< Clip of the x-derivative prefilter; 1..63.
  int uniqueness_ratio = 10;      ///< Best cost must beat the runner-up by this many percent.
  int speckle_window_size = 100;  ///< Blobs smaller than this [px] are invalidated; 0 disables.
  int speckle_range = 2;          ///< Max disparity step inside a blob [px]; > 0 when filtering.
  Mode mode = Mode::kSgbm3Way;    ///< kSgbm3Way: fast 3-direction variant; kHh: 8 directions.

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Everything from images to points.
struct StereoParams {
  SgbmParams sgbm;
  /// Match at 1/downscale of the rectified resolution (1, 2 or 4) and scale the disparity back:
  /// about downscale^3 times faster (pixels and search width shrink), at coarser depth. SGBM's
  /// disparity limits are divided by `downscale` (rounded so the search still covers them).
  int downscale = 1;
  double min_range = 0.5;   ///< Points closer than this to the left camera centre are dropped [m].
  double max_range = 20.0;  ///< Points farther than this are dropped [m]. > min_range.
  int border = 0;           ///< Ignore this many pixels at each image border [px]. >= 0.
  int stride = 1;           ///< Keep every stride-th pixel in x and y for the points (not the
                            ///< disparity image). >= 1.
  /// Texture filter: a pixel whose grey-level standard deviation over the SGBM block (of the
  /// image SGBM sees) is below this gets no disparity [grey levels, 0..255]; 0 disables. Blank
  /// areas (sky, saturation) give SGBM nothing to match (measurements: docs/stereo.md).
  double min_texture = 1.5;
  /// Left-border filter, with SGBM's left-right check on (SgbmParams::disp12_max_diff >= 0):
  /// drops a left pixel at column x with disparity d unless x - d >= num_disparities (of the
  /// image SGBM sees), where the check runs against a truncated search and passes wrong matches
  /// (docs/stereo.md). Applies to the points only, not to StereoPoints::disparity.
  bool drop_unchecked_left = true;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Output of one stereo pair.
struct StereoPoints {
  /// Points in the left camera frame [m] (the physical camera, rotated back from the rectified
  /// frame; for already rectified input the two coincide), row-major pixel order.
  std::vector<Eigen::Vector3f> points;
  /// Disparity of the rectified left image at full rectified resolution, CV_32FC1 [px];
  /// NaN where SGBM found none or the pixel was filtered (texture, border, range; not the
  /// left-border filter, which removes points only).
  cv::Mat disparity;
  /// The rectified left image, 8-bit gray (what the visual odometry tracks features in).
  cv::Mat left_rectified;
  std::size_t pixels_matched = 0;       ///< Pixels inside the border SGBM gave a disparity.
  std::size_t pixels_out_of_range = 0;  ///< Of those, the ones min_range/max_range dropped.
  std::size_t pixels_unchecked = 0;     ///< In range, dropped by drop_unchecked_left.
};

/// Computes disparities and points for a stream of pairs from one rig. Holds the rectifier and
/// one cv::StereoSGBM. `compute` is const but NOT safe to call from several threads at once
/// (the matcher has internal buffers); use one StereoMatcher per thread.
class StereoMatcher {
 public:
  /// @throws std::invalid_argument on bad params.
  StereoMatcher(StereoRectifier rectifier, const StereoParams& params);

  /// Rectifies both images, matches, filters and reprojects. Images must be CV_8UC1, CV_8UC3
  /// (BGR) or CV_8UC4 (BGRA) of the calibration's input size. `name` labels the pair in error
  /// messages (e.g. "left/000012.png").
  /// @throws std::runtime_error naming `name` on empty images, a wrong type or a wrong size.
  [[nodiscard]] StereoPoints compute(const cv::Mat& left,
                                     const cv::Mat& right,
                                     const std::string& name = "stereo pair") const;

  /// Disparity only, for an already rectified pair (no rectification, no range filter):
  /// CV_32FC1 [px] at the input resolution, NaN where SGBM found none or the texture filter
  /// (StereoParams::min_texture) removed it.
  /// @throws std::runtime_error naming `name` on empty images, a wrong type or a size mismatch
  /// between the two images.
  [[nodiscard]] cv::Mat disparity(const cv::Mat& left_rectified,
                                  const cv::Mat& right_rectified,
                                  const std::string& name = "stereo pair") const;

  /// Reprojects a disparity image of the rectified model into left-camera points, applying the
  /// range, border, left-border and stride filters; pixels the range and border filters drop
  /// are set to NaN in `disparity` (left-border ones are kept there, see drop_unchecked_left).
  [[nodiscard]] StereoPoints reproject(cv::Mat disparity) const;

  [[nodiscard]] const StereoRectifier& rectifier() const noexcept { return rectifier_; }
  [[nodiscard]] const StereoParams& params() const noexcept { return params_; }

 private:
  StereoRectifier rectifier_;
  StereoParams params_;
  cv::Ptr<cv::StereoSGBM> sgbm_;
};

/// One-call helper: StereoMatcher(rectifier, params).compute(left, right, name).
/// Builds a matcher per call; keep a StereoMatcher for streams.
StereoPoints compute_points(const cv::Mat& left,
                            const cv::Mat& right,
                            const StereoRectifier& rectifier,
                            const StereoParams& params = {},
                            const std::string& name = "stereo pair");

/// Converts an image to the 8-bit single-channel image SGBM and the VO read.
/// @throws std::runtime_error naming `name` unless the image is CV_8UC1, CV_8UC3 or CV_8UC4.
cv::Mat to_gray8(const cv::Mat& image, const std::string& name);

}  // namespace undergrowth::apps
