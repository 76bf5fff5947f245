// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/dataset.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dataset/atomic_file.hpp"
#include "dataset/geotiff.hpp"
#include "dataset/image_file.hpp"
#include "dataset/json_writer.hpp"
#include "dataset/raster.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/vehicle.hpp"

namespace fs = std::filesystem;
namespace ua = undergrowth::apps;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A fresh temporary directory per test, removed with its contents.
class TempDir : public undergrowth::testing::TempDir {
 public:
  TempDir() : undergrowth::testing::TempDir("undergrowth_dataset_test_") {}
};

void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  REQUIRE(out.good());
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count_entries(const fs::path& dir) {
  return static_cast<std::size_t>(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

// Checks `f` throws std::runtime_error whose message contains every string of `parts`.
void check_error(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    FAIL_CHECK("no exception (expected '" << parts.front() << "')");
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    INFO("message: " << message);
    for (const std::string& part : parts) CHECK(message.find(part) != std::string::npos);
  }
}

// The example of docs/dataset-format.md, with a translated, rotated sensor.
const char* const kValidYaml = R"(format: undergrowth-dataset/1
vehicle:
  wheels:                       # contact points in the base frame [m]
    - [1.9, 0.62]
    - [1.9, -0.62]
    - [0.0, 0.62]
    - [0.0, -0.62]
  wheel_width: 0.25
  contact_length: 0.15
sensor:
  type: points
  T_base_sensor: [0, 0, 1, 1.2,  -1, 0, 0, 0.1,  0, -1, 0, 1.5,  0, 0, 0, 1]
ground_truth:
  file: ground_truth.tif
  origin: [-5.0, -2.5]
  resolution: 0.1
)";

undergrowth::GridGeometry truth_geometry() {
  undergrowth::GridGeometry g;
  g.origin = Eigen::Vector2d(-5.0, -2.5);
  g.resolution = 0.1;
  g.cols = 7;
  g.rows = 4;
  return g;
}

undergrowth::Grid<float> ramp_grid(const undergrowth::GridGeometry& g) {
  undergrowth::Grid<float> grid(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) grid(r, c) = static_cast<float>(100 * r + c) * 0.01F;
  }
  grid(1, 2) = kNaN;
  return grid;
}

// A valid points dataset by hand: 3 frames (written out of order), poses, ground truth.
void make_valid_dataset(const fs::path& dir) {
  write_text(dir / "dataset.yaml", kValidYaml);
  fs::create_directories(dir / "clouds");
  undergrowth::io::write_ply(dir / "clouds" / "000002.ply", {{1.0F, 2.0F, 3.0F}});
  write_text(dir / "clouds" / "000000.xyz", "0 0 0\n1 1 1\n");
  undergrowth::io::write_ply(dir / "clouds" / "000001.ply",
                             {{4.0F, 5.0F, 6.0F}, {7.0F, 8.0F, 9.0F}});
  write_text(dir / "clouds" / "README.txt", "not a frame\n");
  write_text(dir / "poses.txt",
             "# timestamp tx ty tz qx qy qz qw\n"
             "0.0 0 0 0 0 0 0 1\n"
             "\n"
             "0.1 0.5 0 0 0 0 0 2\n"  // unnormalised: scaled identity rotation
             "0.2 1.0 0.25 -0.5 0 0 0.70710678118654752 0.70710678118654752\n");
  ua::write_raster_tif(dir / "ground_truth.tif", ramp_grid(truth_geometry()));
}

}  // namespace

// ---- Dataset::open ------------------------------------------------------------------------

TEST_CASE("A valid points dataset opens with frames in lexicographic order", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "field";
  make_valid_dataset(dir);
  const ua::Dataset dataset = ua::Dataset::open(dir);
  CHECK(dataset.root() == dir);
  REQUIRE(dataset.num_frames() == 3);
  CHECK_FALSE(dataset.is_stereo());
  CHECK(dataset.frame_names() ==
        std::vector<std::string>{"000000.xyz", "000001.ply", "000002.ply"});
  CHECK(dataset.cloud_path(1) == dir / "clouds" / "000001.ply");
  CHECK(dataset.load_cloud(0).points.size() == 2);
  CHECK(dataset.load_cloud(1).points[1] == Eigen::Vector3f(7.0F, 8.0F, 9.0F));
  CHECK_THROWS_AS(dataset.cloud_path(3), std::out_of_range);
  CHECK_THROWS_AS(dataset.left_path(0), std::logic_error);

  const ua::DatasetDescription& d = dataset.description();
  REQUIRE(d.vehicle.wheels.size() == 4);
  CHECK(d.vehicle.wheels[1] == Eigen::Vector2d(1.9, -0.62));
  CHECK(d.vehicle.wheel_width == 0.25);
  CHECK(d.vehicle.contact_length == 0.15);
  CHECK(d.sensor.type == "points");
  CHECK_FALSE(d.sensor.stereo);
  // Row-major: the sensor's z axis (forward) is the base's x axis.
  const Eigen::Vector3d forward = d.sensor.T_base_sensor.linear() * Eigen::Vector3d::UnitZ();
  CHECK(forward.isApprox(Eigen::Vector3d::UnitX()));
  CHECK(d.sensor.T_base_sensor.translation() == Eigen::Vector3d(1.2, 0.1, 1.5));

  REQUIRE(dataset.poses().size() == 3);
  CHECK(dataset.poses()[1].timestamp == 0.1);
  CHECK(dataset.poses()[1].T_world_base.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  const Eigen::Vector3d x_axis =
      dataset.poses()[2].T_world_base.linear() * Eigen::Vector3d::UnitX();
  CHECK(x_axis.isApprox(Eigen::Vector3d::UnitY(), 1e-12));  // 90 degrees about z
  CHECK(dataset.poses()[2].T_world_base.translation() == Eigen::Vector3d(1.0, 0.25, -0.5));

  const std::optional<undergrowth::Grid<float>> truth = dataset.load_ground_truth();
  REQUIRE(truth);
  CHECK(truth->geometry.origin == Eigen::Vector2d(-5.0, -2.5));
  CHECK(truth->geometry.resolution == 0.1);
  CHECK(truth->rows() == 4);
  CHECK(truth->cols() == 7);
  CHECK((*truth)(3, 6) == ramp_grid(truth_geometry())(3, 6));
  CHECK(std::isnan((*truth)(1, 2)));
}

TEST_CASE("Dataset::open names the file and the problem for each invalid dataset", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "field";
  make_valid_dataset(dir);
  const fs::path yaml = dir / "dataset.yaml";
  const std::string valid = kValidYaml;
  const auto open = [&] {
    (void)ua::Dataset::open(dir);
  };
  const auto with_yaml = [&](const std::string& from, const std::string& to) {
    std::string text = valid;
    const std::size_t at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), to);
    write_text(yaml, text);
  };

  SECTION("missing folder") {
    check_error([&] { (void)ua::Dataset::open(tmp / "nowhere"); },
                {(tmp / "nowhere").string(), "does not exist"});
  }
  SECTION("missing dataset.yaml") {
    fs::remove(yaml);
    check_error(open, {yaml.string(), "missing"});
  }
  SECTION("YAML syntax error") {
    write_text(yaml, "format: [undergrowth\nvehicle: {\n");
    check_error(open, {yaml.string(), "YAML syntax error at line"});
  }
  SECTION("bad format string") {
    with_yaml("undergrowth-dataset/1", "undergrowth-dataset/2");
    check_error(open, {yaml.string(),
                       "format: expected 'undergrowth-dataset/1', got "
                       "'undergrowth-dataset/2'"});
  }
  SECTION("a wheel with 3 numbers") {
    with_yaml("- [0.0, 0.62]", "- [0.0, 0.62, 0.1]");
    check_error(open, {yaml.string(), "vehicle.wheels[2]: expected a list of 2 numbers",
                       "got a list of 3 items", "(line 6)"});
  }
  SECTION("a wheel coordinate that is not a number") {
    with_yaml("- [1.9, -0.62]", "- [1.9, left]");
    check_error(open, {yaml.string(), "vehicle.wheels[1]: expected a list of 2 numbers",
                       "got 'left' at position 1"});
  }
  SECTION("no wheels") {
    with_yaml("    - [1.9, 0.62]\n    - [1.9, -0.62]\n    - [0.0, 0.62]\n    - [0.0, -0.62]\n", "");
    check_error(open, {yaml.string(), "vehicle.wheels: missing (required)"});
    with_yaml("    - [1.9, 0.62]\n    - [1.9, -0.62]\n    - [0.0, 0.62]\n    - [0.0, -0.62]\n",
              "    []\n");
    check_error(open, {yaml.string(), "vehicle.wheels: expected a list of one or more"});
  }
  SECTION("an unknown key inside vehicle (a typo)") {
    with_yaml("wheel_width:", "wheel_widht:");
    check_error(open, {yaml.string(),
                       "vehicle.wheel_widht: unknown key (expected one of: wheels, "
                       "wheel_width, contact_length, contact_height)"});
  }
  SECTION("negative wheel width") {
    with_yaml("wheel_width: 0.25", "wheel_width: -0.25");
    check_error(open, {yaml.string(), "vehicle.wheel_width: expected a number > 0, got '-0.25'"});
  }
  SECTION("missing contact_length") {
    with_yaml("  contact_length: 0.15\n", "");
    check_error(open, {yaml.string(), "vehicle.contact_length: missing (required)"});
  }
  SECTION("missing T_base_sensor") {
    with_yaml("  T_base_sensor: [0, 0, 1, 1.2,  -1, 0, 0, 0.1,  0, -1, 0, 1.5,  0, 0, 0, 1]\n", "");
    check_error(open, {yaml.string(), "sensor.T_base_sensor: missing (required)"});
  }
  SECTION("T_base_sensor of length 15") {
    with_yaml("0, 0, 0, 1]", "0, 0, 1]");
    check_error(open, {yaml.string(),
                       "sensor.T_base_sensor: expected a list of 16 numbers, got a "
                       "list of 15 items"});
  }
  SECTION("T_base_sensor that is not a rigid transform") {
    with_yaml("[0, 0, 1, 1.2,", "[0, 0, 2, 1.2,");
    check_error(open, {yaml.string(), "sensor.T_base_sensor", "not a rotation matrix"});
    with_yaml("0, 0, 0, 1]", "0, 0, 1, 1]");
    check_error(open, {yaml.string(), "sensor.T_base_sensor", "last row must be 0 0 0 1"});
  }
  SECTION("unknown sensor type") {
    with_yaml("type: points", "type: lidar");
    check_error(open, {yaml.string(), "sensor.type: expected 'points' or 'stereo', got 'lidar'"});
  }
  SECTION("stereo without calibration") {
    with_yaml("type: points", "type: stereo");
    check_error(open, {yaml.string(), "sensor.stereo: missing (required for type: stereo)"});
  }
  SECTION("pose count differs from the frame count") {
    write_text(dir / "poses.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
    check_error(open, {(dir / "poses.txt").string(), "2 poses but 3 frames"});
  }
  SECTION("a bad pose line") {
    write_text(dir / "poses.txt",
               "# header\n0 0 0 0 0 0 0 1\n1 0 0 zero 0 0 0 1\n2 0 0 0 0 0 0 1\n");
    check_error(open, {(dir / "poses.txt").string() + ":3: ", "non-numeric token 'zero'"});
  }
  SECTION("missing poses.txt, unless poses are not required") {
    fs::remove(dir / "poses.txt");
    check_error(open, {(dir / "poses.txt").string(), "missing"});
    ua::DatasetOpenOptions options;
    options.require_poses = false;
    const ua::Dataset dataset = ua::Dataset::open(dir, options);
    CHECK(dataset.num_frames() == 3);
    CHECK(dataset.poses().empty());
  }
  SECTION("ground_truth.tif missing although declared") {
    fs::remove(dir / "ground_truth.tif");
    check_error(open,
                {(dir / "ground_truth.tif").string(), "missing", "declares a ground_truth block"});
  }
  SECTION("ground_truth.tif present although not declared") {
    write_text(yaml, valid.substr(0, valid.find("ground_truth:")));
    check_error(open, {(dir / "ground_truth.tif").string(), "no ground_truth block"});
  }
  SECTION("no clouds folder, or no point files in it") {
    fs::remove_all(dir / "clouds");
    check_error(open, {(dir / "clouds").string(), "missing (sensor.type is points)"});
    fs::create_directories(dir / "clouds");
    write_text(dir / "clouds" / "notes.txt", "x\n");
    check_error(open, {(dir / "clouds").string(), "no point files"});
  }
  SECTION("a key given twice, at the top or nested") {
    write_text(yaml, valid + "format: undergrowth-dataset/1\n");
    check_error(open, {yaml.string(), "format: duplicate key", "(line 17)"});
    with_yaml("  wheel_width: 0.25\n", "  wheel_width: 0.25\n  wheel_width: 0.5\n");
    check_error(open, {yaml.string(), "vehicle.wheel_width: duplicate key", "(line 9)"});
  }
  SECTION("ground_truth.file outside the dataset folder") {
    write_text(tmp / "outside.tif", "not read");
    with_yaml("file: ground_truth.tif", "file: ../outside.tif");
    check_error(open, {yaml.string(), "ground_truth.file: '../outside.tif' resolves to",
                       "outside the dataset folder"});
    with_yaml("file: ground_truth.tif", "file: sub/../../outside.tif");
    check_error(open, {yaml.string(), "ground_truth.file: 'sub/../../outside.tif'", "outside"});
    with_yaml("file: ground_truth.tif", "file: /etc/passwd");
    check_error(open, {yaml.string(), "ground_truth.file", "relative to the dataset folder"});
  }
  SECTION("ground_truth.file through a symlink that leads out of the folder") {
    ua::write_raster_tif(tmp / "elsewhere.tif", ramp_grid(truth_geometry()));
    fs::create_symlink(tmp / "elsewhere.tif", dir / "link.tif");
    with_yaml("file: ground_truth.tif", "file: link.tif");
    check_error(open, {yaml.string(), "ground_truth.file: 'link.tif' resolves to",
                       (tmp / "elsewhere.tif").string(), "outside the dataset folder"});
  }
  SECTION("ground_truth.file in a subfolder, or through a link inside the folder, is fine") {
    fs::create_directories(dir / "truth");
    fs::rename(dir / "ground_truth.tif", dir / "truth" / "dem.tif");
    with_yaml("file: ground_truth.tif", "file: truth/../truth/dem.tif");
    CHECK(ua::Dataset::open(dir).load_ground_truth()->rows() == 4);
    fs::create_symlink(dir / "truth" / "dem.tif", dir / "link.tif");
    with_yaml("file: ground_truth.tif", "file: link.tif");
    CHECK(ua::Dataset::open(dir).load_ground_truth()->cols() == 7);
  }
  SECTION("an unreadable frame is reported when loaded, naming the file") {
    write_text(dir / "clouds" / "000001.ply", "garbage");
    const ua::Dataset dataset = ua::Dataset::open(dir);
    check_error([&] { (void)dataset.load_cloud(1); },
                {(dir / "clouds" / "000001.ply").string(), "bad magic"});
  }
}

TEST_CASE("A stereo dataset pairs left/ and right/ by name", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "stereo";
  std::string yaml = kValidYaml;
  yaml = yaml.substr(0, yaml.find("ground_truth:"));
  yaml.replace(yaml.find("type: points"), 12, "type: stereo");
  yaml +=
      "  stereo:\n    width: 8\n    height: 6\n    fx: 600.0\n    fy: 601.5\n    cx: 4\n"
      "    cy: 3\n    baseline: 0.75\n";
  write_text(dir / "dataset.yaml", yaml);
  const cv::Mat image(6, 8, CV_8UC1, cv::Scalar(7));
  for (const char* side : {"left", "right"}) {
    fs::create_directories(dir / side);
    for (const char* name : {"b.png", "a.png"}) ua::write_png_atomically(dir / side / name, image);
  }
  write_text(dir / "poses.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");

  const ua::Dataset dataset = ua::Dataset::open(dir);
  REQUIRE(dataset.is_stereo());
  REQUIRE(dataset.num_frames() == 2);
  CHECK(dataset.left_path(0) == dir / "left" / "a.png");
  CHECK(dataset.right_path(1) == dir / "right" / "b.png");
  CHECK_THROWS_AS(dataset.cloud_path(0), std::logic_error);
  REQUIRE(dataset.description().sensor.stereo);
  CHECK(dataset.description().sensor.stereo->fy == 601.5);
  CHECK(dataset.description().sensor.stereo->baseline == 0.75);

  SECTION("a left image without a partner") {
    fs::rename(dir / "right" / "b.png", dir / "right" / "c.png");
    check_error([&] { (void)ua::Dataset::open(dir); },
                {(dir / "left" / "b.png").string(), "has no partner right/b.png"});
  }
  SECTION("a right image without a partner") {
    ua::write_png_atomically(dir / "right" / "c.png", image);
    check_error([&] { (void)ua::Dataset::open(dir); },
                {(dir / "right" / "c.png").string(), "has no partner left/c.png"});
  }
}

// ---- dataset.yaml and poses.txt -------------------------------------------------------------

TEST_CASE("write_dataset_yaml then read_dataset_yaml gives the same description exactly",
          "[dataset]") {
  TempDir tmp;
  ua::DatasetDescription d;
  d.vehicle.wheels = {{1.9, 0.62}, {1.9, -0.62}, {0.1 + 0.2, 1.0 / 3.0}};
  d.vehicle.wheel_width = 0.25;
  d.vehicle.contact_length = 0.15;
  d.sensor.type = "stereo";
  d.sensor.T_base_sensor = Eigen::Translation3d(1.2, -0.05, 1.4) *
                           Eigen::AngleAxisd(0.3, Eigen::Vector3d(1.0, -2.0, 0.5).normalized());
  d.sensor.stereo = ua::StereoCalibration{960, 600, 600.0, 600.5, 480.25, 300.0, 0.75};
  d.ground_truth = ua::GroundTruthDescription{"ground_truth.tif", {-12.3, 4.56}, 0.1};
  const fs::path file = tmp / "dataset.yaml";
  ua::write_dataset_yaml(file, d);
  INFO(read_text(file));
  const ua::DatasetDescription back = ua::read_dataset_yaml(file);
  // The dataset holds the library's vehicle type: what it reads goes to the estimator as is.
  static_assert(std::is_same_v<decltype(back.vehicle), undergrowth::VehicleGeometry>);
  CHECK_NOTHROW(back.vehicle.validate());
  CHECK(back.vehicle.wheels == d.vehicle.wheels);
  CHECK(back.vehicle.wheel_width == d.vehicle.wheel_width);
  CHECK(back.vehicle.contact_length == d.vehicle.contact_length);
  CHECK(back.sensor.type == "stereo");
  CHECK(back.sensor.T_base_sensor.matrix() == d.sensor.T_base_sensor.matrix());
  REQUIRE(back.sensor.stereo);
  CHECK(back.sensor.stereo->width == 960);
  CHECK(back.sensor.stereo->height == 600);
  CHECK(back.sensor.stereo->fy == 600.5);
  CHECK(back.sensor.stereo->cx == 480.25);
  CHECK(back.sensor.stereo->baseline == 0.75);
  REQUIRE(back.ground_truth);
  CHECK(back.ground_truth->file == "ground_truth.tif");
  CHECK(back.ground_truth->origin == d.ground_truth->origin);
  CHECK(back.ground_truth->resolution == 0.1);

  SECTION("an invalid description is refused before anything is written") {
    d.vehicle.wheels.clear();
    const fs::path other = tmp / "other.yaml";
    CHECK_THROWS_AS(ua::write_dataset_yaml(other, d), std::invalid_argument);
    CHECK_FALSE(fs::exists(other));
  }
}

TEST_CASE("write_tum_poses then read_tum_poses round-trips at full precision", "[dataset]") {
  TempDir tmp;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  std::vector<ua::TimedPose> poses;
  for (int k = 0; k < 50; ++k) {
    ua::TimedPose p;
    p.timestamp = 1.6e9 + k * 0.1 + u(rng) * 1e-7;
    p.T_world_base = Eigen::Translation3d(u(rng), u(rng), u(rng) * 1e-3) *
                     Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    poses.push_back(p);
  }
  const fs::path file = tmp / "poses.txt";
  ua::write_tum_poses(file, poses);
  const std::vector<ua::TimedPose> back = ua::read_tum_poses(file);
  REQUIRE(back.size() == poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    CHECK(back[k].timestamp == poses[k].timestamp);
    CHECK(back[k].T_world_base.translation() == poses[k].T_world_base.translation());
    CHECK(back[k].T_world_base.linear().isApprox(poses[k].T_world_base.linear(), 1e-14));
  }
}

TEST_CASE("read_tum_poses names file:line for each malformed line", "[dataset]") {
  TempDir tmp;
  const fs::path file = tmp / "poses.txt";
  const auto check = [&](const std::string& text, const std::string& problem) {
    write_text(file, text);
    check_error([&] { (void)ua::read_tum_poses(file); }, {problem});
  };
  const std::string ok = "# t tx ty tz qx qy qz qw\n0 0 0 0 0 0 0 1\n";
  check(ok + "1 0 0 0 0 0 1\n", file.string() + ":3: expected 8 numbers");
  check(ok + "1 0 0 0 0 0 0 1 9\n", file.string() + ":3: expected 8 numbers");
  check(ok + "\n1 0 0 0 0 0 0 one\n", file.string() + ":4: non-numeric token 'one'");
  check(ok + "1 nan 0 0 0 0 0 1\n", file.string() + ":3: non-finite value 'nan'");
  check(ok + "1 0 0 0 0 0 0 1e-9\n",
        file.string() + ":3: quaternion (qx qy qz qw) has near-zero norm");
  check_error([&] { (void)ua::read_tum_poses(tmp / "none.txt"); },
              {(tmp / "none.txt").string() + ": cannot open"});
}

// ---- rasters and atomic output ------------------------------------------------------------

TEST_CASE("Rasters round-trip through float32 TIFF with NaN, row r = grid row r", "[dataset]") {
  TempDir tmp;
  const undergrowth::Grid<float> grid = ramp_grid(truth_geometry());
  const fs::path file = tmp / "ground.tif";
  ua::write_raster_tif(file, grid);
  CHECK(count_entries(tmp.path()) == 1);  // no temporary left behind

  // Orientation, checked with OpenCV directly: image row r, column c = grid(r, c).
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  REQUIRE(image.type() == CV_32FC1);
  REQUIRE(image.rows == grid.rows());
  REQUIRE(image.cols == grid.cols());
  CHECK(image.at<float>(3, 5) == grid(3, 5));
  CHECK(image.at<float>(0, 6) == grid(0, 6));

  const undergrowth::Grid<float> back = ua::read_raster_tif(file, {1.0, 2.0}, 0.25);
  CHECK(back.geometry.origin == Eigen::Vector2d(1.0, 2.0));
  CHECK(back.geometry.resolution == 0.25);
  REQUIRE(back.data.size() == grid.data.size());
  for (std::size_t i = 0; i < grid.data.size(); ++i) {
    INFO("cell " << i);
    if (std::isnan(grid.data[i])) {
      CHECK(std::isnan(back.data[i]));
    } else {
      CHECK(back.data[i] == grid.data[i]);
    }
  }
}

// GeoTIFF output keeps the raster contract: the same values, NaN included, row r = grid row r,
// readable by read_raster_tif / read_raster_u8_tif and OpenCV; only tags are added.
TEST_CASE("GeoTIFF rasters read back bit for bit through the raster readers", "[dataset]") {
  TempDir tmp;
  const undergrowth::Grid<float> grid = ramp_grid(truth_geometry());
  ua::GeoReference geo;
  geo.epsg = 32632;
  const fs::path file = tmp / "ground.tif";
  ua::write_geotiff(file, grid, geo);
  CHECK(count_entries(tmp.path()) == 1);
  const undergrowth::Grid<float> back = ua::read_raster_tif(file, {1.0, 2.0}, 0.25);
  REQUIRE(back.data.size() == grid.data.size());
  CHECK(std::memcmp(back.data.data(), grid.data.data(), grid.data.size() * sizeof(float)) == 0);
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  REQUIRE(image.type() == CV_32FC1);
  CHECK(image.at<float>(3, 5) == grid(3, 5));

  undergrowth::Grid<std::uint8_t> states(truth_geometry());
  for (std::size_t i = 0; i < states.data.size(); ++i)
    states.data[i] = static_cast<std::uint8_t>(i % 4);
  ua::write_geotiff(tmp / "state.tif", states, ua::GeoReference{});
  const undergrowth::Grid<std::uint8_t> states_back =
      ua::read_raster_u8_tif(tmp / "state.tif", {0.0, 0.0}, 0.1);
  CHECK(states_back.data == states.data);
  CHECK_THROWS_AS(ua::write_geotiff(tmp / "empty.tif", undergrowth::Grid<float>(), geo),
                  std::invalid_argument);
}

TEST_CASE("parse_epsg takes EPSG:<code> and names what it rejects", "[dataset]") {
  CHECK(ua::parse_epsg("EPSG:32632", "crs") == 32632);
  CHECK(ua::parse_epsg("epsg:2193", "crs") == 2193);
  for (const char* bad : {"32632", "EPSG:", "EPSG:abc", "EPSG:40000", "EPSG:100", "UTM32N",
                          "EPSG:32632x", "EPSG:-1"}) {
    INFO(bad);
    CHECK_THROWS_WITH(ua::parse_epsg(bad, "--crs"),
                      Catch::Matchers::StartsWith("--crs: expected a CRS as EPSG:<code>"));
  }
}

TEST_CASE("uint8 rasters round-trip through 8-bit TIFF, row r = grid row r", "[dataset]") {
  TempDir tmp;
  undergrowth::Grid<std::uint8_t> grid(truth_geometry(), std::uint8_t{0});
  for (int r = 0; r < grid.rows(); ++r) {
    for (int c = 0; c < grid.cols(); ++c) grid(r, c) = static_cast<std::uint8_t>((7 * r + c) % 4);
  }
  grid(0, 1) = 255;  // the whole range, not only 0-3
  const fs::path file = tmp / "ground_state.tif";
  ua::write_raster_tif(file, grid);
  CHECK(count_entries(tmp.path()) == 1);  // no temporary left behind

  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  REQUIRE(image.type() == CV_8UC1);
  REQUIRE(image.rows == grid.rows());
  REQUIRE(image.cols == grid.cols());
  CHECK(image.at<std::uint8_t>(3, 5) == grid(3, 5));
  CHECK(image.at<std::uint8_t>(2, 0) == grid(2, 0));
  CHECK(image.at<std::uint8_t>(0, 1) == 255);

  const undergrowth::Grid<std::uint8_t> back = ua::read_raster_u8_tif(file, {1.0, 2.0}, 0.25);
  CHECK(back.geometry.origin == Eigen::Vector2d(1.0, 2.0));
  CHECK(back.geometry.resolution == 0.25);
  CHECK(back.geometry.rows == grid.rows());
  CHECK(back.geometry.cols == grid.cols());
  CHECK(back.data == grid.data);

  // Each reader rejects the other's raster, naming the file and what it got.
  check_error(
      [&] {
        (void)ua::read_raster_tif(file, {0.0, 0.0}, 0.1);
      },
      {file.string(),
       "expected a single-channel 32-bit float raster, got 1-channel "
       "8-bit unsigned"});
  const fs::path heights = tmp / "ground.tif";
  ua::write_raster_tif(heights, ramp_grid(truth_geometry()));
  check_error(
      [&] {
        (void)ua::read_raster_u8_tif(heights, {0.0, 0.0}, 0.1);
      },
      {heights.string(), "expected a single-channel 8-bit unsigned raster, got"});
  CHECK_THROWS_AS(ua::write_raster_tif(tmp / "empty.tif", undergrowth::Grid<std::uint8_t>()),
                  std::invalid_argument);
}

TEST_CASE("read_raster_tif rejects what is not a float32 single-channel raster", "[dataset]") {
  TempDir tmp;
  const fs::path colour = tmp / "colour.tif";
  ua::write_image_atomically(colour, cv::Mat(4, 5, CV_8UC3, cv::Scalar(1, 2, 3)), ".tif");
  check_error(
      [&] {
        (void)ua::read_raster_tif(colour, {0.0, 0.0}, 0.1);
      },
      {colour.string(),
       "expected a single-channel 32-bit float raster, got 3-channel "
       "8-bit unsigned"});
  const fs::path missing = tmp / "missing.tif";
  check_error(
      [&] {
        (void)ua::read_raster_tif(missing, {0.0, 0.0}, 0.1);
      },
      {missing.string(), "cannot open"});
  const fs::path garbage = tmp / "garbage.tif";
  write_text(garbage, "not an image");
  check_error(
      [&] {
        (void)ua::read_raster_tif(garbage, {0.0, 0.0}, 0.1);
      },
      {garbage.string(), "not a TIFF image (unrecognised content, first bytes 6e 6f 74"});
  const fs::path png = tmp / "png.tif";
  ua::write_png_atomically(png, cv::Mat(4, 5, CV_8UC1, cv::Scalar(1)));
  check_error(
      [&] {
        (void)ua::read_raster_tif(png, {0.0, 0.0}, 0.1);
      },
      {png.string(), "not a TIFF image (it is PNG)"});
  CHECK_THROWS_AS(ua::write_raster_tif(tmp / "empty.tif", undergrowth::Grid<float>()),
                  std::invalid_argument);
}

// The 135-byte file that made cv::imread abort (SIGABRT) in Debian's DICOM decoder: a 128-byte
// preamble, "DICM", 3 bytes.
std::string dicom_bytes() {
  return std::string(128, '\0') + "DICM" + std::string("\x01\x02\x03");
}

TEST_CASE("A crafted DICOM file is rejected by its magic bytes, never decoded",
          "[dataset][image]") {
  TempDir tmp;
  const fs::path truth = tmp / "ground_truth.tif";
  write_text(truth, dicom_bytes());
  check_error(
      [&] {
        (void)ua::read_raster_tif(truth, {0.0, 0.0}, 0.1);
      },
      {truth.string() + ": not a TIFF image (it is DICOM, which is not supported)"});
  const fs::path left = tmp / "left" / "000000.png";
  write_text(left, dicom_bytes());
  check_error([&] { (void)ua::read_image(left, cv::IMREAD_GRAYSCALE); },
              {left.string() + ": not a PNG, PNM or TIFF image (it is DICOM"});
}

// A 150-byte TIFF whose IFD declares 11009 x 65535 float pixels (found by fuzz_raster): OpenCV
// allocated 2.9 GB for it before reading a strip. The header is checked before decoding.
std::string huge_tiff_bytes() {
  static const char kBytes[] =
      "\x49\x49\x2a\x00\x08\x00\x00\x00\x0a\x00\x00\x01\x03\x00\x01\x00"
      "\x00\x00\x01\x2b\x00\x00\x01\x01\x03\x00\x01\x00\x00\x00\xff\xff"
      "\xff\x1a\x02\x01\x03\x00\x01\x00\x00\x00\x20\x00\x00\x00\x03\x01"
      "\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x06\x01\x03\x00\x01\x00"
      "\x00\x00\x01\x00\x00\x00\x11\x01\x04\x00\x01\x00\x00\x00\x86\x00"
      "\x00\x00\x15\x01\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x16\x01"
      "\x03\x00\x01\x00\x00\x00\x02\x00\x00\x00\x17\x01\x04\x00\x01\x00"
      "\x00\x00\x18\x00\x00\x00\x53\x01\x03\x00\x01\x00\x00\x00\x03\x00"
      "\x00\x00\x00\x00\x80\x3f\x00\x00\xc0\x7f\x00\x00\x00\x40\x00\x00"
      "\x80\xbf\x00\x00\x50\x40";
  return std::string(kBytes, sizeof kBytes - 1);
}

// 140 bytes (found by fuzz_raster): 11009 x 65535 pixels of 1 bit (no valid BitsPerSample) and
// a photometric interpretation OpenCV decodes through libtiff's RGBA path: it allocated 2.2 GB.
std::string huge_rgba_tiff_bytes() {
  static const char kBytes[] =
      "\x49\x49\x2a\x00\x08\x00\x00\x00\x0a\x00\x00\x01\x03\x00\x01\x00"
      "\x00\x00\x01\x2b\x00\x00\x01\x01\x03\x00\x01\x00\x00\x00\xff\xff"
      "\xff\x1a\x02\x20\x00\x00\x00\x00\x00\x60\x00\x00\x00\x00\x01\x01"
      "\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x06\x01\x03\x00\x01\x00"
      "\x00\x00\x1c\x01\x00\x00\x11\x01\x04\x00\x01\x00\x00\x00\x3f\x00"
      "\xf8\x00\xc0\x7f\x00\x00\x00\x40\x00\x00\x80\x45\x01\xbf\x00\x00"
      "\x0a\x00\x00\x01\x03\x00\x01\x00\x00\x00\x01\x2b\x00\x00\x01\x01"
      "\x03\x00\x01\x00\x00\x00\xff\xff\xff\x1a\x02\x20\x00\x00\x00\x00"
      "\x00\x60\x00\x00\x00\x00\x01\x01\x00\x00\x50\x40";
  return std::string(kBytes, sizeof kBytes - 1);
}

TEST_CASE("Images whose header declares more than they can hold are rejected before decoding",
          "[dataset][image]") {
  TempDir tmp;
  const fs::path truth = tmp / "ground_truth.tif";
  REQUIRE(huge_tiff_bytes().size() == 150);
  write_text(truth, huge_tiff_bytes());
  check_error(
      [&] {
        (void)ua::read_raster_tif(truth, {0.0, 0.0}, 0.1);
      },
      {truth.string() + ": cannot read TIFF image (its header declares 11009 x 65535 "
                        "pixels of 1 x 32 bits, more than the 1024 MiB"});
  const fs::path pgm = tmp / "left" / "000000.pgm";
  // The same with a second ImageLength entry (1) in place of Compression: libtiff takes the
  // first, so the check takes the larger.
  std::string twice = huge_tiff_bytes();
  twice[0x2e] = '\x01';
  write_text(truth, twice);
  check_error(
      [&] {
        (void)ua::read_raster_tif(truth, {0.0, 0.0}, 0.1);
      },
      {truth.string() + ": cannot read TIFF image (its header declares 11009 x 65535"});
  // 1-bit samples, but decoded at 4 bytes a pixel (2.9 GB; the fuzzer saw 2.2 GB allocated).
  REQUIRE(huge_rgba_tiff_bytes().size() == 140);
  write_text(truth, huge_rgba_tiff_bytes());
  check_error(
      [&] {
        (void)ua::read_raster_tif(truth, {0.0, 0.0}, 0.1);
      },
      {truth.string() + ": cannot read TIFF image (its header declares 11009 x 65535 "
                        "pixels of 1 x 1 bits, more than the 1024 MiB"});
  const fs::path ppm = tmp / "left" / "000001.ppm";
  // OpenCV ends a number at any byte (here 0xb7), found by fuzz_image as 20 bytes.
  write_text(ppm, std::string("P3\n2255\xb7\n444444 2P"));
  check_error([&] { (void)ua::read_image(ppm, cv::IMREAD_GRAYSCALE); },
              {ppm.string() + ": cannot read PNM image (its header declares 2255 x 444444 pixels"});
  // OpenCV consumes the byte that ends a number, so a '#' there starts no comment (fuzz_image:
  // 24 and 18 bytes, 3 GB allocated each).
  write_text(ppm, std::string("P3\n2255\n444444# 2P"));
  check_error([&] { (void)ua::read_image(ppm, cv::IMREAD_GRAYSCALE); },
              {ppm.string() + ": cannot read PNM image (its header declares 2255 x 444444 pixels"});
  write_text(ppm, std::string("P3\n22555#44444[ 2P"));
  check_error([&] { (void)ua::read_image(ppm, cv::IMREAD_GRAYSCALE); },
              {ppm.string() + ": cannot read PNM image (its header declares 22555 x 44444 pixels"});
  write_text(pgm, "P5\n# a comment\n60000 60000\n255\n" + std::string(64, 'x'));
  check_error([&] { (void)ua::read_image(pgm, cv::IMREAD_GRAYSCALE); },
              {pgm.string() + ": cannot read PNM image (its header declares 60000 x 60000 "
                              "pixels, which need at least 3600000000 bytes; the file has"});
  write_text(pgm, "P2 4000000000 1 255\n1 2 3\n");
  check_error([&] { (void)ua::read_image(pgm, cv::IMREAD_GRAYSCALE); },
              {pgm.string() + ": cannot read PNM image (its header holds a number of 10"});
  // Images that hold what they declare still read, in every format.
  const cv::Mat grey(300, 200, CV_16UC1, cv::Scalar(1234));
  for (const char* ext : {".png", ".pgm", ".tif"}) {
    INFO(ext);
    const fs::path file = tmp / (std::string("ok") + ext);
    ua::write_image_atomically(file, grey, ext);
    const cv::Mat back = ua::read_image(file, cv::IMREAD_UNCHANGED);
    REQUIRE(back.type() == CV_16UC1);
    CHECK(cv::countNonZero(back != grey) == 0);
  }
}

TEST_CASE("read_image decodes PNG, PNM and TIFF by content and rejects the rest",
          "[dataset][image]") {
  TempDir tmp;
  const cv::Mat grey(3, 4, CV_8UC1, cv::Scalar(77));
  for (const char* ext : {".png", ".pgm", ".tif"}) {
    INFO(ext);
    const fs::path file = tmp / (std::string("grey") + ext);
    ua::write_image_atomically(file, grey, ext);
    const cv::Mat back = ua::read_image(file);
    REQUIRE(back.type() == CV_8UC1);
    CHECK(cv::countNonZero(back != grey) == 0);
  }
  // The formats recognised, and only those.
  const auto format = [](const std::string& bytes) {
    return ua::image_format_of(bytes.data(), bytes.size());
  };
  CHECK(format("\x89PNG\r\n\x1a\n....") == ua::kPngImage);
  CHECK(format(std::string("II*\0", 4)) == ua::kTiffImage);
  CHECK(format(std::string("MM\0*", 4)) == ua::kTiffImage);
  CHECK(format("P5\n4 3\n255\n") == ua::kPnmImage);
  CHECK(format("P6 4 3 255 ") == ua::kPnmImage);
  CHECK(format("P7\nWIDTH 4\n") == 0U);
  CHECK(format("\x89PNG\r\n") == 0U);  // too short
  CHECK(format("\xff\xd8\xff\xe0") == 0U);
  CHECK(format("BM....") == 0U);
  CHECK(format(dicom_bytes()) == 0U);
  // A PNG is refused where only TIFF is allowed; JPEG and BMP are named.
  CHECK_THROWS_WITH(ua::read_image(tmp / "grey.png", cv::IMREAD_UNCHANGED, ua::kTiffImage),
                    Catch::Contains("grey.png: not a TIFF image (it is PNG)"));
  const fs::path jpeg = tmp / "photo.jpg";
  ua::write_image_atomically(jpeg, grey, ".jpg");
  check_error([&] { (void)ua::read_image(jpeg); },
              {jpeg.string(), "not a PNG, PNM or TIFF image (it is JPEG, which is not supported)"});
  const fs::path empty = tmp / "empty.png";
  write_text(empty, "");
  check_error([&] { (void)ua::read_image(empty); }, {empty.string(), "empty file"});
}

TEST_CASE("A corrupt PNG is reported with libpng's reason, naming the file", "[dataset][image]") {
  TempDir tmp;
  const fs::path good = tmp / "good.png";
  ua::write_png_atomically(good, cv::Mat(8, 16, CV_8UC1, cv::Scalar(5)));
  const std::string bytes = read_text(good);
  const fs::path cut = tmp / "cut.png";
  write_text(cut, bytes.substr(0, bytes.size() - 20));
  check_error([&] { (void)ua::read_image(cut, cv::IMREAD_GRAYSCALE); },
              {cut.string() + ": cannot read PNG image ("});
  std::string flipped = bytes;
  flipped[20] = static_cast<char>(flipped[20] ^ 0x40);  // inside IHDR: its CRC no longer matches
  const fs::path bad_crc = tmp / "crc.png";
  write_text(bad_crc, flipped);
  check_error([&] { (void)ua::read_image(bad_crc); }, {bad_crc.string(), "cannot read PNG image"});
  CHECK(ua::read_image(good).rows == 8);
}

TEST_CASE("write_grid_yaml and read_grid_yaml use the ground_truth keys", "[dataset]") {
  TempDir tmp;
  undergrowth::GridGeometry g = truth_geometry();
  g.origin = Eigen::Vector2d(0.1 + 0.2, -7.0);
  const fs::path file = tmp / "ground.yaml";
  ua::write_grid_yaml(file, g);
  const std::string text = read_text(file);
  CHECK(text == "origin: [0.30000000000000004, -7.0]\nresolution: 0.1\nrows: 4\ncols: 7\n");
  const undergrowth::GridGeometry back = ua::read_grid_yaml(file);
  CHECK(back.origin == g.origin);
  CHECK(back.resolution == g.resolution);
  CHECK(back.rows == 4);
  CHECK(back.cols == 7);
  write_text(file, "origin: [0, 0]\nresolution: 0.1\nrows: -4\ncols: 7\n");
  check_error([&] { (void)ua::read_grid_yaml(file); },
              {file.string(), "rows: expected an integer >= 0"});
}

TEST_CASE("Atomic writes leave no file when the writer throws", "[dataset]") {
  TempDir tmp;
  const fs::path file = tmp / "out.txt";
  SECTION("a new file never appears") {
    CHECK_THROWS_AS(ua::write_file_atomically(file,
                                              [](const fs::path& t) {
                                                write_text(t, "half");
                                                throw std::runtime_error("disk on fire");
                                              }),
                    std::runtime_error);
    CHECK(count_entries(tmp.path()) == 0);
  }
  SECTION("an existing file is left untouched") {
    ua::write_text_atomically(file, "old");
    CHECK_THROWS_AS(ua::write_file_atomically(file,
                                              [](const fs::path& t) {
                                                write_text(t, "new");
                                                throw std::runtime_error("interrupted");
                                              }),
                    std::runtime_error);
    CHECK(read_text(file) == "old");
    CHECK(count_entries(tmp.path()) == 1);
    ua::write_text_atomically(file, "new");
    CHECK(read_text(file) == "new");
    CHECK(count_entries(tmp.path()) == 1);
  }
  SECTION("the temporary file sits beside the destination") {
    fs::path seen;
    ua::write_file_atomically(file, [&](const fs::path& t) {
      seen = t;
      write_text(t, "x");
    });
    CHECK(seen.parent_path() == file.parent_path());
    CHECK(seen.filename().string().rfind("out.txt.tmp-", 0) == 0);
  }
  SECTION("an unwritable destination names the file") {
    check_error([&] { ua::write_text_atomically(tmp / "no" / "such" / "dir.txt", "x"); },
                {(tmp / "no" / "such" / "dir.txt").string()});
  }
}

// ---- DatasetWriter ------------------------------------------------------------------------

TEST_CASE("DatasetWriter output opens as the same dataset", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "sim";
  ua::DatasetDescription d;
  d.vehicle.wheels = {{1.9, 0.62}, {1.9, -0.62}, {0.0, 0.62}, {0.0, -0.62}};
  d.sensor.T_base_sensor =
      Eigen::Translation3d(1.0, 0.0, 1.5) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY());
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> u(-5.0F, 5.0F);
  std::vector<std::vector<Eigen::Vector3f>> clouds;
  std::vector<ua::TimedPose> poses;
  {
    ua::DatasetWriter writer(dir, d);
    for (int k = 0; k < 4; ++k) {
      std::vector<Eigen::Vector3f> cloud(static_cast<std::size_t>(10 + k));
      for (Eigen::Vector3f& p : cloud) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
      ua::TimedPose pose;
      pose.timestamp = 0.1 * k;
      pose.T_world_base = Eigen::Translation3d(0.5 * k, 0.01 * k, 0.0) *
                          Eigen::AngleAxisd(0.05 * k, Eigen::Vector3d::UnitZ());
      writer.add_cloud_frame(pose, cloud);
      clouds.push_back(cloud);
      poses.push_back(pose);
    }
    CHECK_THROWS_AS(
        writer.add_stereo_frame(poses[0], cv::Mat(2, 2, CV_8UC1), cv::Mat(2, 2, CV_8UC1)),
        std::logic_error);
    // Not finished yet: the folder does not look like a dataset.
    check_error([&] { (void)ua::Dataset::open(dir); },
                {(dir / "dataset.yaml").string(), "missing"});
    undergrowth::GridGeometry g = truth_geometry();
    g.origin = Eigen::Vector2d(-1.25, 3.5);
    writer.set_ground_truth(ramp_grid(g));
    writer.finish();
    CHECK_THROWS_AS(writer.finish(), std::logic_error);
    CHECK_THROWS_AS(writer.add_cloud_frame(poses[0], clouds[0]), std::logic_error);
  }
  const ua::Dataset dataset = ua::Dataset::open(dir);
  REQUIRE(dataset.num_frames() == 4);
  CHECK(dataset.cloud_path(3) == dir / "clouds" / "000003.ply");
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(dataset.load_cloud(k).points == clouds[k]);
    CHECK(dataset.poses()[k].timestamp == poses[k].timestamp);
    CHECK(dataset.poses()[k].T_world_base.translation() == poses[k].T_world_base.translation());
    CHECK(dataset.poses()[k].T_world_base.linear().isApprox(poses[k].T_world_base.linear(), 1e-14));
  }
  CHECK(dataset.description().vehicle.wheels == d.vehicle.wheels);
  CHECK(dataset.description().sensor.T_base_sensor.matrix() == d.sensor.T_base_sensor.matrix());
  const std::optional<undergrowth::Grid<float>> truth = dataset.load_ground_truth();
  REQUIRE(truth);
  CHECK(truth->geometry.origin == Eigen::Vector2d(-1.25, 3.5));
  CHECK(truth->geometry.resolution == 0.1);
  CHECK(truth->rows() == 4);
  CHECK(truth->cols() == 7);
  CHECK(std::isnan((*truth)(1, 2)));
  CHECK((*truth)(2, 3) == ramp_grid(truth_geometry())(2, 3));
  // Only the format's files: no temporaries.
  CHECK(count_entries(dir) == 4);  // dataset.yaml poses.txt clouds/ ground_truth.tif
  CHECK(count_entries(dir / "clouds") == 4);
}

TEST_CASE("DatasetWriter writes stereo pairs that open as a stereo dataset", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "stereo";
  ua::DatasetDescription d;
  d.vehicle.wheels = {{0.0, 0.5}, {0.0, -0.5}};
  d.sensor.type = "stereo";
  d.sensor.stereo = ua::StereoCalibration{16, 8, 20.0, 20.0, 8.0, 4.0, 0.3};
  ua::DatasetWriter writer(dir, d);
  cv::Mat left(8, 16, CV_8UC1);
  cv::Mat right(8, 16, CV_8UC1);
  cv::randu(left, 0, 255);
  cv::randu(right, 0, 255);
  writer.add_stereo_frame(ua::TimedPose{}, left, right);
  CHECK_THROWS_AS(writer.add_stereo_frame(ua::TimedPose{}, cv::Mat(9, 16, CV_8UC1), right),
                  std::invalid_argument);
  CHECK_THROWS_AS(writer.add_cloud_frame(ua::TimedPose{}, {}), std::logic_error);
  writer.finish();
  const ua::Dataset dataset = ua::Dataset::open(dir);
  REQUIRE(dataset.num_frames() == 1);
  CHECK_FALSE(dataset.load_ground_truth());
  const cv::Mat left_back = ua::read_image(dataset.left_path(0));
  const cv::Mat right_back = ua::read_image(dataset.right_path(0));
  CHECK(cv::countNonZero(left_back != left) == 0);
  CHECK(cv::countNonZero(right_back != right) == 0);
}

TEST_CASE("DatasetWriter refuses a non-empty folder and incomplete datasets", "[dataset]") {
  TempDir tmp;
  ua::DatasetDescription d;
  d.vehicle.wheels = {{0.0, 0.5}};
  write_text(tmp / "busy" / "file.txt", "x");
  check_error([&] { ua::DatasetWriter writer(tmp / "busy", d); },
              {(tmp / "busy").string(), "not empty"});
  {
    ua::DatasetWriter writer(tmp / "empty", d);
    CHECK_THROWS_AS(writer.finish(), std::logic_error);  // no frames
  }
  {
    d.ground_truth = ua::GroundTruthDescription{};
    ua::DatasetWriter writer(tmp / "no_truth", d);
    writer.add_cloud_frame(ua::TimedPose{}, {{1.0F, 2.0F, 3.0F}});
    CHECK_THROWS_AS(writer.finish(), std::logic_error);  // declared but never set
  }
  d.vehicle.wheels.clear();
  CHECK_THROWS_AS(ua::DatasetWriter(tmp / "bad", d), std::invalid_argument);
}

// ---- JSON ---------------------------------------------------------------------------------

TEST_CASE("JsonWriter writes valid JSON with null for non-finite numbers", "[dataset][json]") {
  ua::JsonWriter json;
  json.begin_object();
  json.key("name").value("a \"quoted\"\\path\n");
  json.key("rmse_mm").value(30.3);
  json.key("cells").value(std::size_t{9876});
  json.key("bias").value(std::numeric_limits<double>::quiet_NaN());
  json.key("ok").value(true);
  json.key("ms").begin_array().value(1.5).value(-2).null().end_array();
  json.key("empty").begin_object().end_object();
  json.key("nested").begin_object().key("x").value(0.1).end_object();
  json.end_object();
  CHECK(json.str() ==
        "{\n"
        "  \"name\": \"a \\\"quoted\\\"\\\\path\\n\",\n"
        "  \"rmse_mm\": 30.3,\n"
        "  \"cells\": 9876,\n"
        "  \"bias\": null,\n"
        "  \"ok\": true,\n"
        "  \"ms\": [1.5, -2, null],\n"
        "  \"empty\": {},\n"
        "  \"nested\": {\n"
        "    \"x\": 0.1\n"
        "  }\n"
        "}\n");
  CHECK(ua::JsonWriter::quote(std::string("\x01", 1)) == "\"\\u0001\"");

  ua::JsonWriter bad;
  bad.begin_object();
  CHECK_THROWS_AS(bad.value(1.0), std::logic_error);  // member without a key
  CHECK_THROWS_AS(bad.end_array(), std::logic_error);
  CHECK_THROWS_AS(bad.str(), std::logic_error);
}

// ---- sensor.frame: world (clouds already in the world frame) -----------------------------

namespace {

const char* const kWorldYaml = R"(format: undergrowth-dataset/1
sensor:
  type: points
  frame: world
)";

// A world-frame survey in two parts, without poses.txt or a vehicle.
void make_world_dataset(const fs::path& dir, const std::string& yaml = kWorldYaml) {
  write_text(dir / "dataset.yaml", yaml);
  write_text(dir / "clouds" / "part_a.xyz", "500000.5 5400000.5 300\n");
  write_text(dir / "clouds" / "part_b.xyz", "500001 5400001 301\n500002 5400002 302\n");
}

}  // namespace

TEST_CASE("A world-frame dataset opens without poses.txt and without a vehicle", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "survey";
  make_world_dataset(dir);
  const ua::Dataset dataset = ua::Dataset::open(dir);
  CHECK(dataset.is_world_frame());
  CHECK(dataset.num_frames() == 2);
  CHECK(dataset.poses().empty());
  CHECK(dataset.description().sensor.frame == "world");
  CHECK(dataset.description().vehicle.wheels.empty());
  CHECK(dataset.description().sensor.T_base_sensor.matrix().isIdentity(0.0));
  CHECK(dataset.load_cloud(1).points.size() == 2);

  // frame: sensor is the default and may be written out.
  const fs::path sensor = tmp / "sensor";
  make_valid_dataset(sensor);
  CHECK_FALSE(ua::Dataset::open(sensor).is_world_frame());
  std::string text = kValidYaml;
  text.replace(text.find("  type: points\n"), 14, "  type: points\n  frame: sensor\n");
  write_text(sensor / "dataset.yaml", text);
  CHECK(ua::Dataset::open(sensor).description().sensor.frame == "sensor");

  // A vehicle section and an identity T_base_sensor are accepted (and ignored by run).
  const fs::path with_vehicle = tmp / "with_vehicle";
  make_world_dataset(with_vehicle,
                     std::string(kWorldYaml) +
                         "  T_base_sensor: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n"
                         "vehicle:\n  wheels: [[0, 0]]\n  wheel_width: 0.2\n  "
                         "contact_length: 0.1\n");
  CHECK(ua::Dataset::open(with_vehicle).description().vehicle.wheels.size() == 1);
}

TEST_CASE("dataset.yaml's sensor.frame rules name the file and the key", "[dataset]") {
  TempDir tmp;
  const fs::path dir = tmp / "survey";
  const fs::path yaml = dir / "dataset.yaml";
  const auto open = [&] {
    (void)ua::Dataset::open(dir);
  };
  SECTION("an unknown frame") {
    make_world_dataset(dir,
                       "format: undergrowth-dataset/1\nsensor:\n  type: points\n  "
                       "frame: map\n");
    check_error(open, {yaml.string(), "sensor.frame", "'sensor'", "'world'", "got 'map'"});
  }
  SECTION("poses.txt with frame: world") {
    make_world_dataset(dir);
    write_text(dir / "poses.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
    check_error(
        open, {(dir / "poses.txt").string(), "sensor.frame: world", "already in the world frame"});
  }
  SECTION("a T_base_sensor other than the identity with frame: world") {
    make_world_dataset(dir, std::string(kWorldYaml) +
                                "  T_base_sensor: [1, 0, 0, 0.5,  0, 1, "
                                "0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n");
    check_error(open, {yaml.string(), "sensor.T_base_sensor", "identity", "frame: world"});
  }
  SECTION("type stereo with frame: world") {
    make_world_dataset(dir,
                       "format: undergrowth-dataset/1\nsensor:\n  type: stereo\n  frame: "
                       "world\n");
    check_error(open, {yaml.string(), "sensor.type", "'points' with frame: world", "'stereo'"});
  }
  SECTION("a vehicle section with a typo is still an error") {
    make_world_dataset(dir, std::string(kWorldYaml) +
                                "vehicle:\n  wheels: [[0, 0]]\n  "
                                "wheel_widht: 0.2\n");
    check_error(open, {yaml.string(), "wheel_widht"});
  }
  SECTION("frame: sensor still needs a vehicle and poses.txt") {
    make_world_dataset(dir,
                       "format: undergrowth-dataset/1\nsensor:\n  type: points\n  frame: "
                       "sensor\n  T_base_sensor: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, "
                       "0, 0, 1]\n");
    check_error(open, {yaml.string(), "vehicle", "missing"});
  }
}

TEST_CASE("A world-frame description round-trips, and DatasetWriter writes one", "[dataset]") {
  TempDir tmp;
  ua::DatasetDescription d;
  d.sensor.frame = ua::kWorldFrame;
  ua::write_dataset_yaml(tmp / "dataset.yaml", d);
  const ua::DatasetDescription back = ua::read_dataset_yaml(tmp / "dataset.yaml");
  CHECK(back.sensor.frame == "world");
  CHECK(back.vehicle.wheels.empty());
  CHECK(read_text(tmp / "dataset.yaml").find("T_base_sensor: [") == std::string::npos);

  ua::DatasetDescription bad = d;
  bad.sensor.T_base_sensor.translation().x() = 1.0;
  CHECK_THROWS_AS(ua::write_dataset_yaml(tmp / "bad.yaml", bad), std::invalid_argument);
  bad = d;
  bad.sensor.frame = "map";
  CHECK_THROWS_AS(ua::write_dataset_yaml(tmp / "bad.yaml", bad), std::invalid_argument);

  ua::DatasetWriter writer(tmp / "written", d);
  CHECK_THROWS_AS(writer.add_cloud_frame(ua::TimedPose{}, {}), std::logic_error);
  writer.add_world_cloud({{1.0F, 2.0F, 3.0F}});
  writer.add_world_cloud({{4.0F, 5.0F, 6.0F}, {7.0F, 8.0F, 9.0F}});
  writer.finish();
  CHECK_FALSE(fs::exists(tmp / "written" / "poses.txt"));
  const ua::Dataset dataset = ua::Dataset::open(tmp / "written");
  CHECK(dataset.is_world_frame());
  REQUIRE(dataset.num_frames() == 2);
  CHECK(dataset.load_cloud(1).points[1] == Eigen::Vector3f(7.0F, 8.0F, 9.0F));

  ua::DatasetDescription sensor_frame;
  sensor_frame.vehicle.wheels = {{0.0, 0.0}};
  ua::DatasetWriter sensor_writer(tmp / "sensor_written", sensor_frame);
  CHECK_THROWS_AS(sensor_writer.add_world_cloud({}), std::logic_error);
}
