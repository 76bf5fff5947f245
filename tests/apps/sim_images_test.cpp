// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth simulate --images` (sim::simulate_dataset with ImageOptions): the stereo dataset it
// writes is readable and self-consistent (yaml stereo block = renderer camera, image sizes,
// disparity_true, poses), shares its ground truth and poses with the points dataset of the same
// seed, does not depend on the thread count, and the adapter's SGBM disparity on a rendered
// stubble pair agrees with the rendered truth (DisparityScore, what `undergrowth score-stereo`
// prints for a whole dataset).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "adapters/disparity_score.hpp"
#include "adapters/stereo_calibration.hpp"
#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "dataset/dataset.hpp"
#include "dataset/image_file.hpp"
#include "sim/field_simulator.hpp"
#include "sim/stereo_renderer.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/metrics.hpp"

namespace fs = std::filesystem;
using undergrowth::apps::Dataset;
using undergrowth::apps::DatasetOpenOptions;
using undergrowth::apps::RectifiedStereo;
using undergrowth::apps::StereoMatcher;
using undergrowth::apps::StereoParams;
using undergrowth::apps::StereoPoints;
using undergrowth::apps::StereoRectifier;
using undergrowth::apps::TimedPose;
using undergrowth::sim::ScenarioParams;
using undergrowth::sim::SimulationOptions;
using undergrowth::sim::SimulationSummary;

namespace {

std::string file_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  REQUIRE(in);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

SimulationOptions image_options(int frames, int threads) {
  SimulationOptions options;
  options.start_frame = 30;  // well into the first pass, stubble ahead
  options.max_frames = frames;
  options.threads = threads;
  options.images.enabled = true;
  options.images.downscale = 4;
  options.images.supersample = 1;
  return options;
}

}  // namespace

TEST_CASE("simulate --images writes a consistent stereo dataset", "[sim_images]") {
  const undergrowth::testing::TempDir tmp("undergrowth_sim_images_");
  const ScenarioParams params = undergrowth::sim::scenario("stubble");
  const SimulationSummary summary =
      undergrowth::sim::simulate_dataset(tmp / "images", params, 4, image_options(2, 2));
  CHECK(summary.frames == 2);
  CHECK(summary.points == 0);
  CHECK(summary.truth_density > 0.3);
  CHECK(summary.truth_density < 1.0);  // the sky above the horizon

  const Dataset dataset = Dataset::open(tmp / "images");
  REQUIRE(dataset.is_stereo());
  REQUIRE(dataset.num_frames() == 2);
  REQUIRE(dataset.description().sensor.stereo);
  const undergrowth::apps::StereoCalibration& block = *dataset.description().sensor.stereo;
  const undergrowth::apps::StereoCalibration camera =
      undergrowth::sim::rendered_camera(params.camera, 4);
  CHECK(block.width == 240);
  CHECK(block.height == 150);
  CHECK(block.fx == camera.fx);
  CHECK(block.fy == camera.fy);
  CHECK(block.cx == camera.cx);
  CHECK(block.cy == camera.cy);
  CHECK(block.baseline == params.camera.baseline);
  CHECK(summary.camera.width == block.width);
  CHECK(dataset.description().sensor.T_base_sensor.isApprox(params.camera.T_base_sensor()));

  // Images and truth: sizes and types; the truth's NaNs are the sky, the bottom row is ground at
  // the disparity a pixel ray meets (positive, within the rig's near range).
  for (std::size_t k = 0; k < dataset.num_frames(); ++k) {
    const cv::Mat left = undergrowth::apps::read_image(dataset.left_path(k));
    const cv::Mat right = undergrowth::apps::read_image(dataset.right_path(k));
    const cv::Mat truth = undergrowth::apps::read_image(
        tmp / "images" / "disparity_true" /
        (fs::path(dataset.frame_names()[k]).stem().string() + ".tif"));
    CHECK(left.type() == CV_8UC3);
    CHECK(right.type() == CV_8UC3);
    REQUIRE(truth.type() == CV_32FC1);
    CHECK(left.size() == cv::Size(block.width, block.height));
    CHECK(truth.size() == left.size());
    CHECK(std::isnan(truth.at<float>(0, block.width / 2)));  // sky
    const double bottom = static_cast<double>(truth.at<float>(block.height - 1, block.width / 2));
    // Bottom row: the ray 37 deg below the horizon meets the ground 2-3 m away.
    CHECK(bottom > block.fx * block.baseline / 3.5);
    CHECK(bottom < block.fx * block.baseline / 1.5);
  }

  // poses_true.txt: the render poses, one per frame, within the written poses' attitude jitter.
  const std::vector<TimedPose> written = dataset.poses();
  const std::vector<TimedPose> exact =
      undergrowth::apps::read_tum_poses(tmp / "images" / "poses_true.txt");
  REQUIRE(exact.size() == written.size());
  for (std::size_t k = 0; k < exact.size(); ++k) {
    CHECK(exact[k].timestamp == written[k].timestamp);
    CHECK((exact[k].T_world_base.translation() - written[k].T_world_base.translation()).norm() <
          1e-9);
  }

  // The points dataset of the same seed, route and frames: identical ground truth and poses.
  SimulationOptions points = image_options(2, 1);
  points.images.enabled = false;
  undergrowth::sim::simulate_dataset(tmp / "points", params, 4, points);
  CHECK(file_bytes(tmp / "points" / "ground_truth.tif") ==
        file_bytes(tmp / "images" / "ground_truth.tif"));
  CHECK(file_bytes(tmp / "points" / "poses.txt") == file_bytes(tmp / "images" / "poses.txt"));

  // One thread writes the same files as two.
  undergrowth::sim::simulate_dataset(tmp / "one_thread", params, 4, image_options(2, 1));
  for (const char* file : {"left/000001.png", "right/000001.png", "disparity_true/000001.tif",
                           "dataset.yaml", "poses_true.txt"}) {
    CAPTURE(file);
    CHECK(file_bytes(tmp / "one_thread" / file) == file_bytes(tmp / "images" / file));
  }
}

TEST_CASE("simulate --images rejects bad image options before writing", "[sim_images]") {
  const undergrowth::testing::TempDir tmp("undergrowth_sim_images_");
  const ScenarioParams params = undergrowth::sim::scenario("stubble");
  SimulationOptions options = image_options(1, 1);
  options.images.downscale = 3;
  CHECK_THROWS_AS(undergrowth::sim::simulate_dataset(tmp / "a", params, 1, options),
                  std::invalid_argument);
  options = image_options(1, 1);
  options.images.supersample = 3;
  CHECK_THROWS_AS(undergrowth::sim::simulate_dataset(tmp / "b", params, 1, options),
                  std::invalid_argument);
  CHECK_FALSE(fs::exists(tmp / "a" / "dataset.yaml"));
  CHECK_FALSE(fs::exists(tmp / "b" / "dataset.yaml"));
}

// The adapter's disparity on a rendered stubble pair (quarter resolution, 2x2 rays per pixel,
// matched with the settings `run` uses) against the rendered truth. At 240x150 a stalk is a
// tenth of a pixel and the truth is that of the pixel-centre ray, so a mixed pixel's truth may
// be a stalk while it looks like the soil behind: measured density 53 %, bad(>3 px) 19 %,
// median 0.83 px (seed 2, frame 30). The bounds leave margin for that and still fail for a
// misaligned pair or truth (errors of tens of pixels).
TEST_CASE("Adapter disparity on a rendered stubble pair agrees with the truth", "[sim_images]") {
  const undergrowth::testing::TempDir tmp("undergrowth_sim_images_");
  SimulationOptions options = image_options(1, 2);
  options.images.supersample = 2;
  undergrowth::sim::simulate_dataset(tmp / "pair", undergrowth::sim::scenario("stubble"), 2,
                                     options);
  const Dataset dataset = Dataset::open(tmp / "pair");
  const RectifiedStereo rig =
      undergrowth::apps::rectified_stereo(*dataset.description().sensor.stereo);
  const StereoMatcher matcher(StereoRectifier(rig), undergrowth::apps::stereo_params_for(rig));
  undergrowth::apps::DisparityScore score;
  score.add(matcher, undergrowth::apps::read_image(tmp / "pair" / "disparity_true" / "000000.tif"),
            undergrowth::apps::read_image(dataset.left_path(0)),
            undergrowth::apps::read_image(dataset.right_path(0)));
  REQUIRE(score.considered() > 5000);
  CAPTURE(score.density(), score.bad3_rate(), score.median_abs_error());
  CHECK(score.density() > 0.4);
  CHECK(score.bad3_rate() < 0.25);
  CHECK(score.median_abs_error() < 1.2);
}

// The front end's below-ground filter on a rendered dataset: the points it drops are exactly
// those under the bound (brute-force oracle in the base frame), it keeps every point within
// 0.1 m of the true ground, and it drops nothing when disabled.
TEST_CASE("The stereo front end drops points far below the wheel plane", "[sim_images]") {
  const undergrowth::testing::TempDir tmp("undergrowth_sim_images_");
  undergrowth::sim::simulate_dataset(tmp / "ds", undergrowth::sim::scenario("stubble"), 3,
                                     image_options(1, 2));
  const Dataset dataset = Dataset::open(tmp / "ds");
  const RectifiedStereo rig =
      undergrowth::apps::rectified_stereo(*dataset.description().sensor.stereo);
  const StereoParams params = undergrowth::apps::stereo_params_for(rig);
  const auto truth = dataset.load_ground_truth();
  REQUIRE(truth);
  const Eigen::Isometry3d T_base_sensor = dataset.description().sensor.T_base_sensor;
  const Eigen::Isometry3d T_world_sensor = dataset.poses()[0].T_world_base * T_base_sensor;

  undergrowth::apps::BelowGroundFilter off;
  off.enabled = false;
  undergrowth::apps::StereoFrontEnd all(dataset, params, {}, false, Eigen::Isometry3d::Identity(),
                                        off);
  const std::vector<Eigen::Vector3f> unfiltered = all.process(0).stereo.points;
  REQUIRE(unfiltered.size() > 1000);

  for (const double grade : {15.0, 2.0}) {  // the default, and one that drops many
    undergrowth::apps::BelowGroundFilter filter;
    filter.max_grade_deg = grade;
    filter.margin = grade == 15.0 ? 0.5 : 0.0;
    undergrowth::apps::StereoFrontEnd front(dataset, params, {}, false,
                                            Eigen::Isometry3d::Identity(), filter);
    const undergrowth::apps::StereoFrame frame = front.process(0);
    std::size_t below = 0, near_ground_below = 0;
    const double t = std::tan(grade * 3.14159265358979323846 / 180.0);
    for (const Eigen::Vector3f& p : unfiltered) {
      const Eigen::Vector3d b = T_base_sensor * p.cast<double>();
      if (!(b.z() < -(filter.margin + t * b.head<2>().norm()))) continue;
      ++below;
      const Eigen::Vector3d w = T_world_sensor * p.cast<double>();
      const double g = undergrowth::bilinear(*truth, undergrowth::Position2(w.x(), w.y()));
      if (std::isfinite(g) && std::abs(w.z() - g) < 0.1) ++near_ground_below;
    }
    CAPTURE(grade, below, near_ground_below);
    CHECK(frame.points_below_ground == below);
    CHECK(frame.stereo.points.size() == unfiltered.size() - below);
    if (grade == 15.0) CHECK(near_ground_below == 0);
    if (grade == 2.0) CHECK(below > 0);
  }
  undergrowth::apps::BelowGroundFilter bad;
  bad.max_grade_deg = 90.0;
  CHECK_THROWS_AS(bad.validate(), std::invalid_argument);
  bad.max_grade_deg = 10.0;
  bad.margin = -0.1;
  CHECK_THROWS_AS(bad.validate(), std::invalid_argument);
}
