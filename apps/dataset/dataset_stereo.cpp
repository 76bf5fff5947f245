// SPDX-License-Identifier: BSD-3-Clause
// DatasetWriter::add_stereo_frame: the one dataset member that needs OpenCV.

#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

#include "dataset/dataset.hpp"
#include "dataset/image_file.hpp"

namespace undergrowth::apps {

void DatasetWriter::add_stereo_frame(const TimedPose& pose,
                                     const cv::Mat& left,
                                     const cv::Mat& right) {
  check_can_add("stereo");
  if (left.empty() || right.empty()) {
    throw std::invalid_argument(root_.string() + ": add_stereo_frame: empty image");
  }
  if (left.size() != right.size()) {
    throw std::invalid_argument(root_.string() + ": add_stereo_frame: left and right sizes differ");
  }
  const StereoCalibration& calibration = *description_.sensor.stereo;  // validated in the ctor
  if (left.cols != calibration.width || left.rows != calibration.height) {
    throw std::invalid_argument(root_.string() + ": add_stereo_frame: images are " +
                                std::to_string(left.cols) + " x " + std::to_string(left.rows) +
                                " but the calibration says " + std::to_string(calibration.width) +
                                " x " + std::to_string(calibration.height));
  }
  const std::string name = next_frame_stem() + ".png";
  write_png_atomically(root_ / "left" / name, left);
  write_png_atomically(root_ / "right" / name, right);
  poses_.push_back(pose);
}

}  // namespace undergrowth::apps
