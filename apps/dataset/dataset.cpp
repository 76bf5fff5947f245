// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/dataset.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include <yaml-cpp/yaml.h>

#include "dataset/geotiff.hpp"
#include "dataset/yaml_support.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::apps {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail_at(const fs::path& path, const std::string& problem) {
  throw std::runtime_error(path.string() + ": " + problem);
}

// Shortest text that parses back to exactly `value`.
std::string shortest(double value) {
  std::array<char, 64> buffer{};
  const std::to_chars_result result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

bool parse_double(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* const last = token.data() + token.size();
  const std::from_chars_result result = std::from_chars(token.data(), last, value);
  return result.ec == std::errc() && result.ptr == last;
}

std::vector<std::string_view> split_blanks(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) != 0) ++i;
    const std::size_t start = i;
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) == 0) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

bool is_image_file(const fs::path& file) {
  static const char* const kExtensions[] = {".png", ".jpg", ".jpeg", ".pgm",
                                            ".ppm", ".bmp", ".tif",  ".tiff"};
  const std::string ext = lower(file.extension().string());
  return std::any_of(std::begin(kExtensions), std::end(kExtensions),
                     [&](const char* e) { return ext == e; });
}

// Sorted names of the regular, non-hidden files in `dir` that `accept` takes.
template <typename Accept>
std::vector<std::string> list_frames(const fs::path& dir, Accept accept) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& path = it->path();
    const std::string name = path.filename().string();
    if (name.empty() || name.front() == '.') continue;
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec) || !accept(path)) continue;
    names.push_back(name);
  }
  if (ec) fail_at(dir, "cannot list: " + ec.message());
  std::sort(names.begin(), names.end());
  return names;
}

Eigen::Matrix4d matrix_from_row_major(const std::vector<double>& v) {
  Eigen::Matrix4d m;
  for (std::size_t i = 0; i < 16; ++i) {
    m(static_cast<Eigen::Index>(i / 4), static_cast<Eigen::Index>(i % 4)) = v[i];
  }
  return m;
}

// Empty when `m` is a rigid transform; otherwise what is wrong with it.
std::string rigid_transform_problem(const Eigen::Matrix4d& m) {
  const Eigen::RowVector4d last_row = m.row(3);
  if ((last_row - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff() > 1e-9) {
    return "the last row must be 0 0 0 1";
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double error = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(error < 1e-3) || !(r.determinant() > 0.0)) {
    return "the rotation part (first 3 columns of the first 3 rows) is not a rotation matrix "
           "(max |R^T R - I| = " +
           shortest(error) + ", det = " + shortest(r.determinant()) + ")";
  }
  return {};
}

void check_positive(double value, const char* key) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("dataset description: ") + key +
                                " must be finite and > 0, got " + shortest(value));
  }
}

void check_finite(double value, const char* key) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument(std::string("dataset description: ") + key + " must be finite");
  }
}

// The vehicle section of dataset.yaml into `out`.
void read_vehicle(const YamlDocument& doc, const YAML::Node& vehicle, VehicleGeometry& out) {
  doc.check_mapping(vehicle, "vehicle",
                    {"wheels", "wheel_width", "contact_length", "contact_height"});
  const YAML::Node wheels = doc.require(vehicle, "wheels", "vehicle");
  if (!wheels.IsSequence() || wheels.size() == 0) {
    doc.fail("vehicle.wheels",
             "expected a list of one or more [x, y] contact points, got " +
                 YamlDocument::describe(wheels),
             &wheels);
  }
  for (std::size_t i = 0; i < wheels.size(); ++i) {
    out.wheels.push_back(doc.vector2(wheels[i], "vehicle.wheels[" + std::to_string(i) + "]"));
  }
  out.wheel_width =
      doc.positive_number(doc.require(vehicle, "wheel_width", "vehicle"), "vehicle.wheel_width");
  out.contact_length = doc.positive_number(doc.require(vehicle, "contact_length", "vehicle"),
                                           "vehicle.contact_length");
  if (const YAML::Node height = vehicle["contact_height"]) {
    out.contact_height = doc.number(height, "vehicle.contact_height");
    if (!(std::abs(out.contact_height) <= VehicleGeometry::kMaxContactHeight)) {
      doc.fail("vehicle.contact_height",
               "expected a number within +-5 (metres), got " + YamlDocument::describe(height),
               &height);
    }
  }
}

// dataset.yaml's vehicle section, appended to `y`.
void write_vehicle(const VehicleGeometry& v, std::string& y) {
  y += "vehicle:\n  wheels:  # contact points in the base frame [m]\n";
  for (const Eigen::Vector2d& w : v.wheels) {
    y += "    - [" + yaml_number(w.x()) + ", " + yaml_number(w.y()) + "]\n";
  }
  y += "  wheel_width: " + yaml_number(v.wheel_width) + "\n";
  y += "  contact_length: " + yaml_number(v.contact_length) + "\n";
  if (v.contact_height != 0.0) {  // optional key: datasets without it stay as they were
    y += "  contact_height: " + yaml_number(v.contact_height) +
         "  # base-frame z of the ground under the wheels [m]\n";
  }
}

}  // namespace

// ---- dataset.yaml --------------------------------------------------------------------------

DatasetDescription read_dataset_yaml(const fs::path& file) {
  const YamlDocument doc(file);
  const YAML::Node& root = doc.root();
  DatasetDescription description;

  const YAML::Node format = doc.require(root, "format", "");
  const std::string format_text = doc.string(format, "format");
  if (format_text != kDatasetFormat) {
    doc.fail("format", std::string("expected '") + kDatasetFormat + "', got '" + format_text + "'",
             &format);
  }

  // sensor.frame first: a world-frame dataset has no base frame, so its vehicle is optional.
  const YAML::Node sensor = doc.require(root, "sensor", "");
  doc.check_mapping(sensor, "sensor", {"type", "frame", "T_base_sensor", "stereo"});
  if (const YAML::Node frame = sensor["frame"]) {
    description.sensor.frame = doc.string(frame, "sensor.frame");
    if (description.sensor.frame != kSensorFrame && description.sensor.frame != kWorldFrame) {
      doc.fail("sensor.frame",
               "expected 'sensor' (clouds in the sensor frame, with poses.txt) or 'world' (clouds "
               "already in the world frame, no poses.txt), got '" +
                   description.sensor.frame + "'",
               &frame);
    }
  }
  const bool world = description.sensor.frame == kWorldFrame;

  const YAML::Node vehicle = world ? root["vehicle"] : doc.require(root, "vehicle", "");
  if (vehicle.IsDefined() && !(world && vehicle.IsNull())) {
    read_vehicle(doc, vehicle, description.vehicle);
  }

  const YAML::Node type = doc.require(sensor, "type", "sensor");
  description.sensor.type = doc.string(type, "sensor.type");
  if (description.sensor.type != "points" && description.sensor.type != "stereo") {
    doc.fail("sensor.type", "expected 'points' or 'stereo', got '" + description.sensor.type + "'",
             &type);
  }
  if (world && description.sensor.type != "points") {
    doc.fail("sensor.type",
             "expected 'points' with frame: world (a world-frame dataset holds point clouds "
             "already in the world frame), got '" +
                 description.sensor.type + "'",
             &type);
  }
  const YAML::Node transform =
      world ? sensor["T_base_sensor"] : doc.require(sensor, "T_base_sensor", "sensor");
  if (transform.IsDefined()) {
    const Eigen::Matrix4d m =
        matrix_from_row_major(doc.numbers(transform, "sensor.T_base_sensor", 16));
    const std::string problem = rigid_transform_problem(m);
    if (!problem.empty()) {
      doc.fail("sensor.T_base_sensor",
               "expected a rigid transform as 16 numbers in row-major order: " + problem,
               &transform);
    }
    if (world && !m.isIdentity(1e-12)) {
      doc.fail("sensor.T_base_sensor",
               "expected the identity (or no T_base_sensor) with frame: world: the clouds are "
               "already in the world frame, there is no base frame to move them by",
               &transform);
    }
    description.sensor.T_base_sensor.matrix() = m;
  }

  const YAML::Node stereo = sensor["stereo"];
  if (stereo.IsDefined() && !stereo.IsNull()) {
    doc.check_mapping(stereo, "sensor.stereo",
                      {"width", "height", "fx", "fy", "cx", "cy", "baseline"});
    const auto get = [&](const char* key) {
      return doc.require(stereo, key, "sensor.stereo");
    };
    const auto name = [](const char* key) {
      return std::string("sensor.stereo.") + key;
    };
    StereoCalibration calibration;
    calibration.width = doc.positive_int(get("width"), name("width"));
    calibration.height = doc.positive_int(get("height"), name("height"));
    calibration.fx = doc.positive_number(get("fx"), name("fx"));
    calibration.fy = doc.positive_number(get("fy"), name("fy"));
    calibration.cx = doc.number(get("cx"), name("cx"));
    calibration.cy = doc.number(get("cy"), name("cy"));
    calibration.baseline = doc.positive_number(get("baseline"), name("baseline"));
    description.sensor.stereo = calibration;
  } else if (description.sensor.type == "stereo") {
    doc.fail("sensor.stereo", "missing (required for type: stereo)", &sensor);
  }

  const YAML::Node ground_truth = root["ground_truth"];
  if (ground_truth.IsDefined() && !ground_truth.IsNull()) {
    doc.check_mapping(ground_truth, "ground_truth", {"file", "origin", "resolution"});
    GroundTruthDescription gt;
    const YAML::Node gt_file = doc.require(ground_truth, "file", "ground_truth");
    gt.file = doc.string(gt_file, "ground_truth.file");
    if (gt.file.empty() || fs::path(gt.file).is_absolute()) {
      doc.fail("ground_truth.file",
               "expected a file name relative to the dataset folder, got '" + gt.file + "'",
               &gt_file);
    }
    gt.origin =
        doc.vector2(doc.require(ground_truth, "origin", "ground_truth"), "ground_truth.origin");
    gt.resolution = doc.positive_number(doc.require(ground_truth, "resolution", "ground_truth"),
                                        "ground_truth.resolution");
    description.ground_truth = gt;
  }

  const YAML::Node crs = root["crs"];
  if (crs.IsDefined() && !crs.IsNull()) {
    const std::string text = doc.string(crs, "crs");
    try {
      description.crs_epsg = parse_epsg(text, "crs");
    } catch (const std::invalid_argument&) {
      doc.fail("crs",
               "expected a projected CRS as EPSG:<code> with a code in 1024..32766 (e.g. "
               "EPSG:32632), got '" +
                   text + "'",
               &crs);
    }
  }
  return description;
}

void validate(const DatasetDescription& d) {
  if (d.sensor.frame != kSensorFrame && d.sensor.frame != kWorldFrame) {
    throw std::invalid_argument(
        "dataset description: sensor.frame must be 'sensor' or 'world', got '" + d.sensor.frame +
        "'");
  }
  const bool world = d.sensor.frame == kWorldFrame;
  if (world && d.sensor.type != "points") {
    throw std::invalid_argument(
        "dataset description: sensor.frame world takes sensor.type 'points' only, got '" +
        d.sensor.type + "'");
  }
  if (world && !d.sensor.T_base_sensor.matrix().isIdentity(1e-12)) {
    throw std::invalid_argument(
        "dataset description: sensor.T_base_sensor must be the identity with sensor.frame world");
  }
  if (d.vehicle.wheels.empty() && !world) {
    throw std::invalid_argument("dataset description: vehicle.wheels must hold at least one wheel");
  }
  for (const Eigen::Vector2d& w : d.vehicle.wheels) {
    if (!w.allFinite()) {
      throw std::invalid_argument("dataset description: vehicle.wheels must be finite");
    }
  }
  check_positive(d.vehicle.wheel_width, "vehicle.wheel_width");
  check_positive(d.vehicle.contact_length, "vehicle.contact_length");
  if (!(std::abs(d.vehicle.contact_height) <= VehicleGeometry::kMaxContactHeight)) {
    throw std::invalid_argument(
        "dataset description: vehicle.contact_height must be finite and within +-5 m");
  }
  if (d.sensor.type != "points" && d.sensor.type != "stereo") {
    throw std::invalid_argument(
        "dataset description: sensor.type must be 'points' or 'stereo', got '" + d.sensor.type +
        "'");
  }
  if (!d.sensor.T_base_sensor.matrix().allFinite()) {
    throw std::invalid_argument("dataset description: sensor.T_base_sensor must be finite");
  }
  const std::string problem = rigid_transform_problem(d.sensor.T_base_sensor.matrix());
  if (!problem.empty()) {
    throw std::invalid_argument("dataset description: sensor.T_base_sensor: " + problem);
  }
  if (d.sensor.type == "stereo" && !d.sensor.stereo) {
    throw std::invalid_argument("dataset description: sensor.stereo is required for type stereo");
  }
  if (d.sensor.stereo) {
    const StereoCalibration& s = *d.sensor.stereo;
    if (s.width <= 0 || s.height <= 0) {
      throw std::invalid_argument(
          "dataset description: sensor.stereo width and height must be > 0");
    }
    check_positive(s.fx, "sensor.stereo.fx");
    check_positive(s.fy, "sensor.stereo.fy");
    check_finite(s.cx, "sensor.stereo.cx");
    check_finite(s.cy, "sensor.stereo.cy");
    check_positive(s.baseline, "sensor.stereo.baseline");
  }
  if (d.ground_truth) {
    if (d.ground_truth->file.empty() || fs::path(d.ground_truth->file).is_absolute()) {
      throw std::invalid_argument(
          "dataset description: ground_truth.file must be a relative file name");
    }
    if (!d.ground_truth->origin.allFinite()) {
      throw std::invalid_argument("dataset description: ground_truth.origin must be finite");
    }
    check_positive(d.ground_truth->resolution, "ground_truth.resolution");
  }
}

void write_dataset_yaml(const fs::path& file, const DatasetDescription& d) {
  validate(d);
  const bool world = d.sensor.frame == kWorldFrame;
  std::string y;
  y += "format: " + std::string(kDatasetFormat) + "\n";
  if (!d.vehicle.wheels.empty()) write_vehicle(d.vehicle, y);  // optional with frame: world
  y += "sensor:\n  type: " + d.sensor.type + "\n";
  if (world) {
    y += "  frame: world  # the clouds are in the world frame: no poses.txt, no T_base_sensor\n";
  } else {
    y += "  T_base_sensor: [";
    const Eigen::Matrix4d& m = d.sensor.T_base_sensor.matrix();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) {
        y += yaml_number(m(r, c));
        if (r != 3 || c != 3) y += c == 3 ? ",  " : ", ";
      }
    }
    y += "]\n";
  }
  if (d.sensor.stereo) {
    const StereoCalibration& s = *d.sensor.stereo;
    y += "  stereo:\n";
    y += "    width: " + std::to_string(s.width) + "\n";
    y += "    height: " + std::to_string(s.height) + "\n";
    y += "    fx: " + yaml_number(s.fx) + "\n";
    y += "    fy: " + yaml_number(s.fy) + "\n";
    y += "    cx: " + yaml_number(s.cx) + "\n";
    y += "    cy: " + yaml_number(s.cy) + "\n";
    y += "    baseline: " + yaml_number(s.baseline) + "  # [m]\n";
  }
  if (d.ground_truth) {
    const GroundTruthDescription& gt = *d.ground_truth;
    // Quoted so that any file name stays a string.
    y += "ground_truth:\n  file: " + YAML::Dump(YAML::Node(gt.file)) + "\n";
    y += "  origin: [" + yaml_number(gt.origin.x()) + ", " + yaml_number(gt.origin.y()) +
         "]  # world x, y of the outer corner of cell (row 0, col 0) [m]\n";
    y += "  resolution: " + yaml_number(gt.resolution) + "  # [m]\n";
  }
  if (d.crs_epsg) {
    y += "crs: EPSG:" + std::to_string(*d.crs_epsg) + "  # the poses' projected CRS\n";
  }
  write_text_atomically(file, y);
}

// ---- vehicle blocks ------------------------------------------------------------------------

namespace {

VehicleGeometry vehicle_of(const YamlDocument& doc) {
  VehicleGeometry vehicle;
  read_vehicle(doc, doc.require(doc.root(), "vehicle", ""), vehicle);
  DatasetDescription check;
  check.vehicle = vehicle;
  try {
    validate(check);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(doc.file().string() + ": " + e.what());
  }
  return vehicle;
}

}  // namespace

VehicleGeometry parse_vehicle_yaml(const std::string& text, const std::string& name) {
  return vehicle_of(YamlDocument::from_text(text, name));
}

VehicleGeometry read_vehicle_yaml(const fs::path& file) {
  return vehicle_of(YamlDocument(file));
}

std::string vehicle_yaml(const VehicleGeometry& vehicle) {
  std::string y;
  write_vehicle(vehicle, y);
  return y;
}

// ---- poses.txt (TUM) -----------------------------------------------------------------------

TimedPose TumRecord::pose() const {
  TimedPose pose;
  pose.timestamp = timestamp;
  pose.T_world_base = Eigen::Isometry3d::Identity();
  pose.T_world_base.linear() = rotation.normalized().toRotationMatrix();
  pose.T_world_base.translation() = translation;
  return pose;
}

std::vector<TimedPose> read_tum_poses(const fs::path& file) {
  std::vector<TimedPose> poses;
  for (const TumRecord& record : read_tum_records(file)) poses.push_back(record.pose());
  return poses;
}

std::vector<TumRecord> read_tum_records(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) fail_at(file, "cannot open: no such file");
  std::ifstream in(file, std::ios::binary);
  if (!in) fail_at(file, "cannot open for reading");
  std::vector<TumRecord> poses;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string at = file.string() + ":" + std::to_string(number) + ": ";
    const std::vector<std::string_view> tokens = split_blanks(line);
    if (tokens.empty() || tokens.front().front() == '#') continue;
    if (tokens.size() != 8) {
      throw std::runtime_error(at + "expected 8 numbers (timestamp tx ty tz qx qy qz qw), got " +
                               std::to_string(tokens.size()) + " fields");
    }
    double v[8] = {};
    for (std::size_t i = 0; i < 8; ++i) {
      if (!parse_double(tokens[i], v[i])) {
        throw std::runtime_error(at + "non-numeric token '" + std::string(tokens[i]) + "'");
      }
      if (!std::isfinite(v[i])) {
        throw std::runtime_error(at + "non-finite value '" + std::string(tokens[i]) + "'");
      }
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // (w, x, y, z)
    const double norm = q.norm();
    if (!(norm > 1e-6)) {
      throw std::runtime_error(at + "quaternion (qx qy qz qw) has near-zero norm " +
                               shortest(norm));
    }
    TumRecord record;
    record.timestamp = v[0];
    record.translation = Eigen::Vector3d(v[1], v[2], v[3]);
    record.rotation = q;
    poses.push_back(record);
  }
  if (in.bad()) fail_at(file, "read error");
  return poses;
}

void write_tum_poses(const fs::path& file, const std::vector<TimedPose>& poses) {
  std::string text = "# timestamp tx ty tz qx qy qz qw  (T_world_base; seconds, metres)\n";
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const TimedPose& pose = poses[k];
    if (!std::isfinite(pose.timestamp) || !pose.T_world_base.matrix().allFinite()) {
      throw std::invalid_argument(file.string() + ": pose " + std::to_string(k) + " is not finite");
    }
    Eigen::Quaterniond q(pose.T_world_base.rotation());
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // canonical sign: qw >= 0
    const Eigen::Vector3d t = pose.T_world_base.translation();
    text += shortest(pose.timestamp) + " " + shortest(t.x()) + " " + shortest(t.y()) + " " +
            shortest(t.z()) + " " + shortest(q.x()) + " " + shortest(q.y()) + " " +
            shortest(q.z()) + " " + shortest(q.w()) + "\n";
  }
  write_text_atomically(file, text);
}

// ---- Dataset -------------------------------------------------------------------------------

Dataset Dataset::open(const fs::path& dir, const DatasetOpenOptions& options) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) fail_at(dir, "dataset folder does not exist");
  if (!fs::is_directory(dir, ec)) fail_at(dir, "not a directory (expected a dataset folder)");

  Dataset dataset;
  dataset.root_ = dir;
  const fs::path yaml = dir / "dataset.yaml";
  if (!fs::exists(yaml, ec)) {
    fail_at(yaml, "missing (every dataset folder needs one; see docs/dataset-format.md)");
  }
  dataset.description_ = read_dataset_yaml(yaml);

  std::string frames_folder;
  if (dataset.is_stereo()) {
    const fs::path left = dir / "left";
    const fs::path right = dir / "right";
    for (const fs::path& d : {left, right}) {
      if (!fs::is_directory(d, ec)) fail_at(d, "missing (sensor.type is stereo)");
    }
    const std::vector<std::string> left_names = list_frames(left, is_image_file);
    const std::vector<std::string> right_names = list_frames(right, is_image_file);
    // Same names in both: report the first one without a partner.
    std::vector<std::string> only_left, only_right;
    std::set_difference(left_names.begin(), left_names.end(), right_names.begin(),
                        right_names.end(), std::back_inserter(only_left));
    std::set_difference(right_names.begin(), right_names.end(), left_names.begin(),
                        left_names.end(), std::back_inserter(only_right));
    if (!only_left.empty()) {
      fail_at(left / only_left.front(), "has no partner right/" + only_left.front() +
                                            " (left/ and right/ must hold the "
                                            "same file names; " +
                                            std::to_string(only_left.size()) + " left-only, " +
                                            std::to_string(only_right.size()) + " right-only)");
    }
    if (!only_right.empty()) {
      fail_at(right / only_right.front(), "has no partner left/" + only_right.front() +
                                              " (left/ and right/ must hold the "
                                              "same file names; " +
                                              std::to_string(only_right.size()) + " right-only)");
    }
    if (left_names.empty()) fail_at(left, "no image files (.png, .jpg, .pgm, .tif, ...)");
    dataset.frames_ = left_names;
    frames_folder = "left/";
  } else {
    const fs::path clouds = dir / "clouds";
    if (!fs::is_directory(clouds, ec)) fail_at(clouds, "missing (sensor.type is points)");
    dataset.frames_ = list_frames(clouds, [](const fs::path& p) { return io::is_point_file(p); });
    if (dataset.frames_.empty()) fail_at(clouds, "no point files (.ply, .pcd, .bin, .xyz)");
    frames_folder = "clouds/";
  }

  const fs::path poses = dir / "poses.txt";
  if (dataset.is_world_frame()) {
    if (fs::exists(poses, ec)) {
      fail_at(poses,
              "present, but dataset.yaml says sensor.frame: world: the clouds are already in the "
              "world frame and take no trajectory (remove poses.txt, or use frame: sensor for "
              "sensor-frame clouds)");
    }
  } else if (fs::exists(poses, ec)) {
    dataset.poses_ = read_tum_poses(poses);
    if (dataset.poses_.size() != dataset.frames_.size()) {
      fail_at(poses, std::to_string(dataset.poses_.size()) + " poses but " +
                         std::to_string(dataset.frames_.size()) + " frames in " + frames_folder +
                         " (one pose line per frame)");
    }
  } else if (options.require_poses) {
    fail_at(poses, "missing (required unless the run computes visual odometry)");
  }

  const fs::path default_truth = dir / "ground_truth.tif";
  if (dataset.description_.ground_truth) {
    const fs::path truth = dataset.ground_truth_path();
    if (!fs::is_regular_file(truth, ec)) {
      fail_at(truth, "missing, but dataset.yaml declares a ground_truth block");
    }
  } else if (fs::exists(default_truth, ec)) {
    fail_at(default_truth,
            "exists but dataset.yaml has no ground_truth block (add one with file, origin and "
            "resolution)");
  }
  return dataset;
}

fs::path Dataset::ground_truth_path() const {
  const std::string& name = description_.ground_truth->file;
  const fs::path yaml = root_ / "dataset.yaml";
  const auto outside = [&](const std::string& why) {
    fail_at(yaml, "ground_truth.file: '" + name + "' " + why +
                      " (it must name a file inside the dataset folder)");
  };
  if (fs::path(name).is_absolute()) outside("is an absolute path");
  // Symlinks resolved: a link inside the folder must not lead out of it either.
  std::error_code ec;
  const fs::path root = fs::canonical(root_, ec);
  if (ec) fail_at(root_, "cannot resolve the dataset folder: " + ec.message());
  const fs::path resolved = fs::weakly_canonical(root / name, ec);
  if (ec) outside("cannot be resolved (" + ec.message() + ")");
  const fs::path relative = resolved.lexically_relative(root);
  if (relative.empty() || *relative.begin() == ".." || relative == ".") {
    outside("resolves to " + resolved.string() + ", outside the dataset folder");
  }
  return root_ / name;
}

void Dataset::check_frame(std::size_t k, bool stereo) const {
  if (stereo != is_stereo()) {
    throw std::logic_error(root_.string() + ": a " + description_.sensor.type + " dataset has no " +
                           (stereo ? "stereo images" : "point clouds"));
  }
  if (k >= frames_.size()) {
    throw std::out_of_range(root_.string() + ": frame " + std::to_string(k) + " out of range (" +
                            std::to_string(frames_.size()) + " frames)");
  }
}

fs::path Dataset::cloud_path(std::size_t k) const {
  check_frame(k, false);
  if (in_memory_) {
    throw std::logic_error(root_.string() + ": frame " + std::to_string(k) +
                           " is not a file (the dataset's maker reads its clouds)");
  }
  return root_ / "clouds" / frames_[k];
}

fs::path Dataset::left_path(std::size_t k) const {
  check_frame(k, true);
  return root_ / "left" / frames_[k];
}

fs::path Dataset::right_path(std::size_t k) const {
  check_frame(k, true);
  return root_ / "right" / frames_[k];
}

io::PointCloudData Dataset::load_cloud(std::size_t k) const {
  return io::read_points(cloud_path(k));
}

Dataset Dataset::from_frames(const fs::path& source,
                             const DatasetDescription& description,
                             std::vector<std::string> frame_names,
                             std::vector<TimedPose> poses) {
  validate(description);
  if (description.sensor.type != "points" || description.sensor.frame != kSensorFrame ||
      description.ground_truth) {
    throw std::invalid_argument(source.string() +
                                ": a dataset of frames takes points in the sensor frame, without "
                                "ground truth");
  }
  if (frame_names.empty() || frame_names.size() != poses.size()) {
    throw std::invalid_argument(source.string() + ": " + std::to_string(frame_names.size()) +
                                " frame names for " + std::to_string(poses.size()) +
                                " poses (at least one frame, one name per pose)");
  }
  Dataset dataset;
  dataset.root_ = source;
  dataset.description_ = description;
  dataset.frames_ = std::move(frame_names);
  dataset.poses_ = std::move(poses);
  dataset.in_memory_ = true;
  return dataset;
}

std::optional<Grid<float>> Dataset::load_ground_truth() const {
  if (!description_.ground_truth) return std::nullopt;
  const GroundTruthDescription& gt = *description_.ground_truth;
  return read_raster_tif(ground_truth_path(), gt.origin, gt.resolution);
}

// ---- DatasetWriter -------------------------------------------------------------------------

DatasetWriter::DatasetWriter(const fs::path& dir, const DatasetDescription& description)
    : root_(dir), description_(description) {
  validate(description_);
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) fail_at(dir, "exists and is not a directory");
    if (!fs::is_empty(dir, ec)) fail_at(dir, "exists and is not empty (refusing to overwrite)");
  }
  const std::vector<std::string> folders = description_.sensor.type == "stereo"
                                               ? std::vector<std::string>{"left", "right"}
                                               : std::vector<std::string>{"clouds"};
  for (const std::string& folder : folders) {
    fs::create_directories(dir / folder, ec);
    if (ec) fail_at(dir / folder, "cannot create: " + ec.message());
  }
}

std::string DatasetWriter::next_frame_stem() const {
  char stem[16];
  std::snprintf(stem, sizeof(stem), "%06zu", num_frames());
  return stem;
}

void DatasetWriter::check_can_add(const char* type) const {
  if (finished_) throw std::logic_error(root_.string() + ": frame added after finish()");
  if (description_.sensor.type != type) {
    throw std::logic_error(root_.string() + ": cannot add a " + type + " frame to a " +
                           description_.sensor.type + " dataset");
  }
  if (num_frames() >= 1000000) {
    throw std::logic_error(root_.string() + ": more than 999999 frames (%06d names)");
  }
}

void DatasetWriter::add_cloud_frame(const TimedPose& pose,
                                    const std::vector<Eigen::Vector3f>& points_sensor) {
  check_can_add("points");
  if (description_.sensor.frame == kWorldFrame) {
    throw std::logic_error(root_.string() +
                           ": a world-frame dataset takes add_world_cloud(), without a pose");
  }
  const fs::path file = root_ / "clouds" / (next_frame_stem() + ".ply");
  io::write_ply(file, points_sensor);  // atomic itself
  poses_.push_back(pose);
}

void DatasetWriter::add_world_cloud(const std::vector<Eigen::Vector3f>& points_world) {
  check_can_add("points");
  if (description_.sensor.frame != kWorldFrame) {
    throw std::logic_error(root_.string() +
                           ": add_world_cloud() needs a world-frame dataset (sensor.frame world)");
  }
  io::write_ply(root_ / "clouds" / (next_frame_stem() + ".ply"), points_world);  // atomic itself
  ++world_clouds_;
}

void DatasetWriter::set_ground_truth(const Grid<float>& dem) {
  if (finished_) throw std::logic_error(root_.string() + ": set_ground_truth() after finish()");
  write_raster_tif(root_ / "ground_truth.tif", dem);
  GroundTruthDescription gt;
  gt.file = "ground_truth.tif";
  gt.origin = dem.geometry.origin;
  gt.resolution = dem.geometry.resolution;
  description_.ground_truth = gt;
  ground_truth_written_ = true;
}

void DatasetWriter::finish() {
  if (finished_) throw std::logic_error(root_.string() + ": finish() called twice");
  if (num_frames() == 0) {
    throw std::logic_error(root_.string() + ": finish() without any frame");
  }
  if (description_.ground_truth && !ground_truth_written_) {
    throw std::logic_error(root_.string() +
                           ": the description declares ground truth but set_ground_truth() "
                           "was not called");
  }
  if (description_.sensor.frame != kWorldFrame) write_tum_poses(root_ / "poses.txt", poses_);
  write_dataset_yaml(root_ / "dataset.yaml", description_);  // last: marks the folder complete
  finished_ = true;
}

}  // namespace undergrowth::apps
