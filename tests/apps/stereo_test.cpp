// SPDX-License-Identifier: BSD-3-Clause
// Stereo adapter: calibration loading, rectification, SGBM disparity, filtering, reprojection.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "adapters/stereo_calibration.hpp"
#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "apps/stereo_scene.hpp"
#include "dataset/dataset.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using undergrowth::apps::compute_points;
using undergrowth::apps::load_opencv_stereo_calibration;
using undergrowth::apps::load_ros_stereo_calibration;
using undergrowth::apps::RawStereoCalibration;
using undergrowth::apps::RectifiedStereo;
using undergrowth::apps::StereoMatcher;
using undergrowth::apps::StereoParams;
using undergrowth::apps::StereoPoints;
using undergrowth::apps::StereoRectifier;

namespace {

// Smooth random texture, CV_8UC1, values spread over most of [0, 255].
cv::Mat random_texture(int rows, int cols, std::uint64_t seed, double blur_sigma = 1.2) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  cv::Mat noise(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) noise.at<float>(r, c) = uniform(rng);
  }
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), blur_sigma);
  cv::normalize(noise, noise, 0.0, 255.0, cv::NORM_MINMAX);
  cv::Mat out;
  noise.convertTo(out, CV_8UC1);
  return out;
}

RectifiedStereo small_rig() {
  RectifiedStereo rig;
  rig.width = 160;
  rig.height = 120;
  rig.fx = 100.0;
  rig.fy = 100.0;
  rig.cx = 79.5;
  rig.cy = 59.5;
  rig.baseline = 0.5;
  return rig;
}

StereoParams small_params() {
  StereoParams params;
  params.sgbm.min_disparity = 0;
  params.sgbm.num_disparities = 48;
  params.sgbm.block_size = 5;
  params.max_range = 50.0;
  return params;
}

// A fronto-parallel textured plane at disparity d: left(u) = T(u), right(u) = T(u + d), so the
// right image shows left pixel u at column u - d. Sub-pixel d uses bilinear resampling.
struct PlanePair {
  cv::Mat left, right;
};
PlanePair plane_pair(const RectifiedStereo& rig, double d, std::uint64_t seed) {
  const cv::Mat texture = random_texture(rig.height, rig.width + 64, seed);
  PlanePair pair;
  pair.left = texture(cv::Rect(0, 0, rig.width, rig.height)).clone();
  const cv::Matx23d shift(1.0, 0.0, d, 0.0, 1.0, 0.0);  // dst(u) = src(u + d)
  cv::warpAffine(texture, pair.right, shift, cv::Size(rig.width, rig.height),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
  return pair;
}

using undergrowth::median;

// A file name in this test run's temporary directory (removed at exit).
std::string temp_path(const std::string& name) {
  static const undergrowth::testing::TempDir dir("undergrowth_stereo_test_");
  return (dir / name).string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

}  // namespace

TEST_CASE("RectifiedStereo validates its fields", "[stereo]") {
  RectifiedStereo rig = small_rig();
  CHECK_NOTHROW(rig.validate());
  rig.baseline = 0.0;
  CHECK_THROWS_AS(rig.validate(), std::invalid_argument);
  rig = small_rig();
  rig.fx = -1.0;
  CHECK_THROWS_AS(rig.validate(), std::invalid_argument);
  rig = small_rig();
  rig.width = 0;
  CHECK_THROWS_AS(StereoRectifier(rig), std::invalid_argument);

  StereoParams params = small_params();
  params.sgbm.num_disparities = 40;  // not a multiple of 16
  CHECK_THROWS_AS(StereoMatcher(StereoRectifier(small_rig()), params), std::invalid_argument);
  params = small_params();
  params.sgbm.block_size = 4;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
  params = small_params();
  params.max_range = params.min_range;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
}

TEST_CASE("The dataset's stereo block converts to a RectifiedStereo", "[stereo]") {
  undergrowth::apps::StereoCalibration block;  // dataset.yaml `sensor.stereo`
  block.width = 960;
  block.height = 600;
  block.fx = 600.0;
  block.fy = 601.0;
  block.cx = 480.0;
  block.cy = 300.0;
  block.baseline = 0.75;
  const RectifiedStereo rig = undergrowth::apps::rectified_stereo(block);
  CHECK(rig.size() == cv::Size(960, 600));
  CHECK(rig.fy == 601.0);
  CHECK(rig.baseline == 0.75);
  const StereoRectifier rectifier(rig);
  CHECK(rectifier.is_identity());
  CHECK(rectifier.R_left_rect().isIdentity(0.0));
  block.baseline = -0.75;
  CHECK_THROWS_AS(undergrowth::apps::rectified_stereo(block), std::invalid_argument);
}

TEST_CASE("stereo_params_for sizes the SGBM search to the rig", "[stereo]") {
  RectifiedStereo design = small_rig();
  design.width = 960;
  design.height = 600;
  design.fx = design.fy = 600.0;
  design.baseline = 0.75;
  const StereoParams defaults;
  const StereoParams fitted = undergrowth::apps::stereo_params_for(design);
  CHECK(fitted.sgbm.min_disparity == defaults.sgbm.min_disparity);
  CHECK(fitted.sgbm.num_disparities == defaults.sgbm.num_disparities);
  // Any rig: the search covers fx B / max_depth .. fx B / min_depth.
  const RectifiedStereo rig = small_rig();  // fx B = 50 px m
  const StereoParams p = undergrowth::apps::stereo_params_for(rig, 1.0, 10.0);
  CHECK(p.sgbm.min_disparity == 5);
  CHECK(p.sgbm.num_disparities % 16 == 0);
  CHECK(p.sgbm.min_disparity + p.sgbm.num_disparities >= 50);
  CHECK_NOTHROW(p.validate());
  CHECK_THROWS_AS(undergrowth::apps::stereo_params_for(rig, 2.0, 1.0), std::invalid_argument);
}

TEST_CASE("The left-border filter drops points whose left-right check was truncated", "[stereo]") {
  // Search [0, 48): SGBM matches left columns x >= 48 and checks the right pixel x - d of a
  // match only against left columns >= 48, a complete search only when x - d >= 48.
  const RectifiedStereo rig = small_rig();
  StereoParams params = small_params();
  const cv::Mat disparity(rig.height, rig.width, CV_32FC1, cv::Scalar(20.0f));  // z = 2.5 m
  const StereoPoints on = StereoMatcher(StereoRectifier(rig), params).reproject(disparity.clone());
  const auto wedge = static_cast<std::size_t>(rig.height * (48 + 20));  // x < 68
  const auto all = static_cast<std::size_t>(rig.height * rig.width);
  CHECK(on.points.size() == all - wedge);
  CHECK(on.pixels_unchecked == wedge);
  // Points only: the visual odometry still reads the wedge's disparities.
  CHECK(cv::countNonZero(on.disparity == 20.0f) == rig.height * rig.width);
  for (const Eigen::Vector3f& p : on.points) {
    // Column of the point: u = fx x / z + cx.
    CHECK(rig.fx * static_cast<double>(p.x() / p.z()) + rig.cx > 67.5);
  }
  params.drop_unchecked_left = false;
  CHECK(StereoMatcher(StereoRectifier(rig), params).reproject(disparity.clone()).points.size() ==
        all);
  // Without the left-right check there is nothing to complete: the filter is off.
  params.drop_unchecked_left = true;
  params.sgbm.disp12_max_diff = -1;
  CHECK(StereoMatcher(StereoRectifier(rig), params).reproject(disparity.clone()).points.size() ==
        all);
  // At 1/2 resolution the 24 px search is rounded up to 32: the bound is x - d >= 2 * 32.
  params.sgbm.disp12_max_diff = 1;
  params.downscale = 2;
  CHECK(StereoMatcher(StereoRectifier(rig), params).reproject(disparity.clone()).points.size() ==
        all - static_cast<std::size_t>(rig.height * (64 + 20)));
}

TEST_CASE("A fronto-parallel plane reprojects to its depth", "[stereo]") {
  const RectifiedStereo rig = small_rig();
  const StereoParams params = small_params();
  const StereoMatcher matcher(StereoRectifier(rig), params);
  // Integer and sub-pixel disparities; depth = fx * baseline / d = 50 / d.
  for (const double d : {20.0, 25.5, 31.25}) {
    const double depth = rig.fx * rig.baseline / d;
    const PlanePair pair = plane_pair(rig, d, 7);
    const StereoPoints out = matcher.compute(pair.left, pair.right);
    CAPTURE(d, out.points.size());
    // SGBM cannot match the left min+num disparities columns, and the left-border filter drops
    // the points of columns x < num + d (StereoParams::drop_unchecked_left); past them the
    // plane is dense.
    const double matchable = static_cast<double>(rig.height) * (rig.width - 48 - d);
    CHECK(static_cast<double>(out.points.size()) > 0.85 * matchable);
    REQUIRE(out.disparity.type() == CV_32FC1);
    REQUIRE(out.disparity.size() == cv::Size(rig.width, rig.height));

    std::vector<double> depth_error, disparity_error;
    std::size_t far_off = 0;
    for (const Eigen::Vector3f& p : out.points) {
      depth_error.push_back(std::abs(static_cast<double>(p.z()) - depth));
      if (std::abs(static_cast<double>(p.z()) - depth) > 0.03 * depth) ++far_off;
    }
    for (int r = 0; r < out.disparity.rows; ++r) {
      for (int c = 0; c < out.disparity.cols; ++c) {
        const float v = out.disparity.at<float>(r, c);
        if (std::isfinite(v)) disparity_error.push_back(std::abs(static_cast<double>(v) - d));
      }
    }
    CHECK(median(depth_error) < 0.01 * depth);
    CHECK(median(disparity_error) < 0.15);
    CHECK(static_cast<double>(far_off) < 0.02 * static_cast<double>(out.points.size()));

    // x and y follow the pinhole model: the points fill the plane's visible rectangle.
    for (const Eigen::Vector3f& p : out.points) {
      const double u = rig.cx + rig.fx * p.x() / p.z(), v = rig.cy + rig.fy * p.y() / p.z();
      REQUIRE(u > -0.5);
      REQUIRE(u < rig.width - 0.5);
      REQUIRE(v > -0.5);
      REQUIRE(v < rig.height - 0.5);
    }
    // The result is a point source.
    static_assert(undergrowth::traits::is_point_source_v<std::vector<Eigen::Vector3f>>);
    CHECK(undergrowth::traits::size(out.points) == out.points.size());
  }
}

// small_params() without the left-border filter, so that the range, border and stride oracles
// below see every matched pixel (that filter has its own test).
StereoParams range_params() {
  StereoParams params = small_params();
  params.drop_unchecked_left = false;
  return params;
}

TEST_CASE("The range filter drops exactly the pixels outside [min_range, max_range]", "[stereo]") {
  const RectifiedStereo rig = small_rig();
  const double d = 25.0;  // depth 2 m; ranges 2 .. ~2.9 m towards the corners
  const PlanePair pair = plane_pair(rig, d, 11);

  StereoParams all = range_params();
  const StereoPoints unfiltered =
      StereoMatcher(StereoRectifier(rig), all).compute(pair.left, pair.right);
  StereoParams window = range_params();
  window.min_range = 2.1;
  window.max_range = 2.5;
  const StereoPoints filtered =
      StereoMatcher(StereoRectifier(rig), window).compute(pair.left, pair.right);

  // Brute-force oracle on the unfiltered disparity.
  std::size_t expected_kept = 0, expected_dropped = 0;
  for (int r = 0; r < unfiltered.disparity.rows; ++r) {
    for (int c = 0; c < unfiltered.disparity.cols; ++c) {
      const float v = unfiltered.disparity.at<float>(r, c);
      if (!std::isfinite(v)) {
        CHECK(!std::isfinite(filtered.disparity.at<float>(r, c)));
        continue;
      }
      const double z = rig.fx * rig.baseline / v;
      const Eigen::Vector3d p((c - rig.cx) * z / rig.fx, (r - rig.cy) * z / rig.fy, z);
      const bool keep = p.norm() >= window.min_range && p.norm() <= window.max_range;
      (keep ? expected_kept : expected_dropped) += 1;
      CHECK(std::isfinite(filtered.disparity.at<float>(r, c)) == keep);
    }
  }
  CHECK(expected_kept > 1000);
  CHECK(expected_dropped > 1000);
  CHECK(filtered.points.size() == expected_kept);
  CHECK(filtered.pixels_out_of_range == expected_dropped);
  CHECK(filtered.pixels_matched == unfiltered.pixels_matched);
  for (const Eigen::Vector3f& p : filtered.points) {
    CHECK(p.norm() >= window.min_range - 1e-4);
    CHECK(p.norm() <= window.max_range + 1e-4);
  }

  SECTION("nothing survives a window in front of the plane") {
    StereoParams near = range_params();
    near.max_range = 1.9;
    const StereoPoints none =
        StereoMatcher(StereoRectifier(rig), near).compute(pair.left, pair.right);
    CHECK(none.points.empty());
    CHECK(none.pixels_out_of_range == none.pixels_matched);
  }
  SECTION("stride and border thin the points, not the disparity") {
    StereoParams thin = range_params();
    thin.stride = 2;
    thin.border = 10;
    const StereoPoints out =
        StereoMatcher(StereoRectifier(rig), thin).compute(pair.left, pair.right);
    std::size_t on_grid = 0;
    for (int r = 10; r < rig.height - 10; r += 2) {
      for (int c = 10; c < rig.width - 10; c += 2) {
        if (std::isfinite(out.disparity.at<float>(r, c))) ++on_grid;
      }
    }
    CHECK(out.points.size() == on_grid);
    for (int c = 0; c < rig.width; ++c) CHECK(!std::isfinite(out.disparity.at<float>(5, c)));
  }
}

TEST_CASE("Matching at half resolution keeps the depth", "[stereo]") {
  const RectifiedStereo rig = small_rig();
  StereoParams params = small_params();
  params.downscale = 2;
  const double d = 24.0;
  const PlanePair pair = plane_pair(rig, d, 5);
  const StereoPoints out =
      StereoMatcher(StereoRectifier(rig), params).compute(pair.left, pair.right);
  REQUIRE(out.disparity.size() == cv::Size(rig.width, rig.height));
  std::vector<double> error;
  for (const Eigen::Vector3f& p : out.points) error.push_back(std::abs(p.z() - 50.0 / d));
  CHECK(out.points.size() > 8000);
  CHECK(median(error) < 0.03 * 50.0 / d);
}

TEST_CASE("Images that do not fit the calibration throw, naming the image", "[stereo]") {
  const RectifiedStereo rig = small_rig();
  const StereoMatcher matcher(StereoRectifier(rig), small_params());
  const PlanePair pair = plane_pair(rig, 20.0, 3);

  const cv::Mat narrow = pair.right(cv::Rect(0, 0, rig.width - 10, rig.height)).clone();
  CHECK_THROWS_WITH(matcher.compute(pair.left, narrow, "right/000007.png"),
                    Contains("right/000007.png") && Contains("150x120") && Contains("160x120"));
  CHECK_THROWS_AS(matcher.compute(narrow, narrow), std::runtime_error);
  CHECK_THROWS_AS(matcher.disparity(pair.left, narrow), std::runtime_error);

  cv::Mat wide16;
  pair.left.convertTo(wide16, CV_16UC1);
  CHECK_THROWS_WITH(matcher.compute(wide16, pair.right, "pair 3"),
                    Contains("pair 3") && Contains("unsupported image type"));
  cv::Mat floats;
  pair.left.convertTo(floats, CV_32FC1);
  CHECK_THROWS_AS(matcher.compute(pair.left, floats), std::runtime_error);
  CHECK_THROWS_AS(matcher.compute(cv::Mat(), pair.right), std::runtime_error);

  // Colour input is accepted (converted to grey).
  cv::Mat left_bgr, right_bgr;
  cv::cvtColor(pair.left, left_bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(pair.right, right_bgr, cv::COLOR_GRAY2BGR);
  CHECK(matcher.compute(left_bgr, right_bgr).points.size() > 1000);
}

// ---- raw pairs: full calibrations ------------------------------------------------------------

namespace {

// A raw rig: two distorted cameras, the right one rotated slightly and 0.5 m to the right.
RawStereoCalibration raw_rig() {
  RawStereoCalibration cal;
  cal.image_size = cv::Size(200, 150);
  cal.left.K = cv::Matx33d(160.0, 0.0, 101.0, 0.0, 158.0, 74.0, 0.0, 0.0, 1.0);
  cal.right.K = cv::Matx33d(163.0, 0.0, 98.0, 0.0, 161.0, 77.0, 0.0, 0.0, 1.0);
  cal.left.D = (cv::Mat_<double>(1, 5) << -0.12, 0.03, 0.001, -0.0005, 0.0);
  cal.right.D = (cv::Mat_<double>(1, 5) << -0.10, 0.02, -0.0008, 0.0004, 0.0);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.005), R);
  cal.R = R;
  cal.T = cv::Vec3d(-0.5, 0.01, 0.005);  // p_right = R p_left + T
  return cal;
}

// Renders what one raw camera sees of a textured plane z = depth in the LEFT camera frame.
// T_cam_left maps left-frame points into this camera's frame.
cv::Mat render_plane(const cv::Mat& texture,
                     double texel,
                     const RawStereoCalibration& cal,
                     bool right,
                     double depth) {
  const cv::Matx33d& K = right ? cal.right.K : cal.left.K;
  const cv::Mat& D = right ? cal.right.D : cal.left.D;
  const cv::Matx33d R = right ? cal.R : cv::Matx33d::eye();
  const cv::Vec3d T = right ? cal.T : cv::Vec3d(0, 0, 0);
  std::vector<cv::Point2f> pixels;
  for (int r = 0; r < cal.image_size.height; ++r) {
    for (int c = 0; c < cal.image_size.width; ++c) {
      pixels.emplace_back(static_cast<float>(c), static_cast<float>(r));
    }
  }
  std::vector<cv::Point2f> rays;  // normalised, undistorted camera coordinates
  cv::undistortPoints(pixels, rays, K, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-9));
  // Camera centre and rays in the left frame: p_left = R^T (p_cam - T).
  const cv::Matx33d Rt = R.t();
  const cv::Vec3d centre = -(Rt * T);
  cv::Mat map_x(cal.image_size, CV_32FC1), map_y(cal.image_size, CV_32FC1);
  for (int i = 0; i < static_cast<int>(rays.size()); ++i) {
    const cv::Vec3d dir = Rt * cv::Vec3d(rays[static_cast<std::size_t>(i)].x,
                                         rays[static_cast<std::size_t>(i)].y, 1.0);
    const double t = (depth - centre[2]) / dir[2];
    const cv::Vec3d p = centre + t * dir;
    const int r = i / cal.image_size.width, c = i % cal.image_size.width;
    map_x.at<float>(r, c) = static_cast<float>(p[0] / texel + texture.cols / 2.0);
    map_y.at<float>(r, c) = static_cast<float>(p[1] / texel + texture.rows / 2.0);
  }
  cv::Mat image;
  cv::remap(texture, image, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return image;
}

// `cal` is the rig that renders the images (the truth); `rectifier` what the loader made of it.
void check_raw_plane(const StereoRectifier& rectifier, const RawStereoCalibration& cal) {
  const double depth = 3.0;
  const double texel = 0.006;  // ~ half a pixel at 3 m, 160 px focal length
  const cv::Mat texture = random_texture(1200, 1600, 21, 1.5);
  const cv::Mat left = render_plane(texture, texel, cal, false, depth);
  const cv::Mat right = render_plane(texture, texel, cal, true, depth);

  StereoParams params = small_params();
  params.border = 4;
  const StereoPoints out = StereoMatcher(rectifier, params).compute(left, right, "raw pair");
  CAPTURE(out.points.size(), rectifier.rectified().baseline, rectifier.rectified().fx);
  CHECK(out.points.size() > 8000);
  // Points are in the physical LEFT camera frame, where the plane is z = depth. In the rectified
  // frame it would be tilted (R_left_rect is ~1 degree away from identity).
  std::vector<double> error;
  for (const Eigen::Vector3f& p : out.points) error.push_back(std::abs(p.z() - depth));
  CHECK(median(error) < 0.01 * depth);
  std::size_t off = 0;
  for (double e : error) off += e > 0.05 * depth ? 1 : 0;
  CHECK(static_cast<double>(off) < 0.03 * static_cast<double>(error.size()));
}

}  // namespace

TEST_CASE("Raw pairs are rectified with cv::stereoRectify and give left-frame points", "[stereo]") {
  const RawStereoCalibration cal = raw_rig();
  const StereoRectifier rectifier(cal);
  CHECK_FALSE(rectifier.is_identity());
  CHECK(rectifier.input_size() == cal.image_size);
  CHECK(rectifier.rectified().baseline == Approx(cv::norm(cal.T)).epsilon(1e-9));
  CHECK_FALSE(rectifier.R_left_rect().isIdentity(1e-3));
  check_raw_plane(rectifier, cal);
}

TEST_CASE("Rigs that do not rectify to a left-right pair are refused", "[stereo]") {
  RawStereoCalibration swapped = raw_rig();
  swapped.T = -swapped.T;
  swapped.source = "swapped.yaml";
  CHECK_THROWS_WITH(StereoRectifier(swapped), Contains("swapped.yaml") && Contains("+x"));
  RawStereoCalibration vertical = raw_rig();
  vertical.T = cv::Vec3d(0.0, -0.5, 0.0);
  CHECK_THROWS_WITH(StereoRectifier(vertical), Contains("vertical"));
}

TEST_CASE("OpenCV FileStorage calibrations load", "[stereo]") {
  const RawStereoCalibration cal = raw_rig();
  const std::string path = temp_path("opencv_calibration.yaml");
  {
    cv::FileStorage out(path, cv::FileStorage::WRITE);
    out << "image_width" << cal.image_size.width << "image_height" << cal.image_size.height;
    out << "K1" << cv::Mat(cal.left.K) << "D1" << cal.left.D;
    out << "K2" << cv::Mat(cal.right.K) << "D2" << cal.right.D;
    out << "R" << cv::Mat(cal.R) << "T" << cv::Mat(cal.T);
  }
  const RawStereoCalibration loaded = load_opencv_stereo_calibration(path);
  CHECK(loaded.image_size == cal.image_size);
  CHECK(cv::norm(cv::Mat(loaded.left.K), cv::Mat(cal.left.K)) < 1e-12);
  CHECK(cv::norm(cv::Mat(loaded.right.K), cv::Mat(cal.right.K)) < 1e-12);
  CHECK(cv::norm(loaded.left.D, cal.left.D) < 1e-12);
  CHECK(cv::norm(loaded.right.D, cal.right.D) < 1e-12);
  CHECK(cv::norm(cv::Mat(loaded.R), cv::Mat(cal.R)) < 1e-12);
  CHECK(cv::norm(loaded.T - cal.T) < 1e-12);
  check_raw_plane(StereoRectifier(loaded), cal);
}

TEST_CASE("Hand-written OpenCV calibrations load (no %YAML line, lists, split files)", "[stereo]") {
  {
    const std::string intrinsics = temp_path("intrinsics.yml");
    const std::string extrinsics = temp_path("extrinsics.yml");
    write_text(intrinsics,
               "image_size: [200, 150]\n"
               "M1: [160, 0, 101, 0, 158, 74, 0, 0, 1]\n"
               "D1: [-0.12, 0.03, 0.001, -0.0005, 0]\n"
               "M2: [163, 0, 98, 0, 161, 77, 0, 0, 1]\n"
               "D2: [-0.10, 0.02, -0.0008, 0.0004, 0]\n");
    write_text(extrinsics,
               "%YAML:1.0\n---\n"
               "R: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
               "  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
               "T: [-0.75, 0, 0]\n");
    const RawStereoCalibration split = load_opencv_stereo_calibration(intrinsics, extrinsics);
    CHECK(split.image_size == cv::Size(200, 150));
    CHECK(split.left.K(0, 2) == 101.0);
    CHECK(split.right.K(1, 1) == 161.0);
    CHECK(split.T[0] == -0.75);
    CHECK(StereoRectifier(split).rectified().baseline == Approx(0.75));
  }
}

TEST_CASE("OpenCV calibration errors name the file and the problem", "[stereo]") {
  {
    CHECK_THROWS_WITH(load_opencv_stereo_calibration(temp_path("missing.yaml")),
                      Contains("missing.yaml") && Contains("cannot open"));
    const std::string no_k2 = temp_path("no_k2.yaml");
    write_text(no_k2,
               "image_size: [200, 150]\nK1: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nR: [1, 0, 0, 0, 1, 0, 0, "
               "0, 1]\nT: [-1, 0, 0]\n");
    CHECK_THROWS_WITH(load_opencv_stereo_calibration(no_k2),
                      Contains("no_k2.yaml") && Contains("K2"));
    const std::string short_t = temp_path("short_t.yaml");
    write_text(short_t,
               "image_size: [200, 150]\nK1: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nK2: [1, 0, 0, 0, 1, 0, "
               "0, 0, 1]\nR: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nT: [-1, 0]\n");
    CHECK_THROWS_WITH(load_opencv_stereo_calibration(short_t),
                      Contains("short_t.yaml") && Contains("T must have 3 elements"));
    const std::string no_size = temp_path("no_size.yaml");
    write_text(no_size, "K1: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n");
    CHECK_THROWS_WITH(load_opencv_stereo_calibration(no_size),
                      Contains("no_size.yaml") && Contains("image size"));
    const std::string garbage = temp_path("garbage.yaml");
    write_text(garbage, "K1: [1, 2\n  : : :\n");
    CHECK_THROWS_WITH(load_opencv_stereo_calibration(garbage),
                      Contains("garbage.yaml") && Contains("not a readable"));
  }
}

namespace {

std::string ros_matrix(const char* key, int rows, int cols, const double* data) {
  std::string out = std::string(key) + ":\n  rows: " + std::to_string(rows) +
                    "\n  cols: " + std::to_string(cols) + "\n  data: [";
  for (int i = 0; i < rows * cols; ++i) {
    char number[64];
    std::snprintf(number, sizeof number, "%.17g", data[i]);
    out += (i ? ", " : "") + std::string(number);
  }
  return out + "]\n";
}

std::string ros_camera_info(const std::string& name,
                            const cv::Size& size,
                            const cv::Matx33d& K,
                            const cv::Mat& D,
                            const cv::Matx33d& R,
                            const cv::Matx34d& P) {
  std::string out = "image_width: " + std::to_string(size.width) +
                    "\nimage_height: " + std::to_string(size.height) + "\ncamera_name: " + name +
                    "\n";
  out += ros_matrix("camera_matrix", 3, 3, K.val);
  out += "distortion_model: plumb_bob\n";
  out += ros_matrix("distortion_coefficients", 1, static_cast<int>(D.total()), D.ptr<double>());
  out += ros_matrix("rectification_matrix", 3, 3, R.val);
  out += ros_matrix("projection_matrix", 3, 4, P.val);
  return out;
}

// What the ROS calibrator would have written for raw_rig(): OpenCV's rectification of it.
struct RosPair {
  RawStereoCalibration cal = raw_rig();
  cv::Mat R1, R2, P1, P2;
  std::string left_path = temp_path("left.yaml");
  std::string right_path = temp_path("right.yaml");

  RosPair() {
    cv::Mat Q;
    cv::stereoRectify(cal.left.K, cal.left.D, cal.right.K, cal.right.D, cal.image_size, cal.R,
                      cal.T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0, cal.image_size);
    write_text(left_path, left_text());
    write_text(right_path, ros_camera_info("right", cal.image_size, cal.right.K, cal.right.D,
                                           cv::Matx33d(R2), cv::Matx34d(P2)));
  }
  [[nodiscard]] std::string left_text() const {
    return ros_camera_info("left", cal.image_size, cal.left.K, cal.left.D, cv::Matx33d(R1),
                           cv::Matx34d(P1));
  }
};

}  // namespace

TEST_CASE("ROS camera_info pairs load and rectify with their own R and P", "[stereo]") {
  const RosPair ros;
  const RawStereoCalibration& cal = ros.cal;
  const cv::Mat& P1 = ros.P1;
  const std::string& left_path = ros.left_path;
  const std::string& right_path = ros.right_path;
  const RawStereoCalibration loaded = load_ros_stereo_calibration(left_path, right_path);
  REQUIRE(loaded.left.P_rect.has_value());
  REQUIRE(loaded.right.R_rect_camera.has_value());
  CHECK(loaded.image_size == cal.image_size);
  const StereoRectifier rectifier(loaded);
  CHECK(rectifier.rectified().baseline == Approx(cv::norm(cal.T)).epsilon(1e-6));
  CHECK(rectifier.rectified().fx == Approx(P1.at<double>(0, 0)));
  check_raw_plane(rectifier, cal);
}

TEST_CASE("ROS camera_info errors name the file", "[stereo]") {
  const RosPair ros;
  const RawStereoCalibration& cal = ros.cal;
  const std::string& left_path = ros.left_path;
  const std::string& right_path = ros.right_path;
  {
    const std::string bad_model = temp_path("bad_model.yaml");
    std::string text = ros.left_text();
    text.replace(text.find("plumb_bob"), 9, "unified");
    write_text(bad_model, text);
    CHECK_THROWS_WITH(load_ros_stereo_calibration(bad_model, right_path),
                      Contains("bad_model.yaml") && Contains("unified"));
    const std::string other_size = temp_path("other_size.yaml");
    write_text(other_size, ros_camera_info("right", cv::Size(320, 240), cal.right.K, cal.right.D,
                                           cv::Matx33d(ros.R2), cv::Matx34d(ros.P2)));
    CHECK_THROWS_WITH(load_ros_stereo_calibration(left_path, other_size),
                      Contains("other_size.yaml") && Contains("image size"));
    CHECK_THROWS_WITH(load_ros_stereo_calibration(left_path, temp_path("nope.yaml")),
                      Contains("nope.yaml"));
    const std::string truncated = temp_path("truncated.yaml");
    write_text(truncated, "image_width: 200\nimage_height: 150\ncamera_matrix:\n  data: [1, 2]\n");
    CHECK_THROWS_WITH(load_ros_stereo_calibration(truncated, right_path),
                      Contains("truncated.yaml") && Contains("camera_matrix"));
  }
}

TEST_CASE("SGBM on a rendered field scene agrees with the true disparity", "[stereo]") {
  // Half the design rig (480x300, 300 px, 0.75 m): ground from 2 m out, boxes, sky.
  RectifiedStereo rig;
  rig.width = 480;
  rig.height = 300;
  rig.fx = rig.fy = 300.0;
  rig.cx = 239.5;
  rig.cy = 149.5;
  rig.baseline = 0.75;
  undergrowth::testing::Scene scene;
  scene.boxes.push_back({Eigen::Vector3d(5.0, -1.5, 0.0), Eigen::Vector3d(6.0, -0.5, 1.2), 0.8f});
  scene.boxes.push_back({Eigen::Vector3d(8.0, 1.0, 0.0), Eigen::Vector3d(9.0, 2.5, 1.8), 0.8f});
  const undergrowth::testing::MipTexture texture(2048, 0.02, 17);
  std::mt19937_64 rng(3);
  const Eigen::Isometry3d T_world_cam =
      undergrowth::testing::camera_mount(12.0 * 3.14159265358979 / 180.0, {0.0, 0.0, 1.5});
  const undergrowth::testing::StereoFrame frame =
      undergrowth::testing::render_stereo(scene, texture, rig, T_world_cam, rng);

  StereoParams params;
  params.sgbm.min_disparity = 8;
  params.sgbm.num_disparities = 112;
  params.max_range = 25.0;
  const StereoPoints out =
      StereoMatcher(StereoRectifier(rig), params).compute(frame.left, frame.right, "rendered");
  // Over truly visible pixels within 2-25 m, right of the unmatchable band.
  std::vector<double> error;
  std::size_t considered = 0, bad = 0;
  for (int r = 0; r < rig.height; ++r) {
    for (int c = 120; c < rig.width; ++c) {
      const float truth = frame.disparity.at<float>(r, c);
      if (!(truth >= 9.0f && truth <= 112.0f)) continue;
      ++considered;
      const float d = out.disparity.at<float>(r, c);
      if (!std::isfinite(d)) continue;
      error.push_back(std::abs(static_cast<double>(d - truth)));
      if (error.back() > 1.0) ++bad;
    }
  }
  const double density = static_cast<double>(error.size()) / static_cast<double>(considered);
  const double bad_rate = static_cast<double>(bad) / static_cast<double>(error.size());
  WARN("Rendered field: bad(>1px) " << 100.0 * bad_rate << " %, median |error| " << median(error)
                                    << " px, density " << 100.0 * density << " %");
  CHECK(density > 0.85);        // measured 97 %
  CHECK(bad_rate < 0.05);       // measured 1.4 %
  CHECK(median(error) < 0.35);  // measured 0.19 px
}

// ---- a real pair with ground truth -----------------------------------------------------------

namespace {

// Middlebury "Aloe" as shipped by Debian's opencv-doc (OpenCV's samples/data).
fs::path find_aloe() {
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("UNDERGROWTH_OPENCV_DATA")) dirs.emplace_back(env);
  dirs.emplace_back("/usr/share/doc/opencv-doc/examples/data");
  dirs.emplace_back("/usr/share/opencv4/samples/data");
  dirs.emplace_back("/usr/local/share/opencv4/samples/data");
  for (const fs::path& dir : dirs) {
    if (fs::exists(dir / "aloeL.jpg") && fs::exists(dir / "aloeR.jpg") &&
        fs::exists(dir / "aloeGT.png")) {
      return dir;
    }
  }
  return {};
}

}  // namespace

// Figures over the ground truth's valid pixels (GT > 0) right of the 224 columns SGBM cannot
// match: "bad" = |error| > 3 px among pixels the adapter matched, "median" = median |error| over
// them, "density" = share of pixels matched, "bad incl. missing" counts unmatched pixels as bad.
// Release and Debug give the same figures (SGBM runs inside OpenCV). The GT png is
// disparity in pixels at the shipped 1282x1110 resolution (scale x1, 0 = unknown; checked by
// comparing scales 1, 1/2, 1/3, 1/4 against SGBM: only x1 gives a sub-pixel median error).
TEST_CASE("SGBM on Middlebury Aloe (opencv-doc) against its ground truth", "[stereo][aloe]") {
  const fs::path dir = find_aloe();
  if (dir.empty()) {
    FAIL(
        "Middlebury Aloe pair not found: install Debian's opencv-doc package "
        "(/usr/share/doc/opencv-doc/examples/data/aloe{L,R}.jpg, aloeGT.png) or set "
        "UNDERGROWTH_OPENCV_DATA to a folder holding them");
  }
  const cv::Mat left = cv::imread((dir / "aloeL.jpg").string(), cv::IMREAD_COLOR);
  const cv::Mat right = cv::imread((dir / "aloeR.jpg").string(), cv::IMREAD_COLOR);
  const cv::Mat truth = cv::imread((dir / "aloeGT.png").string(), cv::IMREAD_UNCHANGED);
  REQUIRE(!left.empty());
  REQUIRE(truth.type() == CV_8UC1);
  REQUIRE(truth.size() == left.size());

  // Ground-truth disparities are 43..211 px: search [0, 224).
  RectifiedStereo rig;
  rig.width = left.cols;
  rig.height = left.rows;
  rig.fx = rig.fy = 1000.0;  // arbitrary: only disparities are compared
  rig.cx = left.cols / 2.0;
  rig.cy = left.rows / 2.0;
  rig.baseline = 1.0;
  StereoParams params;
  params.sgbm.min_disparity = 0;
  params.sgbm.num_disparities = 224;
  params.max_range = 1e6;
  params.min_range = 0.0;

  struct Figures {
    double bad = 0, median = 0, density = 0, bad_with_missing = 0;
  };
  auto evaluate = [&](const cv::Mat& disparity, int unmatchable_columns) {
    std::vector<double> error;
    std::size_t considered = 0, bad = 0, missing = 0;
    for (int r = 0; r < truth.rows; ++r) {
      for (int c = unmatchable_columns; c < truth.cols; ++c) {
        const int g = truth.at<unsigned char>(r, c);
        if (g == 0) continue;
        ++considered;
        const float d = disparity.at<float>(r, c);
        if (!std::isfinite(d)) {
          ++missing;
          continue;
        }
        const double e = std::abs(static_cast<double>(d) - g);
        error.push_back(e);
        if (e > 3.0) ++bad;
      }
    }
    Figures f;
    f.bad = static_cast<double>(bad) / static_cast<double>(error.size());
    f.median = median(error);
    f.density = static_cast<double>(error.size()) / static_cast<double>(considered);
    f.bad_with_missing = static_cast<double>(bad + missing) / static_cast<double>(considered);
    return f;
  };

  const StereoMatcher full(StereoRectifier(rig), params);
  const Figures f = evaluate(full.compute(left, right, "aloe").disparity, 224);
  params.downscale = 2;
  const StereoMatcher half(StereoRectifier(rig), params);
  const Figures h = evaluate(half.compute(left, right, "aloe").disparity, 224);

  WARN("Aloe full resolution: bad(>3px) "
       << 100.0 * f.bad << " %, median |error| " << f.median << " px, density " << 100.0 * f.density
       << " %, bad incl. missing " << 100.0 * f.bad_with_missing << " %");
  WARN("Aloe matched at 1/2 resolution: bad(>3px) "
       << 100.0 * h.bad << " %, median |error| " << h.median << " px, density " << 100.0 * h.density
       << " %, bad incl. missing " << 100.0 * h.bad_with_missing << " %");
  // Measured (gcc 12, OpenCV 4.6, x86-64; before the texture filter, which costs ~5 points of
  // density, 82.7 % at full resolution): full 2.2 % bad, 0.25 px median, 87.9 % dense,
  // 14.1 % bad or missing; half 3.8 %, 0.375 px, 88.5 %, 14.9 %. Bounds leave ~2x margin.
  CHECK(f.bad < 0.06);
  CHECK(f.median < 0.6);
  CHECK(f.density > 0.80);
  CHECK(f.bad_with_missing < 0.22);
  CHECK(h.bad < 0.08);
  CHECK(h.median < 0.8);
  CHECK(h.density > 0.80);
  CHECK(h.bad_with_missing < 0.24);
}
