// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/disparity_score.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "undergrowth/metrics.hpp"

namespace undergrowth::apps {

void DisparityScore::add(const StereoMatcher& matcher,
                         const cv::Mat& truth,
                         const cv::Mat& left,
                         const cv::Mat& right) {
  const StereoParams& p = matcher.params();
  const RectifiedStereo& rig = matcher.rectifier().rectified();
  if (truth.type() != CV_32FC1 || truth.cols != rig.width || truth.rows != rig.height) {
    throw std::runtime_error(
        "DisparityScore: the true disparity must be a float image of " + std::to_string(rig.width) +
        "x" + std::to_string(rig.height) + " px, got " + std::to_string(truth.cols) + "x" +
        std::to_string(truth.rows) + " of type " + std::to_string(truth.type()));
  }
  const StereoPoints out = matcher.compute(left, right);
  const double fb = rig.fx * rig.baseline;
  const double d_lo = std::max<double>(p.sgbm.min_disparity, fb / p.max_range);
  const double d_hi =
      std::min<double>(p.sgbm.min_disparity + p.sgbm.num_disparities - 1, fb / p.min_range);
  for (int v = 0; v < truth.rows; ++v) {
    for (int u = p.sgbm.min_disparity + p.sgbm.num_disparities; u < truth.cols; ++u) {
      const double t = static_cast<double>(truth.at<float>(v, u));
      if (!(t >= d_lo && t <= d_hi)) continue;
      ++considered_;
      const double d = static_cast<double>(out.disparity.at<float>(v, u));
      if (!std::isfinite(d)) continue;
      abs_error_.push_back(std::abs(d - t));
      bad3_ += abs_error_.back() > 3.0 ? 1 : 0;
    }
  }
  ++pairs_;
}

double DisparityScore::density() const {
  if (considered_ == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(abs_error_.size()) / static_cast<double>(considered_);
}

double DisparityScore::bad3_rate() const {
  if (abs_error_.empty()) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(bad3_) / static_cast<double>(abs_error_.size());
}

double DisparityScore::median_abs_error() const {
  if (abs_error_.empty()) return std::numeric_limits<double>::quiet_NaN();
  return median(abs_error_);
}

}  // namespace undergrowth::apps
