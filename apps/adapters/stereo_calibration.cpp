// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/stereo_calibration.hpp"

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include "dataset/dataset.hpp"

namespace undergrowth::apps {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& problem) {
  throw std::runtime_error(file + ": " + problem);
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open calibration file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, "cannot read calibration file");
  return text.str();
}

// ---- OpenCV FileStorage --------------------------------------------------------------------

cv::FileStorage open_storage(const std::string& path) {
  std::string text = read_text(path);
  // FileStorage insists on the directive; hand-written files often lack it.
  if (text.rfind("%YAML", 0) != 0) text = "%YAML:1.0\n---\n" + text;
  try {
    cv::FileStorage fs(
        text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) fail(path, "not a readable OpenCV FileStorage YAML file");
    return fs;
  } catch (const cv::Exception& e) {
    fail(path, "not a readable OpenCV FileStorage YAML file (" + e.msg + ")");
  }
}

cv::FileNode find_node(const cv::FileStorage& fs, std::initializer_list<const char*> keys) {
  for (const char* key : keys) {
    cv::FileNode node = fs[key];
    if (!node.empty() && !node.isNone()) return node;
  }
  return {};
}

std::string key_list(std::initializer_list<const char*> keys) {
  std::string out;
  for (const char* key : keys) out += (out.empty() ? "" : " or ") + std::string(key);
  return out;
}

// A matrix given either as !!opencv-matrix or as a plain flow sequence of numbers. `rows` or
// `cols` < 0 means "any" (distortion vectors); the result is rows x cols CV_64F.
cv::Mat read_matrix(const cv::FileStorage& fs,
                    const std::string& path,
                    std::initializer_list<const char*> keys,
                    int rows,
                    int cols,
                    bool required = true) {
  const cv::FileNode node = find_node(fs, keys);
  if (node.empty()) {
    if (!required) return {};
    fail(path, "missing " + key_list(keys));
  }
  cv::Mat m;
  try {
    if (node.isSeq()) {
      std::vector<double> values;
      node >> values;
      m = cv::Mat(values, true).reshape(1, 1);
    } else {
      node >> m;
    }
  } catch (const cv::Exception& e) {
    fail(path, "malformed " + key_list(keys) + " (" + e.msg + ")");
  }
  if (m.empty()) fail(path, "malformed or empty " + key_list(keys));
  m.convertTo(m, CV_64F);
  if (rows > 0 && cols > 0) {
    if (static_cast<int>(m.total()) != rows * cols) {
      fail(path, key_list(keys) + " must have " + std::to_string(rows * cols) + " elements, has " +
                     std::to_string(m.total()));
    }
    m = m.reshape(1, rows).clone();
  } else {
    m = m.reshape(1, 1).clone();  // distortion: a row vector
  }
  if (!cv::checkRange(m)) fail(path, key_list(keys) + " has non-finite values");
  return m;
}

cv::Size read_size(const cv::FileStorage& fs, const std::string& path) {
  const cv::FileNode size = find_node(fs, {"image_size", "imageSize"});
  if (!size.empty()) {
    std::vector<int> wh;
    try {
      size >> wh;
    } catch (const cv::Exception&) {
      wh.clear();
    }
    if (wh.size() != 2) fail(path, "image_size must be [width, height]");
    return {wh[0], wh[1]};
  }
  const cv::FileNode w = find_node(fs, {"image_width", "width"});
  const cv::FileNode h = find_node(fs, {"image_height", "height"});
  if (w.empty() || h.empty() || !w.isInt() || !h.isInt()) {
    fail(path, "missing image size (image_size: [w, h], or image_width and image_height)");
  }
  return {static_cast<int>(w), static_cast<int>(h)};
}

void check_distortion(const cv::Mat& D, const std::string& path, const char* name) {
  const auto n = D.total();
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    fail(path, std::string(name) + " must have 0, 4, 5, 8, 12 or 14 coefficients, has " +
                   std::to_string(n));
  }
}

// ---- ROS camera_info ---------------------------------------------------------------------

cv::Mat ros_matrix(
    const YAML::Node& root, const std::string& path, const char* key, int rows, int cols) {
  const YAML::Node node = root[key];
  if (!node) fail(path, std::string("missing ") + key);
  const YAML::Node data = node.IsMap() ? node["data"] : node;
  if (!data || !data.IsSequence()) fail(path, std::string(key) + ": missing data sequence");
  std::vector<double> values;
  try {
    values = data.as<std::vector<double>>();
  } catch (const YAML::Exception&) {
    fail(path, std::string(key) + ": data must be numbers");
  }
  if (rows > 0 && static_cast<int>(values.size()) != rows * cols) {
    fail(path, std::string(key) + " must have " + std::to_string(rows * cols) + " elements, has " +
                   std::to_string(values.size()));
  }
  cv::Mat m = cv::Mat(values, true).reshape(1, rows > 0 ? rows : 1).clone();
  if (!cv::checkRange(m)) fail(path, std::string(key) + " has non-finite values");
  return m;
}

RawCamera read_ros_camera(const std::string& path, cv::Size& size) {
  YAML::Node root;
  try {
    root = YAML::Load(read_text(path));
  } catch (const YAML::Exception& e) {
    fail(path, "not valid YAML (" + std::string(e.what()) + ")");
  }
  if (!root.IsMap()) fail(path, "not a camera_info YAML mapping");
  try {
    if (!root["image_width"] || !root["image_height"]) {
      fail(path, "missing image_width or image_height");
    }
    size = {root["image_width"].as<int>(), root["image_height"].as<int>()};
  } catch (const YAML::Exception&) {
    fail(path, "image_width and image_height must be integers");
  }
  RawCamera camera;
  camera.K = cv::Matx33d(ros_matrix(root, path, "camera_matrix", 3, 3));
  camera.D = root["distortion_coefficients"]
                 ? ros_matrix(root, path, "distortion_coefficients", -1, 0)
                 : cv::Mat();
  const std::string model =
      root["distortion_model"] ? root["distortion_model"].as<std::string>() : "plumb_bob";
  if (model == "plumb_bob" || model == "rational_polynomial") {
    camera.model = DistortionModel::kPlumbBob;
    check_distortion(camera.D, path, "distortion_coefficients");
  } else if (model == "equidistant" || model == "fisheye") {
    camera.model = DistortionModel::kEquidistant;
    if (camera.D.total() != 4) fail(path, "equidistant distortion needs 4 coefficients");
  } else {
    fail(path, "unsupported distortion_model '" + model +
                   "' (plumb_bob, rational_polynomial or equidistant)");
  }
  camera.R_rect_camera = cv::Matx33d(ros_matrix(root, path, "rectification_matrix", 3, 3));
  camera.P_rect = cv::Matx34d(ros_matrix(root, path, "projection_matrix", 3, 4));
  return camera;
}

bool close(double a, double b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}

}  // namespace

void RectifiedStereo::validate() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("RectifiedStereo: ") + what);
  };
  require(width > 0 && height > 0, "width and height must be > 0");
  require(std::isfinite(fx) && fx > 0.0, "fx must be finite and > 0");
  require(std::isfinite(fy) && fy > 0.0, "fy must be finite and > 0");
  require(std::isfinite(cx) && std::isfinite(cy), "cx and cy must be finite");
  require(std::isfinite(baseline) && baseline > 0.0, "baseline must be finite and > 0 [m]");
}

RectifiedStereo rectified_stereo(const StereoCalibration& block) {
  RectifiedStereo rig;
  rig.width = block.width;
  rig.height = block.height;
  rig.fx = block.fx;
  rig.fy = block.fy;
  rig.cx = block.cx;
  rig.cy = block.cy;
  rig.baseline = block.baseline;
  rig.validate();
  return rig;
}

RawStereoCalibration load_opencv_stereo_calibration(const std::string& path,
                                                    const std::string& extrinsics_path) {
  const cv::FileStorage fs = open_storage(path);
  RawStereoCalibration calibration;
  calibration.source = extrinsics_path.empty() ? path : path + " + " + extrinsics_path;
  calibration.image_size = read_size(fs, path);
  if (calibration.image_size.width <= 0 || calibration.image_size.height <= 0) {
    fail(path, "image size must be positive");
  }
  calibration.left.K = cv::Matx33d(read_matrix(fs, path, {"K1", "M1", "cameraMatrix1"}, 3, 3));
  calibration.right.K = cv::Matx33d(read_matrix(fs, path, {"K2", "M2", "cameraMatrix2"}, 3, 3));
  calibration.left.D = read_matrix(fs, path, {"D1", "distCoeffs1"}, -1, 0, false);
  calibration.right.D = read_matrix(fs, path, {"D2", "distCoeffs2"}, -1, 0, false);
  check_distortion(calibration.left.D, path, "D1");
  check_distortion(calibration.right.D, path, "D2");

  const std::string& extrinsics_file = extrinsics_path.empty() ? path : extrinsics_path;
  std::optional<cv::FileStorage> separate;
  if (!extrinsics_path.empty()) separate.emplace(open_storage(extrinsics_path));
  const cv::FileStorage& extrinsics = separate ? *separate : fs;
  calibration.R = cv::Matx33d(read_matrix(extrinsics, extrinsics_file, {"R"}, 3, 3));
  const cv::Mat T = read_matrix(extrinsics, extrinsics_file, {"T"}, 3, 1);
  calibration.T = cv::Vec3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  return calibration;
}

RawStereoCalibration load_ros_stereo_calibration(const std::string& left_path,
                                                 const std::string& right_path) {
  RawStereoCalibration calibration;
  calibration.source = left_path + " + " + right_path;
  cv::Size right_size;
  calibration.left = read_ros_camera(left_path, calibration.image_size);
  calibration.right = read_ros_camera(right_path, right_size);
  if (right_size != calibration.image_size) {
    fail(right_path, "image size differs from " + left_path);
  }
  if (calibration.image_size.width <= 0 || calibration.image_size.height <= 0) {
    fail(left_path, "image size must be positive");
  }
  return calibration;
}

StereoRectifier::StereoRectifier(const RectifiedStereo& rectified)
    : rectified_(rectified), input_size_(rectified.size()) {
  rectified_.validate();
}

StereoRectifier::StereoRectifier(const RawStereoCalibration& calibration, double alpha)
    : input_size_(calibration.image_size), identity_(false) {
  const std::string& source =
      calibration.source.empty() ? "stereo calibration" : calibration.source;
  const cv::Size size = calibration.image_size;
  if (size.width <= 0 || size.height <= 0) fail(source, "image size must be positive");
  if (calibration.left.model != calibration.right.model) {
    fail(source, "both cameras must use the same distortion model");
  }
  const bool fisheye = calibration.left.model == DistortionModel::kEquidistant;

  cv::Matx33d R1, R2;
  cv::Matx34d P1, P2;
  if (calibration.left.R_rect_camera && calibration.left.P_rect &&
      calibration.right.R_rect_camera && calibration.right.P_rect) {
    R1 = *calibration.left.R_rect_camera;
    R2 = *calibration.right.R_rect_camera;
    P1 = *calibration.left.P_rect;
    P2 = *calibration.right.P_rect;
  } else {
    cv::Mat r1, r2, p1, p2, q;
    try {
      if (fisheye) {
        cv::fisheye::stereoRectify(calibration.left.K, calibration.left.D, calibration.right.K,
                                   calibration.right.D, size, calibration.R, calibration.T, r1, r2,
                                   p1, p2, q, cv::CALIB_ZERO_DISPARITY, size, alpha);
      } else {
        cv::stereoRectify(calibration.left.K, calibration.left.D, calibration.right.K,
                          calibration.right.D, size, calibration.R, calibration.T, r1, r2, p1, p2,
                          q, cv::CALIB_ZERO_DISPARITY, alpha, size);
      }
    } catch (const cv::Exception& e) {
      fail(source, "cv::stereoRectify failed (" + e.msg + ")");
    }
    R1 = cv::Matx33d(r1);
    R2 = cv::Matx33d(r2);
    P1 = cv::Matx34d(p1);
    P2 = cv::Matx34d(p2);
  }

  // A horizontal rectified pair: same intrinsics, the right camera displaced along x only.
  if (!close(P1(0, 0), P2(0, 0), 1e-6) || !close(P1(1, 1), P2(1, 1), 1e-6) ||
      !close(P1(0, 2), P2(0, 2), 1e-6) || !close(P1(1, 2), P2(1, 2), 1e-6)) {
    fail(source, "rectified projections of the two cameras differ (need a zero-disparity pair)");
  }
  const double fx = P1(0, 0);
  if (!(fx > 0.0)) fail(source, "rectified focal length must be > 0");
  if (std::abs(P2(1, 3) - P1(1, 3)) > 1e-6 * std::abs(P2(0, 3) - P1(0, 3))) {
    fail(source, "vertical stereo rig: only horizontal pairs are supported");
  }
  rectified_.width = size.width;
  rectified_.height = size.height;
  rectified_.fx = fx;
  rectified_.fy = P1(1, 1);
  rectified_.cx = P1(0, 2);
  rectified_.cy = P1(1, 2);
  rectified_.baseline = -(P2(0, 3) - P1(0, 3)) / fx;
  if (!(rectified_.baseline > 0.0)) {
    fail(source, "the right camera must sit at +x of the left one (T.x < 0, P_right(0,3) < 0)");
  }
  try {
    rectified_.validate();
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R_left_rect_(r, c) = R1(c, r);  // R1 maps left -> rectified
  }

  const cv::Matx33d new_K1 = P1.get_minor<3, 3>(0, 0);
  const cv::Matx33d new_K2 = P2.get_minor<3, 3>(0, 0);
  if (fisheye) {
    cv::fisheye::initUndistortRectifyMap(calibration.left.K, calibration.left.D, R1, new_K1, size,
                                         CV_16SC2, map_left_x_, map_left_y_);
    cv::fisheye::initUndistortRectifyMap(calibration.right.K, calibration.right.D, R2, new_K2, size,
                                         CV_16SC2, map_right_x_, map_right_y_);
  } else {
    cv::initUndistortRectifyMap(calibration.left.K, calibration.left.D, R1, new_K1, size, CV_16SC2,
                                map_left_x_, map_left_y_);
    cv::initUndistortRectifyMap(calibration.right.K, calibration.right.D, R2, new_K2, size,
                                CV_16SC2, map_right_x_, map_right_y_);
  }
}

void StereoRectifier::check_size(const cv::Mat& image, const std::string& name) const {
  if (image.empty()) fail(name, "empty image");
  if (image.size() != input_size_) {
    fail(name, "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                   ", the calibration expects " + std::to_string(input_size_.width) + "x" +
                   std::to_string(input_size_.height));
  }
}

cv::Mat StereoRectifier::rectify_left(const cv::Mat& image, const std::string& name) const {
  check_size(image, name);
  if (identity_) return image;
  cv::Mat out;
  cv::remap(image, out, map_left_x_, map_left_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

cv::Mat StereoRectifier::rectify_right(const cv::Mat& image, const std::string& name) const {
  check_size(image, name);
  if (identity_) return image;
  cv::Mat out;
  cv::remap(image, out, map_right_x_, map_right_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

}  // namespace undergrowth::apps
