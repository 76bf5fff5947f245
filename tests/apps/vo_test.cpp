// SPDX-License-Identifier: BSD-3-Clause
// Stereo visual odometry on rendered sequences with known motion.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "adapters/odometry_drift.hpp"
#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "adapters/visual_odometry.hpp"
#include "apps/stereo_scene.hpp"
#include "dataset/dataset.hpp"

using undergrowth::apps::base_poses_from_camera;
using undergrowth::apps::RectifiedStereo;
using undergrowth::apps::StereoMatcher;
using undergrowth::apps::StereoParams;
using undergrowth::apps::StereoPoints;
using undergrowth::apps::StereoRectifier;
using undergrowth::apps::StereoVisualOdometry;
using undergrowth::apps::VoFrame;
using undergrowth::apps::VoParams;
namespace testing = undergrowth::testing;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Half the 960x600, 600 px, 0.75 m rig of docs/dataset-format.md's example stereo block
// (disparity 225 px / depth).
RectifiedStereo vo_rig() {
  RectifiedStereo rig;
  rig.width = 480;
  rig.height = 300;
  rig.fx = 300.0;
  rig.fy = 300.0;
  rig.cx = 239.5;
  rig.cy = 149.5;
  rig.baseline = 0.75;
  return rig;
}

StereoParams vo_stereo_params() {
  StereoParams params;
  params.sgbm.min_disparity = 8;      // depth <= 28 m
  params.sgbm.num_disparities = 112;  // depth >= 1.9 m
  params.max_range = 25.0;
  return params;
}

testing::Scene field_scene() {
  testing::Scene scene;
  auto box = [&scene](double x, double y, double size, double height, float albedo) {
    scene.boxes.push_back({Eigen::Vector3d(x - size / 2, y - size / 2, 0.0),
                           Eigen::Vector3d(x + size / 2, y + size / 2, height), albedo});
  };
  box(5.0, -2.0, 1.0, 1.2, 0.8f);
  box(7.0, 0.2, 0.8, 0.7, 0.7f);
  box(4.0, 3.2, 1.2, 1.6, 0.85f);
  box(9.5, 5.5, 1.0, 1.0, 0.75f);
  box(10.5, 1.0, 1.4, 1.8, 0.8f);
  box(12.0, 6.5, 1.0, 1.3, 0.7f);
  box(13.0, 3.0, 0.8, 0.9, 0.9f);
  box(8.0, 8.0, 1.5, 2.0, 0.8f);
  return scene;
}

// A base driving a left-hand arc at 0.3 m per frame, with small roll, pitch and heave.
Eigen::Isometry3d base_pose(int k) {
  const double step = 0.3, yaw_rate = 0.025;  // [m], [rad] per frame
  const double yaw = yaw_rate * k, radius = step / yaw_rate;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(radius * std::sin(yaw), radius * (1.0 - std::cos(yaw)),
                                    0.02 * std::sin(0.9 * k));
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(0.01 * std::sin(0.5 * k + 1.0), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(0.015 * std::sin(0.7 * k), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

const Eigen::Isometry3d& T_base_cam() {
  static const Eigen::Isometry3d T = testing::camera_mount(12.0 * kPi / 180.0, {0.5, 0.1, 1.5});
  return T;
}

struct Sequence {
  std::vector<testing::StereoFrame> frames;
  std::vector<Eigen::Isometry3d> T_world_base;
};

Sequence render_sequence(int n, std::uint64_t seed) {
  const testing::MipTexture texture(2048, 0.02, seed);
  const testing::Scene scene = field_scene();
  std::mt19937_64 rng(seed + 1);
  Sequence seq;
  for (int k = 0; k < n; ++k) {
    seq.T_world_base.push_back(base_pose(k));
    seq.frames.push_back(
        testing::render_stereo(scene, texture, vo_rig(), base_pose(k) * T_base_cam(), rng));
  }
  return seq;
}

struct Drift {
  double distance = 0;           ///< Camera path length [m].
  double translation = 0;        ///< Final position error / distance.
  double rotation_per_m = 0;     ///< Final rotation error / distance [deg/m].
  double worst_translation = 0;  ///< Max over frames past 1 m of error / distance so far.
};

Drift drift(const std::vector<Eigen::Isometry3d>& estimated,
            const std::vector<Eigen::Isometry3d>& T_world_cam) {
  Drift d;
  for (std::size_t k = 1; k < estimated.size(); ++k) {
    d.distance += (T_world_cam[k].translation() - T_world_cam[k - 1].translation()).norm();
    const Eigen::Isometry3d truth = T_world_cam[0].inverse() * T_world_cam[k];
    const double error = (estimated[k].translation() - truth.translation()).norm();
    if (d.distance > 1.0) d.worst_translation = std::max(d.worst_translation, error / d.distance);
    if (k + 1 == estimated.size()) {
      d.translation = error / d.distance;
      const Eigen::AngleAxisd r(
          Eigen::Matrix3d(truth.linear().transpose() * estimated[k].linear()));
      d.rotation_per_m = std::abs(r.angle()) * 180.0 / kPi / d.distance;
    }
  }
  return d;
}

std::vector<Eigen::Isometry3d> camera_truth(const Sequence& seq) {
  std::vector<Eigen::Isometry3d> out;
  for (const Eigen::Isometry3d& T : seq.T_world_base) out.push_back(T * T_base_cam());
  return out;
}

}  // namespace

TEST_CASE("VoParams validate", "[vo]") {
  VoParams params;
  CHECK_NOTHROW(params.validate());
  params.klt_window = 20;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
  params = VoParams{};
  params.min_depth = 30.0;
  CHECK_THROWS_AS(StereoVisualOdometry(vo_rig(), params), std::invalid_argument);
  params = VoParams{};
  params.min_inliers = 3;
  CHECK_THROWS_AS(params.validate(), std::invalid_argument);
}

TEST_CASE("Base poses follow from camera motion and the mounting", "[vo]") {
  // Oracle: the true camera motion maps to the true base poses exactly.
  std::vector<Eigen::Isometry3d> T_cam0_cam;
  const Eigen::Isometry3d T_world_cam0 = base_pose(0) * T_base_cam();
  for (int k = 0; k < 20; ++k) {
    T_cam0_cam.push_back(T_world_cam0.inverse() * base_pose(k) * T_base_cam());
  }
  const Eigen::Isometry3d start = base_pose(0);
  const std::vector<Eigen::Isometry3d> base =
      base_poses_from_camera(T_cam0_cam, T_base_cam(), start);
  REQUIRE(base.size() == T_cam0_cam.size());
  for (int k = 0; k < 20; ++k) {
    CHECK((base[static_cast<std::size_t>(k)].matrix() - base_pose(k).matrix()).norm() < 1e-9);
  }
  // Identity start: poses relative to the first base pose.
  const std::vector<Eigen::Isometry3d> relative = base_poses_from_camera(T_cam0_cam, T_base_cam());
  CHECK(relative[0].isApprox(Eigen::Isometry3d::Identity()));
  CHECK((relative[19].matrix() - (start.inverse() * base_pose(19)).matrix()).norm() < 1e-9);

  // TUM output goes through the dataset writer and reads back.
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / "undergrowth_vo_test_poses.txt";
  std::vector<double> stamps;
  for (int k = 0; k < 20; ++k) stamps.push_back(0.1 * k);
  undergrowth::apps::write_tum_trajectory(file, stamps, base);
  const std::vector<undergrowth::apps::TimedPose> back = undergrowth::apps::read_tum_poses(file);
  REQUIRE(back.size() == 20);
  CHECK(back[7].timestamp == Approx(0.7));
  CHECK((back[7].T_world_base.matrix() - base[7].matrix()).norm() < 1e-9);
  stamps.pop_back();
  CHECK_THROWS_AS(undergrowth::apps::write_tum_trajectory(file, stamps, base),
                  std::invalid_argument);
}

// Figures: see the WARN output (drift over ~9 m of a 42-degree left arc, 31 frames).
TEST_CASE("Stereo VO on a rendered field tracks the known motion", "[vo]") {
  const int n = 31;
  const Sequence seq = render_sequence(n, 2024);
  const StereoMatcher matcher(StereoRectifier(vo_rig()), vo_stereo_params());
  StereoVisualOdometry vo(vo_rig());
  for (int k = 0; k < n; ++k) {
    const testing::StereoFrame& f = seq.frames[static_cast<std::size_t>(k)];
    const StereoPoints points = matcher.compute(f.left, f.right);
    const VoFrame& out = vo.process(points.left_rectified, points.disparity);
    CAPTURE(k, out.tracks, out.inliers);
    CHECK(out.tracked);
  }
  const Drift d = drift(vo.camera_poses(), camera_truth(seq));
  std::size_t keyframes = 0;
  for (const VoFrame& f : vo.frames()) keyframes += f.keyframe ? 1 : 0;
  WARN("VO drift over " << d.distance << " m: final translation " << 100.0 * d.translation
                        << " % of distance (worst " << 100.0 * d.worst_translation
                        << " %), rotation " << d.rotation_per_m << " deg/m; " << keyframes
                        << " keyframes, " << vo.fallback_frames() << " fallback frames");
  // Measured (gcc 12, OpenCV 4.6; Release and Debug+ASan alike): 0.13 % final, 0.68 % worst,
  // 0.062 deg/m, 14 keyframes. Bounds: ~2.5-8x margin.
  CHECK(vo.fallback_frames() == 0);
  CHECK(d.translation < 0.01);
  CHECK(d.worst_translation < 0.02);
  CHECK(d.rotation_per_m < 0.15);

  // The same trajectory as base poses, against the truth.
  const std::vector<Eigen::Isometry3d> base =
      base_poses_from_camera(vo.camera_poses(), T_base_cam(), seq.T_world_base[0]);
  const double base_error =
      (base.back().translation() - seq.T_world_base.back().translation()).norm();
  CHECK(base_error < 0.03 * d.distance);
}

TEST_CASE("VO falls back to constant velocity over an unusable frame", "[vo]") {
  const int n = 10;
  Sequence seq = render_sequence(n, 99);
  // Frame 5 is blank (lens covered): no features, no disparity.
  seq.frames[5].left.setTo(128);
  seq.frames[5].right.setTo(128);
  const StereoMatcher matcher(StereoRectifier(vo_rig()), vo_stereo_params());
  StereoVisualOdometry vo(vo_rig());
  for (int k = 0; k < n; ++k) {
    const testing::StereoFrame& f = seq.frames[static_cast<std::size_t>(k)];
    const StereoPoints points = matcher.compute(f.left, f.right);
    vo.process(points.left_rectified, points.disparity);
  }
  CHECK(vo.fallback_frames() == 1);
  CHECK_FALSE(vo.frames()[5].tracked);
  CHECK(vo.frames()[6].tracked);  // tracked from frame 4 across the gap
  const Drift d = drift(vo.camera_poses(), camera_truth(seq));
  WARN("VO with a blank frame: final translation " << 100.0 * d.translation << " % of "
                                                   << d.distance << " m");
  CHECK(d.translation < 0.03);
}

TEST_CASE("VO input errors throw", "[vo]") {
  StereoVisualOdometry vo(vo_rig());
  const cv::Mat image(vo_rig().height, vo_rig().width, CV_8UC1, cv::Scalar(100));
  const cv::Mat disparity(vo_rig().height, vo_rig().width, CV_32FC1, cv::Scalar(20.0f));
  CHECK_THROWS_AS(vo.process(image, cv::Mat(disparity.size(), CV_16SC1, cv::Scalar(0))),
                  std::runtime_error);
  CHECK_THROWS_AS(vo.process(image(cv::Rect(0, 0, 100, 100)), disparity), std::runtime_error);
  cv::Mat image16;
  image.convertTo(image16, CV_16UC1);
  CHECK_THROWS_AS(vo.process(image16, disparity), std::runtime_error);
  CHECK(vo.frames().empty());
  // A featureless first frame is accepted; the next featureless frame falls back.
  vo.process(image, disparity);
  vo.process(image, disparity);
  CHECK(vo.frames().size() == 2);
  CHECK(vo.fallback_frames() == 1);
}

// ---- the dataset front end of `undergrowth run` ----------------------------------------------

namespace {

namespace fs = std::filesystem;

// Writes seq as a stereo dataset folder (true base poses in poses.txt) and returns its path.
fs::path write_stereo_dataset(const Sequence& seq, const std::string& name, bool keep_poses) {
  const fs::path dir = fs::temp_directory_path() / ("undergrowth_vo_test_" + name);
  fs::remove_all(dir);
  undergrowth::apps::DatasetDescription description;
  description.vehicle.wheels = {{1.9, 0.62}, {1.9, -0.62}, {0.0, 0.62}, {0.0, -0.62}};
  description.sensor.type = "stereo";
  description.sensor.T_base_sensor = T_base_cam();
  const RectifiedStereo rig = vo_rig();
  undergrowth::apps::StereoCalibration block;
  block.width = rig.width;
  block.height = rig.height;
  block.fx = rig.fx;
  block.fy = rig.fy;
  block.cx = rig.cx;
  block.cy = rig.cy;
  block.baseline = rig.baseline;
  description.sensor.stereo = block;
  undergrowth::apps::DatasetWriter writer(dir, description);
  for (std::size_t k = 0; k < seq.frames.size(); ++k) {
    undergrowth::apps::TimedPose pose;
    pose.timestamp = 0.1 * static_cast<double>(k);
    pose.T_world_base = seq.T_world_base[k];
    writer.add_stereo_frame(pose, seq.frames[k].left, seq.frames[k].right);
  }
  writer.finish();
  if (!keep_poses) fs::remove(dir / "poses.txt");
  return dir;
}

}  // namespace

TEST_CASE("The stereo front end turns dataset frames into points and VO poses", "[vo]") {
  const Sequence seq = render_sequence(6, 7);
  const fs::path with_poses = write_stereo_dataset(seq, "poses", true);
  const fs::path without_poses = write_stereo_dataset(seq, "no_poses", false);
  const undergrowth::apps::Dataset dataset = undergrowth::apps::Dataset::open(with_poses);
  const StereoParams params = undergrowth::apps::stereo_params_for(vo_rig());

  // With poses.txt and no VO: the dataset's poses, points in the sensor frame.
  undergrowth::apps::StereoFrontEnd plain(dataset, params);
  for (std::size_t k = 0; k < 2; ++k) {
    const undergrowth::apps::StereoFrame frame = plain.process(k);
    CHECK(frame.stereo.points.size() > 20000);
    CHECK_FALSE(frame.vo.has_value());
    CHECK(frame.T_world_base.isApprox(seq.T_world_base[k]));
    // Sensor-frame points land on the world ground plane (z = 0) or on boxes (z > 0).
    std::size_t on_ground = 0;
    const Eigen::Isometry3d T_world_sensor = frame.T_world_base * T_base_cam();
    for (const Eigen::Vector3f& p : frame.stereo.points) {
      const Eigen::Vector3d w = T_world_sensor * p.cast<double>();
      if (std::abs(w.z()) < 0.05) ++on_ground;
    }
    CHECK(static_cast<double>(on_ground) > 0.7 * static_cast<double>(frame.stereo.points.size()));
  }
  CHECK_THROWS_AS(plain.process(6), std::out_of_range);

  // Without poses.txt: VO from identity.
  undergrowth::apps::DatasetOpenOptions options;
  options.require_poses = false;
  const undergrowth::apps::Dataset no_poses =
      undergrowth::apps::Dataset::open(without_poses, options);
  CHECK_THROWS_AS(undergrowth::apps::StereoFrontEnd(no_poses, params), std::invalid_argument);
  undergrowth::apps::StereoFrontEnd odometry(no_poses, params, VoParams{}, true);
  Eigen::Isometry3d last = Eigen::Isometry3d::Identity();
  for (std::size_t k = 0; k < 6; ++k) last = odometry.process(k).T_world_base;
  const Eigen::Isometry3d truth = seq.T_world_base.front().inverse() * seq.T_world_base.back();
  CHECK((last.translation() - truth.translation()).norm() < 0.03);
  REQUIRE(odometry.vo().has_value());
  CHECK(odometry.vo()->fallback_frames() == 0);
  CHECK_THROWS_AS(odometry.process(3), std::logic_error);

  // A broken image is named.
  fs::resize_file(without_poses / "right" / "000002.png", 10);
  undergrowth::apps::StereoFrontEnd again(no_poses, params, VoParams{}, true);
  CHECK_THROWS_WITH(again.process(2), Catch::Matchers::Contains("right/000002.png"));
  // An image of another size than the calibration is named too.
  cv::imwrite((without_poses / "left" / "000004.png").string(),
              seq.frames[4].left(cv::Rect(0, 0, 320, 200)));
  CHECK_THROWS_WITH(again.process(4), Catch::Matchers::Contains("left/000004.png") &&
                                          Catch::Matchers::Contains("320x200"));
}

// odometry_drift (what `score-stereo` reports) against drifts known in closed form: a straight
// 20 m drive whose estimate is 2 % too long has 2 % translation drift end to end and over every
// 10 m stretch, and no rotation drift; the same estimate seen from another world frame (any
// rigid transform applied on the left) has the same drift, because only relative motion counts.
TEST_CASE("odometry_drift measures known drifts", "[vo]") {
  std::vector<Eigen::Isometry3d> truth, estimate, rotated;
  Eigen::Isometry3d world = Eigen::Isometry3d::Identity();
  world.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()));
  world.translation() = Eigen::Vector3d(500.0, -20.0, 3.0);
  for (int k = 0; k <= 20; ++k) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(1.0 * k, 0.0, 0.0);
    truth.push_back(t);
    t.translation() *= 1.02;
    estimate.push_back(t);
    rotated.push_back(world * t);
  }
  for (const auto* e : {&estimate, &rotated}) {
    const undergrowth::apps::OdometryDrift d = undergrowth::apps::odometry_drift(truth, *e, 10.0);
    CHECK(d.distance == Approx(20.0));
    CHECK(d.end_translation == Approx(0.02));
    CHECK(d.end_rotation_deg_per_m == Approx(0.0).margin(1e-9));
    CHECK(d.segments == 11);  // stretches starting at 0..10 m
    CHECK(d.segment_translation == Approx(0.02));
    CHECK(d.segment_rotation_deg_per_m == Approx(0.0).margin(1e-9));
  }
  // A heading error of 1 degree growing linearly over the drive: 0.05 deg/m end to end.
  std::vector<Eigen::Isometry3d> turning = truth;
  for (std::size_t k = 0; k < turning.size(); ++k) {
    turning[k].linear() =
        Eigen::AngleAxisd(0.05 * static_cast<double>(k) * 3.14159265358979 / 180.0,
                          Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
  }
  const undergrowth::apps::OdometryDrift d = undergrowth::apps::odometry_drift(truth, turning);
  CHECK(d.end_rotation_deg_per_m == Approx(0.05));
  CHECK(d.segment_rotation_deg_per_m == Approx(0.05));

  CHECK_THROWS_AS(undergrowth::apps::odometry_drift(truth, {truth.begin(), truth.end() - 1}),
                  std::invalid_argument);
  const std::vector<Eigen::Isometry3d> still(3, Eigen::Isometry3d::Identity());
  CHECK_THROWS_AS(undergrowth::apps::odometry_drift(still, still), std::invalid_argument);
  CHECK_THROWS_AS(undergrowth::apps::odometry_drift(truth, truth, 0.0), std::invalid_argument);
}
