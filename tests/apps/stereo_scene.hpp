// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Test support for the stereo and VO tests: a band-limited periodic texture with mip levels, a
/// scene of a textured ground plane (world z = 0, z up) and axis-aligned textured boxes, and a
/// pinhole ray caster that renders a rectified stereo pair with its true disparity.
/// Deterministic for a given seed. Not part of any library.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "adapters/stereo_calibration.hpp"

namespace undergrowth::test {

/// A periodic grey texture in [0, 1] of side size * texel metres, pink (1/f) spectrum with a
/// cut-off at `min_wavelength` texels, with box-filtered mip levels for anti-aliased lookups.
class MipTexture {
 public:
  MipTexture(int size, double texel, std::uint64_t seed, double min_wavelength = 3.0)
      : texel_(texel) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    cv::Mat noise(size, size, CV_32FC1);
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) noise.at<float>(r, c) = normal(rng);
    }
    cv::Mat spectrum;
    cv::dft(noise, spectrum, cv::DFT_COMPLEX_OUTPUT);
    for (int r = 0; r < size; ++r) {
      const int fr = r <= size / 2 ? r : r - size;
      for (int c = 0; c < size; ++c) {
        const int fc = c <= size / 2 ? c : c - size;
        const double f = std::sqrt(static_cast<double>(fr * fr + fc * fc)) / size;  // cycles/texel
        double gain = 0.0;
        if (f > 0.0 && f < 1.0 / min_wavelength) gain = 1.0 / std::max(f, 4.0 / size);
        spectrum.at<cv::Vec2f>(r, c) *= static_cast<float>(gain);
      }
    }
    cv::Mat image;
    cv::dft(spectrum, image, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
    cv::Scalar mean, stddev;
    cv::meanStdDev(image, mean, stddev);
    image = (image - mean[0]) / (4.0 * stddev[0]) + 0.5;  // ~ +-2 sigma in [0, 1]
    cv::min(cv::max(image, 0.0), 1.0, image);
    levels_.push_back(image);
    while (levels_.back().cols > 4) {
      cv::Mat half;
      cv::resize(levels_.back(), half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);  // exact 2x2 means
      levels_.push_back(half);
    }
  }

  /// Texture at (x, y) [m] blurred to `footprint` [m] (the pixel's size on the surface).
  [[nodiscard]] float sample(double x, double y, double footprint) const {
    const double level = std::log2(std::max(footprint / texel_, 1.0));
    const double max_level = static_cast<double>(levels_.size() - 1);
    const double l = std::min(level, max_level);
    const int l0 = static_cast<int>(std::floor(l));
    const int l1 = std::min(l0 + 1, static_cast<int>(levels_.size()) - 1);
    const float a = static_cast<float>(l - l0);
    const float v0 = bilinear(l0, x, y);
    return a > 0.0f ? (1.0f - a) * v0 + a * bilinear(l1, x, y) : v0;
  }

 private:
  [[nodiscard]] float bilinear(int level, double x, double y) const {
    const cv::Mat& m = levels_[static_cast<std::size_t>(level)];
    const double scale = std::ldexp(1.0, level) * texel_;
    const double u = x / scale - 0.5, v = y / scale - 0.5;
    const double fu = std::floor(u), fv = std::floor(v);
    const int n = m.cols;  // square, power of two
    const int c0 = static_cast<int>(static_cast<std::int64_t>(fu) & (n - 1));
    const int r0 = static_cast<int>(static_cast<std::int64_t>(fv) & (n - 1));
    const int c1 = (c0 + 1) & (n - 1), r1 = (r0 + 1) & (n - 1);
    const float au = static_cast<float>(u - fu), av = static_cast<float>(v - fv);
    const float* row0 = m.ptr<float>(r0);
    const float* row1 = m.ptr<float>(r1);
    return (1.0f - av) * ((1.0f - au) * row0[c0] + au * row0[c1]) +
           av * ((1.0f - au) * row1[c0] + au * row1[c1]);
  }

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

namespace detail {

struct Hit {
  double t = std::numeric_limits<double>::infinity();  // ray parameter (direction unnormalised)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double u = 0.0, v = 0.0;  // texture coordinates [m]
  float albedo = 0.0f;
};

inline void intersect_box(
    const Box& box, int index, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) {
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int axis = -1;
  double sign = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < box.min[a] || o[a] > box.max[a]) return;
      continue;
    }
    double t0 = (box.min[a] - o[a]) / d[a], t1 = (box.max[a] - o[a]) / d[a];
    double s = -1.0;  // entering through the min face
    if (t0 > t1) {
      std::swap(t0, t1);
      s = 1.0;
    }
    if (t0 > t_near) {
      t_near = t0;
      axis = a;
      sign = s;
    }
    t_far = std::min(t_far, t1);
  }
  if (axis < 0 || t_near > t_far || t_near <= 1e-9 || t_near >= hit.t) return;
  hit.t = t_near;
  hit.normal = Eigen::Vector3d::Zero();
  hit.normal[axis] = sign;
  const Eigen::Vector3d p = o + t_near * d;
  const double offset = 37.0 * (index + 1);
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
  hit.u = p[a1] + offset;
  hit.v = p[a2] + 0.5 * offset;
  hit.albedo = box.albedo;
}

inline float shade(const Scene& scene,
                   const MipTexture& texture,
                   const Eigen::Vector3d& o,
                   const Eigen::Vector3d& d,
                   double fx,
                   double& depth_t) {
  Hit hit;
  if (d.z() < -1e-12) {
    const double t = -o.z() / d.z();
    if (t > 0.0) {
      hit.t = t;
      const Eigen::Vector3d p = o + t * d;
      hit.u = p.x();
      hit.v = p.y();
      hit.albedo = scene.ground_albedo;
    }
  }
  for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
    intersect_box(scene.boxes[i], static_cast<int>(i), o, d, hit);
  }
  depth_t = hit.t;
  if (!std::isfinite(hit.t)) {
    return 0.75f - 0.2f * static_cast<float>(std::max(0.0, d.normalized().z()));  // sky
  }
  const double length = d.norm();
  const double cos_incidence = std::max(std::abs(hit.normal.dot(d)) / length, 0.15);
  const double footprint = hit.t * length / fx / cos_incidence;
  const float tex = texture.sample(hit.u, hit.v, footprint);
  const float lambert = static_cast<float>(std::max(0.0, hit.normal.dot(scene.sun)));
  return hit.albedo * (0.3f + 0.7f * tex) * (scene.ambient + (1.0f - scene.ambient) * lambert);
}

inline cv::Mat render_view(const Scene& scene,
                           const MipTexture& texture,
                           const apps::RectifiedStereo& camera,
                           const CameraPose& T_world_cam,
                           cv::Mat* depth_out) {
  cv::Mat image(camera.height, camera.width, CV_32FC1);
  cv::Mat depth(camera.height, camera.width, CV_32FC1);
  const Eigen::Matrix3d R = T_world_cam.linear();
  const Eigen::Vector3d o = T_world_cam.translation();
  cv::parallel_for_(cv::Range(0, camera.height), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      auto* out = image.ptr<float>(r);
      auto* z = depth.ptr<float>(r);
      for (int c = 0; c < camera.width; ++c) {
        // Ray through the pixel centre; camera-frame direction has z = 1, so t is the depth.
        const Eigen::Vector3d d_cam((c - camera.cx) / camera.fx, (r - camera.cy) / camera.fy, 1.0);
        const Eigen::Vector3d d = R * d_cam;
        double t = 0.0;
        out[c] = shade(scene, texture, o, d, camera.fx, t);
        z[c] = std::isfinite(t) ? static_cast<float>(t) : std::numeric_limits<float>::quiet_NaN();
      }
    }
  });
  if (depth_out) *depth_out = depth;
  return image;
}

inline cv::Mat to_8bit(const cv::Mat& image, std::mt19937_64& rng, double noise_sigma) {
  std::normal_distribution<double> noise(0.0, noise_sigma);
  cv::Mat out(image.size(), CV_8UC1);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const double v = 255.0 * static_cast<double>(image.at<float>(r, c)) + noise(rng);
      out.at<unsigned char>(r, c) =
          static_cast<unsigned char>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return out;
}

}  // namespace detail

/// Renders the rectified pair seen from the left camera pose `T_world_cam` (OpenCV camera frame:
/// x right, y down, z forward; the right camera at +baseline along x) with Gaussian pixel noise
/// of `noise_sigma` grey levels, and the true disparity fx * baseline / depth of each left pixel.
inline StereoFrame render_stereo(const Scene& scene,
                                 const MipTexture& texture,
                                 const apps::RectifiedStereo& camera,
                                 const CameraPose& T_world_cam,
                                 std::mt19937_64& rng,
                                 double noise_sigma = 1.0) {
  CameraPose T_world_right = T_world_cam;
  T_world_right.translation() += T_world_cam.linear() * Eigen::Vector3d(camera.baseline, 0, 0);
  cv::Mat depth;
  const cv::Mat left = detail::render_view(scene, texture, camera, T_world_cam, &depth);
  const cv::Mat right = detail::render_view(scene, texture, camera, T_world_right, nullptr);
  StereoFrame frame;
  frame.left = detail::to_8bit(left, rng, noise_sigma);
  frame.right = detail::to_8bit(right, rng, noise_sigma);
  frame.disparity = cv::Mat(depth.size(), CV_32FC1);
  const double fb = camera.fx * camera.baseline;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      frame.disparity.at<float>(r, c) = static_cast<float>(fb / depth.at<float>(r, c));
    }
  }
  return frame;
}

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

}  // namespace undergrowth::test
