// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Test support for the stereo and VO tests: a band-limited periodic texture with mip levels, a
/// scene of a textured ground plane (world z = 0, z up) and axis-aligned textured boxes, and a
/// pinhole ray caster that renders a rectified stereo pair with its true disparity.
/// Deterministic for a given seed. Not part of any library. stereo_scene.cpp is compiled with
/// optimisation in every build type, so the suite stays fast under Debug + sanitizers.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "adapters/stereo_calibration.hpp"

namespace undergrowth::testing {

/// A periodic grey texture in [0, 1] of side size * texel metres (size a power of two), pink
/// (1/f) spectrum cut off at `min_wavelength` texels, with box-filtered mip levels for
/// anti-aliased lookups.
class MipTexture {
 public:
  MipTexture(int size, double texel, std::uint64_t seed, double min_wavelength = 3.0);

  /// Texture at (x, y) [m] blurred to `footprint` [m] (the pixel's size on the surface).
  [[nodiscard]] float sample(double x, double y, double footprint) const;

 private:
  [[nodiscard]] float bilinear(int level, double x, double y) const;

  double texel_;
  std::vector<cv::Mat> levels_;
};

/// An axis-aligned box in the world frame [m].
struct Box {
  Eigen::Vector3d min;
  Eigen::Vector3d max;
  float albedo = 0.8f;
};

/// Ground plane z = 0 plus boxes, under a sun. Texture coordinates: ground (x, y); box faces the
/// two in-plane world coordinates, offset per box so boxes do not look alike.
struct Scene {
  std::vector<Box> boxes;
  Eigen::Vector3d sun = Eigen::Vector3d(0.4, 0.3, 0.87).normalized();
  float ground_albedo = 0.9f;
  float ambient = 0.35f;
};

struct StereoFrame {
  cv::Mat left;       ///< CV_8UC1 rectified left image.
  cv::Mat right;      ///< CV_8UC1 rectified right image.
  cv::Mat disparity;  ///< CV_32FC1 true disparity of the left image [px]; NaN on sky.
};

/// The pose of the left camera (OpenCV frame) in the world.
using CameraPose = Eigen::Isometry3d;

/// Renders the rectified pair seen from the left camera pose `T_world_cam` (OpenCV camera frame:
/// x right, y down, z forward; the right camera at +baseline along x) with Gaussian pixel noise
/// of `noise_sigma` grey levels, and the true disparity fx * baseline / depth of each left pixel.
StereoFrame render_stereo(const Scene& scene,
                          const MipTexture& texture,
                          const apps::RectifiedStereo& camera,
                          const CameraPose& T_world_cam,
                          std::mt19937_64& rng,
                          double noise_sigma = 1.0);

/// The camera mounting used by the tests: OpenCV camera axes expressed in the base frame
/// (x forward, y left, z up), pitched down by `pitch` [rad], at `position` [m].
inline Eigen::Isometry3d camera_mount(double pitch, const Eigen::Vector3d& position) {
  const Eigen::Vector3d forward(std::cos(pitch), 0.0, -std::sin(pitch));
  const Eigen::Vector3d right(0.0, -1.0, 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();
  T_base_cam.linear().col(0) = right;
  T_base_cam.linear().col(1) = down;
  T_base_cam.linear().col(2) = forward;
  T_base_cam.translation() = position;
  return T_base_cam;
}

}  // namespace undergrowth::testing
