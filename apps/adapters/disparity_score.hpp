// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A stereo matcher's disparity against the true disparity of rendered pairs
/// (`undergrowth simulate --images` writes it to disparity_true/).

#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

#include "adapters/stereo_points.hpp"

namespace undergrowth::apps {

/// Accumulates the disparity error over pairs. Scored pixels: the truth lies inside the search
/// [min_d, min_d + num) and the range window of the points, and the column is far enough right
/// for the whole search (u >= min_d + num, of the image SGBM sees at downscale 1).
class DisparityScore {
 public:
  /// Matches one pair with `matcher` and scores it against `truth` (CV_32FC1 [px], the size of
  /// the rectified images).
  /// @throws std::runtime_error when `truth` is not CV_32FC1 of the matcher's rectified size.
  void add(const StereoMatcher& matcher,
           const cv::Mat& truth,
           const cv::Mat& left,
           const cv::Mat& right);

  [[nodiscard]] std::size_t pairs() const noexcept { return pairs_; }
  [[nodiscard]] std::size_t considered() const noexcept { return considered_; }
  /// Fraction of the scored pixels with a disparity; NaN before any scored pixel.
  [[nodiscard]] double density() const;
  /// Fraction of the matched pixels off by more than 3 px; NaN before any match.
  [[nodiscard]] double bad3_rate() const;
  /// Median absolute error of the matched pixels [px]; NaN before any match.
  [[nodiscard]] double median_abs_error() const;

 private:
  std::size_t pairs_ = 0;
  std::size_t considered_ = 0;
  std::size_t bad3_ = 0;
  std::vector<double> abs_error_;
};

}  // namespace undergrowth::apps
