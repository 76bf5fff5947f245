// SPDX-License-Identifier: BSD-3-Clause
// Rendered stereo pairs of the simulated field (apps/sim/stereo_renderer): camera model,
// determinism, geometric consistency of the pair with its true disparity, and SGBM and VO
// meeting the rendered field.

#include "sim/stereo_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "adapters/stereo_points.hpp"
#include "undergrowth/metrics.hpp"

using undergrowth::apps::RectifiedStereo;
using undergrowth::apps::StereoMatcher;
using undergrowth::apps::StereoParams;
using undergrowth::apps::StereoPoints;
using undergrowth::apps::StereoRectifier;
using undergrowth::sim::Field;
using undergrowth::sim::RenderedStereo;
using undergrowth::sim::ScenarioParams;
using undergrowth::sim::StereoRenderer;
using undergrowth::sim::StereoRenderParams;
using undergrowth::sim::SurfaceKind;

namespace {

using undergrowth::median;

// A small bare field (terrain relief, no vegetation) with a hand-placed clump of stalks ahead of
// the camera, viewed from a vehicle at the origin heading +x.
ScenarioParams small_scenario(const std::string& name = "bare") {
  ScenarioParams params = undergrowth::sim::scenario(name);
  params.extent = Eigen::AlignedBox2d(Eigen::Vector2d(-2.0, -8.0), Eigen::Vector2d(24.0, 8.0));
  return params;
}

Eigen::Isometry3d sensor_pose(const Field& field, double x, double y, double yaw) {
  return field.settle_vehicle(x, y, yaw) * field.T_base_sensor();
}

double grey(const cv::Mat& image, double u, double v) {
  cv::Mat patch;
  cv::getRectSubPix(image, cv::Size(1, 1),
                    cv::Point2f(static_cast<float>(u), static_cast<float>(v)), patch, CV_32F);
  return static_cast<double>(patch.at<float>(0, 0));
}

}  // namespace

TEST_CASE("StereoRenderParams validate", "[renderer]") {
  StereoRenderParams params;
  CHECK_NOTHROW(params.validate());
  params.downscale = 3;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
  params = StereoRenderParams{};
  params.supersample = 4;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
  params = StereoRenderParams{};
  params.ambient = 1.5;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
}

TEST_CASE("Rendered pairs: camera, determinism, sky and geometric consistency", "[renderer]") {
  Field field(small_scenario(), 5);
  for (int i = 0; i < 12; ++i) {  // a row of stalks 6 m ahead, across the view
    const Eigen::Vector2d base(1.9 + 6.0, -2.0 + 0.33 * i);
    field.add_stalk(base, field.ground_height(base.x(), base.y()) + 0.35, 0.01);
  }
  StereoRenderParams params;
  params.downscale = 4;
  params.noise_sigma = 0.0;
  params.colour = false;
  params.threads = 1;
  const StereoRenderer renderer(field, params);
  const undergrowth::apps::StereoCalibration& camera = renderer.camera();
  const undergrowth::sim::CameraParams& full = field.params().camera;
  CHECK(camera.width == full.width / 4);
  CHECK(camera.height == full.height / 4);
  CHECK(camera.fx == Approx(full.fx / 4));
  CHECK(camera.cx == Approx((full.cx + 0.5) / 4 - 0.5));
  CHECK(camera.baseline == full.baseline);

  // Deterministic, whatever the thread count.
  const Eigen::Isometry3d T_world_sensor = sensor_pose(field, 0.0, 0.0, 0.0);
  StereoRenderParams three = params;
  three.threads = 3;
  const RenderedStereo pair = renderer.render(T_world_sensor, 1);
  const RenderedStereo again = StereoRenderer(field, three).render(T_world_sensor, 1);
  REQUIRE(pair.left.type() == CV_8UC1);
  REQUIRE(pair.left.size() == cv::Size(camera.width, camera.height));
  REQUIRE(pair.disparity.type() == CV_32FC1);
  CHECK(cv::norm(pair.left, again.left, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(pair.right, again.right, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(pair.kind, again.kind, cv::NORM_INF) == 0.0);

  // Sky exactly where there is no truth; the top rows (above the horizon) are sky, the bottom
  // rows ground; the stalk row shows up.
  std::size_t sky = 0, stalks = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const bool is_sky = pair.kind.at<std::uint8_t>(v, u) == 255;
      CHECK(is_sky == !std::isfinite(pair.disparity.at<float>(v, u)));
      sky += is_sky ? 1 : 0;
      stalks += pair.kind.at<std::uint8_t>(v, u) == static_cast<std::uint8_t>(SurfaceKind::kStalk);
    }
  }
  CHECK(pair.kind.at<std::uint8_t>(0, camera.width / 2) == 255);
  CHECK(pair.kind.at<std::uint8_t>(camera.height - 1, camera.width / 2) ==
        static_cast<std::uint8_t>(SurfaceKind::kGround));
  CHECK(sky > 0);
  CHECK(stalks > 20);

  // The true disparity maps each visible ground pixel onto the same surface in the right image:
  // right(u - d, v) == left(u, v), while the wrong sign does not.
  std::vector<double> matched, wrong;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const double d = static_cast<double>(pair.disparity.at<float>(v, u));
      if (pair.kind.at<std::uint8_t>(v, u) != 0 || !(d > 0.0)) continue;
      if (u - d < 1.0 || u + d > camera.width - 2.0) continue;
      const double left = pair.left.at<std::uint8_t>(v, u);
      matched.push_back(std::abs(grey(pair.right, u - d, v) - left));
      wrong.push_back(std::abs(grey(pair.right, u + d, v) - left));
    }
  }
  REQUIRE(matched.size() > 1000);
  CAPTURE(median(matched), median(wrong));
  CHECK(median(matched) < 2.0);
  CHECK(median(wrong) > 3.0 * median(matched) + 2.0);
}

// Figures: SGBM with the adapter's defaults on rendered fields at half resolution; printed.
TEST_CASE("SGBM meets the rendered field", "[renderer]") {
  Field field(small_scenario("bare"), 9);
  StereoRenderParams params;
  params.downscale = 4;
  const StereoRenderer renderer(field, params);
  const RenderedStereo pair = renderer.render(sensor_pose(field, 0.0, 0.0, 0.0), 3);

  const RectifiedStereo rig = undergrowth::apps::rectified_stereo(renderer.camera());
  StereoParams stereo;  // the 960x600 defaults, scaled to 1/4: d in [4, 60)
  stereo.sgbm.min_disparity = 4;
  stereo.sgbm.num_disparities = 64;
  stereo.max_range = 1e6;
  const StereoPoints out =
      StereoMatcher(StereoRectifier(rig), stereo).compute(pair.left, pair.right);
  std::vector<double> error;
  std::size_t considered = 0, bad = 0;
  for (int v = 0; v < rig.height; ++v) {
    for (int u = 68; u < rig.width; ++u) {
      const float truth = pair.disparity.at<float>(v, u);
      if (!(truth >= 5.0f && truth < 68.0f)) continue;
      ++considered;
      const float d = out.disparity.at<float>(v, u);
      if (!std::isfinite(d)) continue;
      error.push_back(std::abs(static_cast<double>(d - truth)));
      bad += error.back() > 1.0 ? 1 : 0;
    }
  }
  const double density = static_cast<double>(error.size()) / static_cast<double>(considered);
  const double bad_rate = static_cast<double>(bad) / static_cast<double>(error.size());
  WARN("Rendered bare field (240x150): bad(>1px) " << 100.0 * bad_rate << " %, median |error| "
                                                   << median(error) << " px, density "
                                                   << 100.0 * density << " %");
  CHECK(density > 0.8);
  CHECK(bad_rate < 0.15);
  CHECK(median(error) < 0.4);
}
