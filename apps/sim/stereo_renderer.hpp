// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Rendered stereo images of a simulated field: rectified pairs ray-traced through the same
/// Field geometry (Field::cast_ray) that the point simulator uses, with procedural soil texture
/// (band-limited value noise, so distant soil blurs instead of aliasing), vegetation with its own
/// colour and texture, Lambert lighting under a sun and pixel noise. The true disparity of the
/// left image comes with each pair, so stereo matching and visual odometry can be scored on
/// realistic texture, occlusion and repetition.
///
/// Frames: the sensor is the LEFT camera (OpenCV: x right, y down, z forward); the right camera
/// sits at +baseline along its x axis; world z is up.

#include <cstdint>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "dataset/dataset.hpp"
#include "sim/field_simulator.hpp"

namespace undergrowth::sim {

/// Renderer settings. The camera itself (size, intrinsics, baseline) is the scenario's
/// CameraParams.
struct StereoRenderParams {
  /// Render at 1/downscale of the camera resolution (1, 2 or 4), intrinsics scaled to match:
  /// about downscale^2 times faster.
  int downscale = 1;
  /// Rays per pixel side (1 or 2): 2 averages 2x2 rays per pixel, which anti-aliases thin stalks
  /// at 4x the cost. The true disparity is that of the pixel-centre ray in either case.
  int supersample = 1;
  double max_range = 40.0;                ///< Nothing is drawn beyond this range (sky) [m]. > 0.
  double noise_sigma = 1.5;               ///< Gaussian pixel noise [grey levels, 0..255]. >= 0.
  bool colour = true;                     ///< CV_8UC3 BGR images; false: CV_8UC1 grey.
  Eigen::Vector3d sun{0.35, 0.25, 0.90};  ///< Direction towards the sun, world frame (normalised).
  double ambient = 0.35;                  ///< Share of light that is not from the sun, [0, 1].
  int threads = 0;  ///< Worker threads (0: OpenCV's default). The output does not depend on it.

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// The rectified camera of pairs rendered at 1/downscale of `camera` (the dataset's `stereo`
/// block): size and focal lengths divided by downscale, principal point moved so that pixel
/// centres stay aligned. @throws std::invalid_argument when downscale is not 1, 2 or 4 or the
/// image would be empty.
[[nodiscard]] apps::StereoCalibration rendered_camera(const CameraParams& camera, int downscale);

/// One rendered pair.
struct RenderedStereo {
  cv::Mat left;   ///< Rectified left image: CV_8UC3 (BGR) or CV_8UC1.
  cv::Mat right;  ///< Rectified right image, same type.
  /// True disparity of each left pixel, fx * baseline / depth [px] (depth along the optical
  /// axis of the surface the pixel-centre ray hits), CV_32FC1; NaN where nothing is within
  /// max_range. Occlusion in the right image is not marked.
  cv::Mat disparity;
  cv::Mat kind;  ///< CV_8UC1 SurfaceKind of each left pixel's hit; 255 for sky.
};

/// Renders rectified stereo pairs of a Field. Holds a reference to the field, which must outlive
/// it. `render` is const and safe from several threads.
class StereoRenderer {
 public:
  /// @throws std::invalid_argument on bad params.
  explicit StereoRenderer(const Field& field, const StereoRenderParams& params = {});

  /// The rectified camera of the rendered images (the dataset's `stereo` block), at the
  /// rendered resolution.
  [[nodiscard]] const apps::StereoCalibration& camera() const noexcept { return camera_; }

  /// The pair seen from T_world_sensor (the left camera). `frame_seed` keys the pixel noise.
  /// Deterministic in (field, params, T_world_sensor, frame_seed). O(pixels * supersample^2).
  [[nodiscard]] RenderedStereo render(const Eigen::Isometry3d& T_world_sensor,
                                      std::uint64_t frame_seed) const;

 private:
  const Field& field_;
  StereoRenderParams params_;
  apps::StereoCalibration camera_;
  std::uint64_t texture_seed_;
};

}  // namespace undergrowth::sim
