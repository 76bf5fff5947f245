// SPDX-License-Identifier: BSD-3-Clause
#include "sim/stereo_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <limits>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "sim/random.hpp"

namespace undergrowth::sim {
namespace {

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

using Colour = std::array<float, 3>;  // B, G, R in [0, 1]

constexpr std::uint8_t kSky = 255;

// Soil: band-limited fractal value noise. Octave i has lattice spacing kFinest * 2^i and
// amplitude ~ spacing^0.15; an octave fades out as its spacing approaches the pixel footprint
// (full weight at >= 2 footprints, none at <= 1), so distant soil loses contrast smoothly
// instead of aliasing into flicker that would fool the matcher.
class SoilTexture {
 public:
  static constexpr int kOctaves = 9;
  static constexpr double kFinest = 0.004;  // [m]

  explicit SoilTexture(std::uint64_t seed) {
    for (int i = 0; i < kOctaves; ++i) {
      const double spacing = kFinest * std::ldexp(1.0, i);
      octaves_.emplace_back(hash_key(seed, 11, i), spacing);
      spacing_[i] = spacing;
      amplitude_[i] = std::pow(spacing, 0.15);  // nearly flat: crumbs and clods both show
    }
    // Octaves are independent: normalise so the full-detail field has std ~0.25.
    double variance = 0.0;
    for (int i = 0; i < kOctaves; ++i) variance += amplitude_[i] * amplitude_[i];
    const double scale = 0.25 / (std::sqrt(variance) * ValueNoise::standard_deviation());
    for (double& a : amplitude_) a *= scale;
  }

  /// Zero-mean texture value at (x, y) [m] for a pixel footprint [m].
  [[nodiscard]] double operator()(double x, double y, double footprint) const {
    double value = 0.0;
    for (int i = kOctaves - 1; i >= 0; --i) {
      const double w = std::clamp(spacing_[i] / footprint - 1.0, 0.0, 1.0);
      if (w <= 0.0) break;  // finer octaves fade even more
      value += w * amplitude_[i] * octaves_[static_cast<std::size_t>(i)](x, y);
    }
    return value;
  }

 private:
  std::vector<ValueNoise> octaves_;
  double spacing_[kOctaves] = {};
  double amplitude_[kOctaves] = {};
};

struct Shading {
  const Field& field;
  const StereoRenderParams& params;
  const SoilTexture& soil;
  const ValueNoise& soil_tint;  // slow colour variation of the soil (moisture, organic matter)
  const ValueNoise& stalk_noise;
  const ValueNoise& stalk_tone;
  const ValueNoise& tussock_noise;
  Eigen::Vector3d sun;
  double fx;

  [[nodiscard]] double light(const Eigen::Vector3d& normal) const {
    return params.ambient + (1.0 - params.ambient) * std::max(0.0, normal.dot(sun));
  }

  // Colour of what the unit-direction ray `d` hit.
  [[nodiscard]] Colour shade(const RayHit& hit, const Eigen::Vector3d& d) const {
    const Eigen::Vector3d& p = hit.point;
    switch (hit.kind) {
      case SurfaceKind::kGround: {
        const double e = 0.01;
        const double h = field.ground_height(p.x(), p.y());
        const Eigen::Vector3d n =
            Eigen::Vector3d(-(field.ground_height(p.x() + e, p.y()) - h) / e,
                            -(field.ground_height(p.x(), p.y() + e) - h) / e, 1.0)
                .normalized();
        const double cos_incidence = std::max(std::abs(n.dot(d)), 0.1);
        const double footprint = hit.range / fx / cos_incidence;
        const double t = soil(p.x(), p.y(), footprint);
        const double tint = 0.08 * soil_tint(p.x(), p.y());
        const double l = light(n) * std::clamp(1.0 + 2.2 * t, 0.15, 2.0);
        // Dry loam: BGR ~ (0.30, 0.40, 0.50), tint shifts it darker/redder.
        return {static_cast<float>(l * (0.30 - tint)), static_cast<float>(l * (0.40 - tint)),
                static_cast<float>(l * (0.50 - 0.5 * tint))};
      }
      case SurfaceKind::kStalk:
      case SurfaceKind::kStraw: {
        // Stalks face the viewer (horizontal normal against the ray); lying straw faces up-ish.
        Eigen::Vector3d n(-d.x(), -d.y(), hit.kind == SurfaceKind::kStalk ? 0.0 : 1.5);
        if (n.squaredNorm() < 1e-12) n = Eigen::Vector3d::UnitZ();
        n.normalize();
        // Nodes and streaks along a stalk, and a tone per stalk region (age, weathering).
        const double streak = stalk_noise(p.x() * 0.3 + p.z() * 4.0, p.y() * 0.3 - p.z() * 2.0);
        const double tone = stalk_tone(p.x(), p.y());
        // Thin stalks are lit from all sides by the sky: a brighter ambient than the soil.
        const double lit = 0.6 + 0.4 * std::max(0.0, n.dot(sun)) + 0.3 * std::max(0.0, sun.z());
        const double l = lit * (1.0 + 0.25 * streak + 0.2 * tone);
        return {static_cast<float>(l * 0.45), static_cast<float>(l * 0.70),
                static_cast<float>(l * 0.82)};
      }
      case SurfaceKind::kTussock: {
        const Eigen::Vector3d n = Eigen::Vector3d(-d.x(), -d.y(), 1.0).normalized();
        const double leaf = tussock_noise(p.x() + 0.7 * p.z(), p.y() - 0.5 * p.z());
        const double l = light(n) * (1.0 + 0.45 * leaf);
        return {static_cast<float>(l * 0.22), static_cast<float>(l * 0.52),
                static_cast<float>(l * 0.40)};
      }
    }
    return {0.0f, 0.0f, 0.0f};
  }

  [[nodiscard]] static Colour sky(const Eigen::Vector3d& d) {
    const float up = static_cast<float>(std::clamp(d.z(), 0.0, 1.0));
    return {0.92f - 0.1f * up, 0.82f - 0.1f * up, 0.72f - 0.15f * up};
  }
};

std::uint8_t to_byte(double v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

}  // namespace

void StereoRenderParams::validate() const {
  require(downscale == 1 || downscale == 2 || downscale == 4,
          "StereoRenderParams: downscale must be 1, 2 or 4");
  require(supersample == 1 || supersample == 2, "StereoRenderParams: supersample must be 1 or 2");
  require(std::isfinite(max_range) && max_range > 0.0, "StereoRenderParams: max_range must be > 0");
  require(std::isfinite(noise_sigma) && noise_sigma >= 0.0,
          "StereoRenderParams: noise_sigma must be >= 0");
  require(sun.allFinite() && sun.norm() > 0.0, "StereoRenderParams: sun must be a direction");
  require(ambient >= 0.0 && ambient <= 1.0, "StereoRenderParams: ambient must be in [0, 1]");
  require(threads >= 0, "StereoRenderParams: threads must be >= 0");
}

apps::StereoCalibration rendered_camera(const CameraParams& cam, int downscale) {
  require(downscale == 1 || downscale == 2 || downscale == 4,
          "StereoRenderParams: downscale must be 1, 2 or 4");
  const int k = downscale;
  apps::StereoCalibration camera;
  camera.width = cam.width / k;
  camera.height = cam.height / k;
  require(camera.width > 0 && camera.height > 0, "StereoRenderParams: downscale too large");
  camera.fx = cam.fx / k;
  camera.fy = cam.fy / k;
  // Pixel centres: full-resolution pixel c covers [c - 0.5, c + 0.5).
  camera.cx = (cam.cx + 0.5) / k - 0.5;
  camera.cy = (cam.cy + 0.5) / k - 0.5;
  camera.baseline = cam.baseline;
  return camera;
}

StereoRenderer::StereoRenderer(const Field& field, const StereoRenderParams& params)
    : field_(field), params_(params), texture_seed_(hash_key(field.seed(), 0x5e7e0)) {
  params_.validate();
  camera_ = rendered_camera(field.params().camera, params_.downscale);
}

RenderedStereo StereoRenderer::render(const Eigen::Isometry3d& T_world_sensor,
                                      std::uint64_t frame_seed) const {
  const apps::StereoCalibration& c = camera_;
  const int s = params_.supersample;
  const int channels = params_.colour ? 3 : 1;
  RenderedStereo out;
  out.left = cv::Mat(c.height, c.width, params_.colour ? CV_8UC3 : CV_8UC1);
  out.right = cv::Mat(c.height, c.width, out.left.type());
  out.disparity = cv::Mat(c.height, c.width, CV_32FC1);
  out.kind = cv::Mat(c.height, c.width, CV_8UC1);

  const SoilTexture soil(texture_seed_);
  const ValueNoise soil_tint(hash_key(texture_seed_, 1), 2.5);
  const ValueNoise stalk_noise(hash_key(texture_seed_, 2), 0.012);
  const ValueNoise stalk_tone(hash_key(texture_seed_, 3), 0.35);
  const ValueNoise tussock_noise(hash_key(texture_seed_, 4), 0.02);
  const Shading shading{field_,      params_,    soil,          soil_tint,
                        stalk_noise, stalk_tone, tussock_noise, params_.sun.normalized(),
                        c.fx};

  const Eigen::Matrix3d R = T_world_sensor.linear();
  const Eigen::Vector3d forward = R.col(2);
  const Eigen::Vector3d origins[2] = {T_world_sensor.translation(),
                                      T_world_sensor * Eigen::Vector3d(c.baseline, 0.0, 0.0)};
  const double fb = c.fx * c.baseline;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const double inv_samples = 1.0 / (s * s);

  auto render_rows = [&](int worker, int workers) {
    for (int v = worker; v < c.height; v += workers) {
      for (int view = 0; view < 2; ++view) {
        cv::Mat& image = view == 0 ? out.left : out.right;
        std::uint8_t* row = image.ptr<std::uint8_t>(v);
        for (int u = 0; u < c.width; ++u) {
          double sum[3] = {0.0, 0.0, 0.0};
          for (int j = 0; j < s; ++j) {
            for (int i = 0; i < s; ++i) {
              const double x = u + (i + 0.5) / s - 0.5, y = v + (j + 0.5) / s - 0.5;
              const Eigen::Vector3d d =
                  (R * Eigen::Vector3d((x - c.cx) / c.fx, (y - c.cy) / c.fy, 1.0)).normalized();
              const std::optional<RayHit> hit =
                  field_.cast_ray(origins[view], d, params_.max_range);
              const Colour colour = hit ? shading.shade(*hit, d) : Shading::sky(d);
              for (int ch = 0; ch < 3; ++ch) sum[ch] += colour[static_cast<std::size_t>(ch)];
              if (view == 0 && s == 1) {
                out.disparity.at<float>(v, u) =
                    hit ? static_cast<float>(fb / (hit->point - origins[0]).dot(forward)) : nan;
                out.kind.at<std::uint8_t>(v, u) = hit ? static_cast<std::uint8_t>(hit->kind) : kSky;
              }
            }
          }
          if (view == 0 && s > 1) {  // truth from the pixel-centre ray
            const Eigen::Vector3d d =
                (R * Eigen::Vector3d((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0)).normalized();
            const std::optional<RayHit> hit = field_.cast_ray(origins[0], d, params_.max_range);
            out.disparity.at<float>(v, u) =
                hit ? static_cast<float>(fb / (hit->point - origins[0]).dot(forward)) : nan;
            out.kind.at<std::uint8_t>(v, u) = hit ? static_cast<std::uint8_t>(hit->kind) : kSky;
          }
          // Pixel noise keyed by (frame, view, pixel): independent of the thread split.
          Stream noise(hash_key(frame_seed, view, static_cast<std::int64_t>(v) * c.width + u));
          if (channels == 3) {
            for (int ch = 0; ch < 3; ++ch) {
              row[3 * u + ch] =
                  to_byte(255.0 * sum[ch] * inv_samples + params_.noise_sigma * noise.normal());
            }
          } else {
            const double grey = 0.114 * sum[0] + 0.587 * sum[1] + 0.299 * sum[2];  // BGR weights
            row[u] = to_byte(255.0 * grey * inv_samples + params_.noise_sigma * noise.normal());
          }
        }
      }
    }
  };

  int workers =
      params_.threads > 0 ? params_.threads : static_cast<int>(std::thread::hardware_concurrency());
  workers = std::clamp(workers, 1, c.height);
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(workers));
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) {
    pool.emplace_back([&, w] {
      try {
        render_rows(w, workers);
      } catch (...) {
        errors[static_cast<std::size_t>(w)] = std::current_exception();
      }
    });
  }
  try {
    render_rows(0, workers);
  } catch (...) {
    errors[0] = std::current_exception();
  }
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return out;
}

}  // namespace undergrowth::sim
