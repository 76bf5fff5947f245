// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/stereo_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "dataset/image_file.hpp"

namespace undergrowth::apps {
namespace {

StereoRectifier rectifier_of(const Dataset& dataset) {
  if (!dataset.is_stereo() || !dataset.description().sensor.stereo) {
    throw std::invalid_argument(dataset.root().string() +
                                ": StereoFrontEnd needs a dataset of sensor type stereo");
  }
  return StereoRectifier(rectified_stereo(*dataset.description().sensor.stereo));
}

cv::Mat read_grey_image(const std::filesystem::path& path) {
  // Grey: SGBM and KLT work on intensity; OpenCV also maps 16-bit files to 8 bits here. PNG, PNM
  // or TIFF only, checked by content (dataset/image_file.hpp); errors name the file.
  return read_image(path, cv::IMREAD_GRAYSCALE, kAnyImage);
}

}  // namespace

void BelowGroundFilter::validate() const {
  if (!(std::isfinite(margin) && margin >= 0.0)) {
    throw std::invalid_argument("BelowGroundFilter: margin must be >= 0 [m]");
  }
  if (!(max_grade_deg > 0.0 && max_grade_deg < 90.0)) {
    throw std::invalid_argument("BelowGroundFilter: max_grade_deg must be in (0, 90)");
  }
}

StereoParams stereo_params_for(const RectifiedStereo& rig, double min_depth, double max_depth) {
  rig.validate();
  if (!(min_depth > 0.0 && max_depth > min_depth) || !std::isfinite(max_depth)) {
    throw std::invalid_argument("stereo_params_for: need 0 < min_depth < max_depth [m]");
  }
  const double fb = rig.fx * rig.baseline;
  StereoParams params;
  const int min_d = std::max(0, static_cast<int>(std::floor(fb / max_depth)));
  const int max_d = static_cast<int>(std::ceil(fb / min_depth));
  int num = ((max_d - min_d + 15) / 16) * 16;
  const int widest = ((rig.width - min_d - 1) / 16) * 16;  // leave some columns matchable
  num = std::clamp(num, 16, std::max(16, widest));
  params.sgbm.min_disparity = min_d;
  params.sgbm.num_disparities = num;
  return params;
}

StereoFrontEnd::StereoFrontEnd(const Dataset& dataset,
                               const StereoParams& params,
                               const VoParams& vo_params,
                               bool use_vo,
                               const Eigen::Isometry3d& T_world_base0,
                               const BelowGroundFilter& below_ground)
    : dataset_(dataset),
      matcher_(rectifier_of(dataset), params),
      T_base_sensor_(dataset.description().sensor.T_base_sensor),
      T_world_base0_(dataset.poses().empty() ? T_world_base0
                                             : dataset.poses().front().T_world_base),
      below_ground_(below_ground) {
  below_ground_.validate();
  if (!use_vo && dataset.poses().size() != dataset.num_frames()) {
    throw std::invalid_argument(dataset.root().string() +
                                ": no poses.txt; run with visual odometry");
  }
  if (use_vo) {
    vo_.emplace(matcher_.rectifier().rectified(), vo_params, matcher_.rectifier().R_left_rect());
  }
}

StereoFrame StereoFrontEnd::process(std::size_t k) {
  if (k >= dataset_.num_frames()) {
    throw std::out_of_range("StereoFrontEnd::process: frame " + std::to_string(k) + " of " +
                            std::to_string(dataset_.num_frames()));
  }
  if (vo_ && last_vo_frame_ && k <= *last_vo_frame_) {
    throw std::logic_error("StereoFrontEnd::process: visual odometry needs frames in order (" +
                           std::to_string(k) + " after " + std::to_string(*last_vo_frame_) + ")");
  }
  const std::filesystem::path left_path = dataset_.left_path(k);
  const std::filesystem::path right_path = dataset_.right_path(k);
  const cv::Mat left = read_grey_image(left_path);
  const cv::Mat right = read_grey_image(right_path);
  // Size errors name the left file when both are wrong, else the one that is.
  const cv::Size expected = matcher_.rectifier().input_size();
  const std::string name = left.size() != expected    ? left_path.string()
                           : right.size() != expected ? right_path.string()
                                                      : left_path.string();
  StereoFrame frame;
  frame.stereo = matcher_.compute(left, right, name);
  if (below_ground_.enabled) {
    // z_base = row 2 of T_base_sensor applied to the sensor-frame point.
    const Eigen::Matrix<double, 3, 4> T = T_base_sensor_.matrix().topRows<3>();
    const double grade = std::tan(below_ground_.max_grade_deg * 3.14159265358979323846 / 180.0);
    const double margin = below_ground_.margin;
    std::vector<Eigen::Vector3f>& points = frame.stereo.points;
    const auto below = [&](const Eigen::Vector3f& p) {
      const double x = static_cast<double>(p.x()), y = static_cast<double>(p.y()),
                   z = static_cast<double>(p.z());
      const double bx = T(0, 0) * x + T(0, 1) * y + T(0, 2) * z + T(0, 3);
      const double by = T(1, 0) * x + T(1, 1) * y + T(1, 2) * z + T(1, 3);
      const double bz = T(2, 0) * x + T(2, 1) * y + T(2, 2) * z + T(2, 3);
      return bz < -(margin + grade * std::sqrt(bx * bx + by * by));
    };
    const std::size_t before = points.size();
    points.erase(std::remove_if(points.begin(), points.end(), below), points.end());
    frame.points_below_ground = before - points.size();
  }
  if (vo_) {
    frame.vo = vo_->process(frame.stereo.left_rectified, frame.stereo.disparity);
    last_vo_frame_ = k;
    const Eigen::Isometry3d T_sensor_base = T_base_sensor_.inverse();
    frame.T_world_base = T_world_base0_ * T_base_sensor_ * frame.vo->T_cam0_cam * T_sensor_base;
  } else {
    frame.T_world_base = dataset_.poses()[k].T_world_base;
  }
  return frame;
}

}  // namespace undergrowth::apps
