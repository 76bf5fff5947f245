// SPDX-License-Identifier: BSD-3-Clause
#include "apps/stereo_scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace undergrowth::testing {

MipTexture::MipTexture(int size, double texel, std::uint64_t seed, double min_wavelength)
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

float MipTexture::sample(double x, double y, double footprint) const {
  const double level = std::log2(std::max(footprint / texel_, 1.0));
  const double max_level = static_cast<double>(levels_.size() - 1);
  const double l = std::min(level, max_level);
  const int l0 = static_cast<int>(std::floor(l));
  const int l1 = std::min(l0 + 1, static_cast<int>(levels_.size()) - 1);
  const float a = static_cast<float>(l - l0);
  const float v0 = bilinear(l0, x, y);
  return a > 0.0f ? (1.0f - a) * v0 + a * bilinear(l1, x, y) : v0;
}

float MipTexture::bilinear(int level, double x, double y) const {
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

namespace {

// The ray caster uses plain scalars, not Eigen, in its per-pixel loop.
struct Hit {
  double t = std::numeric_limits<double>::infinity();  // ray parameter (direction unnormalised)
  double normal[3] = {0.0, 0.0, 1.0};
  double u = 0.0, v = 0.0;  // texture coordinates [m]
  float albedo = 0.0f;
};

struct FlatBox {
  double lo[3], hi[3];
  float albedo;
};

void intersect_box(const FlatBox& box, int index, const double* o, const double* d, Hit& hit) {
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int axis = -1;
  double sign = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < box.lo[a] || o[a] > box.hi[a]) return;
      continue;
    }
    double t0 = (box.lo[a] - o[a]) / d[a], t1 = (box.hi[a] - o[a]) / d[a];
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
    if (t1 < t_far) t_far = t1;
  }
  if (axis < 0 || t_near > t_far || t_near <= 1e-9 || t_near >= hit.t) return;
  hit.t = t_near;
  hit.normal[0] = hit.normal[1] = hit.normal[2] = 0.0;
  hit.normal[axis] = sign;
  const double p[3] = {o[0] + t_near * d[0], o[1] + t_near * d[1], o[2] + t_near * d[2]};
  const double offset = 37.0 * (index + 1);
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
  hit.u = p[a1] + offset;
  hit.v = p[a2] + 0.5 * offset;
  hit.albedo = box.albedo;
}

float shade(const Scene& scene,
            const std::vector<FlatBox>& boxes,
            const MipTexture& texture,
            const double* o,
            const double* d,
            double fx,
            double& depth_t) {
  Hit hit;
  if (d[2] < -1e-12) {
    const double t = -o[2] / d[2];
    if (t > 0.0) {
      hit.t = t;
      hit.u = o[0] + t * d[0];
      hit.v = o[1] + t * d[1];
      hit.albedo = scene.ground_albedo;
    }
  }
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    intersect_box(boxes[i], static_cast<int>(i), o, d, hit);
  }
  depth_t = hit.t;
  const double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!std::isfinite(hit.t)) return 0.75f - 0.2f * static_cast<float>(std::max(0.0, d[2] / length));
  const double* n = hit.normal;
  const double cos_incidence =
      std::max(std::abs(n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / length, 0.15);
  const double footprint = hit.t * length / fx / cos_incidence;
  const float tex = texture.sample(hit.u, hit.v, footprint);
  const double sun = n[0] * scene.sun.x() + n[1] * scene.sun.y() + n[2] * scene.sun.z();
  const float lambert = static_cast<float>(std::max(0.0, sun));
  return hit.albedo * (0.3f + 0.7f * tex) * (scene.ambient + (1.0f - scene.ambient) * lambert);
}

cv::Mat render_view(const Scene& scene,
                    const MipTexture& texture,
                    const apps::RectifiedStereo& camera,
                    const CameraPose& T_world_cam,
                    cv::Mat* depth_out) {
  cv::Mat image(camera.height, camera.width, CV_32FC1);
  cv::Mat depth(camera.height, camera.width, CV_32FC1);
  std::vector<FlatBox> boxes;
  for (const Box& b : scene.boxes) {
    boxes.push_back(
        {{b.min.x(), b.min.y(), b.min.z()}, {b.max.x(), b.max.y(), b.max.z()}, b.albedo});
  }
  double R[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R[i][j] = T_world_cam.linear()(i, j);
  }
  const double o[3] = {T_world_cam.translation().x(), T_world_cam.translation().y(),
                       T_world_cam.translation().z()};
  cv::parallel_for_(cv::Range(0, camera.height), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      auto* out = image.ptr<float>(r);
      auto* z = depth.ptr<float>(r);
      const double y_cam = (r - camera.cy) / camera.fy;
      for (int c = 0; c < camera.width; ++c) {
        // Ray through the pixel centre; camera-frame direction has z = 1, so t is the depth.
        const double x_cam = (c - camera.cx) / camera.fx;
        const double d[3] = {R[0][0] * x_cam + R[0][1] * y_cam + R[0][2],
                             R[1][0] * x_cam + R[1][1] * y_cam + R[1][2],
                             R[2][0] * x_cam + R[2][1] * y_cam + R[2][2]};
        double t = 0.0;
        out[c] = shade(scene, boxes, texture, o, d, camera.fx, t);
        z[c] = std::isfinite(t) ? static_cast<float>(t) : std::numeric_limits<float>::quiet_NaN();
      }
    }
  });
  if (depth_out) *depth_out = depth;
  return image;
}

cv::Mat to_8bit(const cv::Mat& image, std::mt19937_64& rng, double noise_sigma) {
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

}  // namespace

StereoFrame render_stereo(const Scene& scene,
                          const MipTexture& texture,
                          const apps::RectifiedStereo& camera,
                          const CameraPose& T_world_cam,
                          std::mt19937_64& rng,
                          double noise_sigma) {
  CameraPose T_world_right = T_world_cam;
  T_world_right.translation() += T_world_cam.linear() * Eigen::Vector3d(camera.baseline, 0, 0);
  cv::Mat depth;
  const cv::Mat left = render_view(scene, texture, camera, T_world_cam, &depth);
  const cv::Mat right = render_view(scene, texture, camera, T_world_right, nullptr);
  StereoFrame frame;
  frame.left = to_8bit(left, rng, noise_sigma);
  frame.right = to_8bit(right, rng, noise_sigma);
  frame.disparity = cv::Mat(depth.size(), CV_32FC1);
  const double fb = camera.fx * camera.baseline;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      frame.disparity.at<float>(r, c) = static_cast<float>(fb / depth.at<float>(r, c));
    }
  }
  return frame;
}

}  // namespace undergrowth::testing
