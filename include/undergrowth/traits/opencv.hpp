// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// OPTIONAL point-source adaptor for OpenCV images of 3-D points (CV_32FC3 or CV_64FC3), such as
/// cv::reprojectImageTo3D output. Including this header makes the caller depend on OpenCV: find
/// and link it yourself; undergrowth::undergrowth does not.
///
/// Invalid pixels are skipped: a pixel with a non-finite coordinate, or with z at or beyond
/// `max_depth` (reprojectImageTo3D marks missing disparity with z = 10000 when
/// handleMissingValues is set). The valid pixels are indexed once, at construction.

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "undergrowth/traits/point_source.hpp"

namespace undergrowth {

/// A view over the valid pixels of a 3-channel float image of points. Holds a reference-counted
/// header of the image (no pixel copy), so the image data stays alive as long as the view.
class OpenCvPointImage {
 public:
  /// @throws std::invalid_argument unless the image is CV_32FC3 or CV_64FC3.
  explicit OpenCvPointImage(const cv::Mat& image, double max_depth = 9999.0) : image_(image) {
    if (image.type() != CV_32FC3 && image.type() != CV_64FC3) {
      throw std::invalid_argument("OpenCvPointImage: expected a CV_32FC3 or CV_64FC3 image");
    }
    for (int r = 0; r < image_.rows; ++r) {
      for (int c = 0; c < image_.cols; ++c) {
        const Eigen::Vector3d p = at(r, c);
        if (p.allFinite() && p.z() < max_depth) valid_.push_back(r * image_.cols + c);
      }
    }
  }

  [[nodiscard]] std::size_t size() const noexcept { return valid_.size(); }
  [[nodiscard]] Eigen::Vector3d point(std::size_t i) const {
    const int linear = valid_[i];
    return at(linear / image_.cols, linear % image_.cols);
  }

 private:
  [[nodiscard]] Eigen::Vector3d at(int r, int c) const {
    if (image_.type() == CV_32FC3) {
      const cv::Vec3f& v = image_.at<cv::Vec3f>(r, c);
      return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
    }
    const cv::Vec3d& v = image_.at<cv::Vec3d>(r, c);
    return {v[0], v[1], v[2]};
  }

  cv::Mat image_;
  std::vector<int> valid_;
};

namespace traits {
template <>
struct PointSource<OpenCvPointImage> {
  static std::size_t size(const OpenCvPointImage& image) { return image.size(); }
  static Eigen::Vector3d point(const OpenCvPointImage& image, std::size_t i) {
    return image.point(i);
  }
};
}  // namespace traits

}  // namespace undergrowth
