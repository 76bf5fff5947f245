// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/stereo_points.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace undergrowth::apps {
namespace {

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

int sgbm_mode(SgbmParams::Mode mode) {
  switch (mode) {
    case SgbmParams::Mode::kSgbm:
      return cv::StereoSGBM::MODE_SGBM;
    case SgbmParams::Mode::kHh:
      return cv::StereoSGBM::MODE_HH;
    case SgbmParams::Mode::kSgbm3Way:
      return cv::StereoSGBM::MODE_SGBM_3WAY;
    case SgbmParams::Mode::kHh4:
      return cv::StereoSGBM::MODE_HH4;
  }
  return cv::StereoSGBM::MODE_SGBM_3WAY;
}

// SGBM limits at the matching resolution: the far limit rounds down, the near limit up, so the
// search still covers [min_disparity, min_disparity + num_disparities) of full resolution.
std::pair<int, int> scaled_search(const SgbmParams& sgbm, int downscale) {
  const int min_d = sgbm.min_disparity >= 0 ? sgbm.min_disparity / downscale
                                            : -((-sgbm.min_disparity + downscale - 1) / downscale);
  const int max_d = sgbm.min_disparity + sgbm.num_disparities;
  const int max_scaled = (max_d + downscale - 1) / downscale;
  const int num = ((max_scaled - min_d + 15) / 16) * 16;
  return {min_d, std::max(16, num)};
}

std::string type_name(int type) {
  return "depth " + std::to_string(CV_MAT_DEPTH(type)) + " with " +
         std::to_string(CV_MAT_CN(type)) + " channel(s)";
}

}  // namespace

void SgbmParams::validate() const {
  require(num_disparities > 0 && num_disparities % 16 == 0,
          "SgbmParams: num_disparities must be a positive multiple of 16");
  require(block_size >= 1 && block_size <= 11 && block_size % 2 == 1,
          "SgbmParams: block_size must be odd and in [1, 11]");
  require(p1 >= 0 && p2 >= 0, "SgbmParams: p1 and p2 must be >= 0 (0 = default)");
  require(p1 == 0 || p2 == 0 || p2 > p1, "SgbmParams: p2 must be > p1");
  require(pre_filter_cap >= 1 && pre_filter_cap <= 63, "SgbmParams: pre_filter_cap in [1, 63]");
  require(uniqueness_ratio >= 0 && uniqueness_ratio <= 100,
          "SgbmParams: uniqueness_ratio in [0, 100] [%]");
  require(speckle_window_size >= 0, "SgbmParams: speckle_window_size must be >= 0");
  require(speckle_window_size == 0 || speckle_range > 0,
          "SgbmParams: speckle_range must be > 0 when speckle filtering");
}

void StereoParams::validate() const {
  sgbm.validate();
  require(downscale == 1 || downscale == 2 || downscale == 4, "StereoParams: downscale 1, 2 or 4");
  require(std::isfinite(min_range) && min_range >= 0.0, "StereoParams: min_range must be >= 0");
  require(std::isfinite(max_range) && max_range > min_range,
          "StereoParams: max_range must be finite and > min_range");
  require(border >= 0, "StereoParams: border must be >= 0");
  require(stride >= 1, "StereoParams: stride must be >= 1");
  require(std::isfinite(min_texture) && min_texture >= 0.0,
          "StereoParams: min_texture must be >= 0");
}

cv::Mat to_gray8(const cv::Mat& image, const std::string& name) {
  if (image.empty()) throw std::runtime_error(name + ": empty image");
  cv::Mat gray;
  switch (image.type()) {
    case CV_8UC1:
      return image;
    case CV_8UC3:
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      return gray;
    case CV_8UC4:
      cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
      return gray;
    default:
      throw std::runtime_error(name + ": unsupported image type (" + type_name(image.type()) +
                               "); expected 8-bit gray, BGR or BGRA");
  }
}

StereoMatcher::StereoMatcher(StereoRectifier rectifier, const StereoParams& params)
    : rectifier_(std::move(rectifier)), params_(params) {
  params_.validate();
  const SgbmParams& s = params_.sgbm;
  const auto [min_d, num_d] = scaled_search(s, params_.downscale);
  const int area = s.block_size * s.block_size;
  const int p1 = s.p1 > 0 ? s.p1 : 8 * area;
  const int p2 = s.p2 > 0 ? s.p2 : std::max(32 * area, p1 + 1);
  sgbm_ = cv::StereoSGBM::create(min_d, num_d, s.block_size, p1, p2, s.disp12_max_diff,
                                 s.pre_filter_cap, s.uniqueness_ratio, s.speckle_window_size,
                                 s.speckle_range, sgbm_mode(s.mode));
}

cv::Mat StereoMatcher::disparity(const cv::Mat& left_rectified,
                                 const cv::Mat& right_rectified,
                                 const std::string& name) const {
  const cv::Mat left = to_gray8(left_rectified, name + " (left)");
  const cv::Mat right = to_gray8(right_rectified, name + " (right)");
  if (left.size() != right.size()) {
    throw std::runtime_error(name + ": left image is " + std::to_string(left.cols) + "x" +
                             std::to_string(left.rows) + ", right is " +
                             std::to_string(right.cols) + "x" + std::to_string(right.rows));
  }
  const int k = params_.downscale;
  cv::Mat left_small = left, right_small = right;
  if (k > 1) {
    const cv::Size small((left.cols + k - 1) / k, (left.rows + k - 1) / k);
    cv::resize(left, left_small, small, 0.0, 0.0, cv::INTER_AREA);
    cv::resize(right, right_small, small, 0.0, 0.0, cv::INTER_AREA);
  }
  cv::Mat raw;  // CV_16S, disparity * 16; (min_disparity - 1) * 16 where invalid
  sgbm_->compute(left_small, right_small, raw);

  // Local grey-level variance over the SGBM block, for the texture filter.
  cv::Mat variance;
  const double min_variance = params_.min_texture * params_.min_texture;
  if (min_variance > 0.0) {
    const cv::Size block(params_.sgbm.block_size, params_.sgbm.block_size);
    cv::Mat grey, mean, mean_sq;
    left_small.convertTo(grey, CV_32F);
    cv::boxFilter(grey, mean, CV_32F, block);
    cv::boxFilter(grey.mul(grey), mean_sq, CV_32F, block);
    variance = mean_sq - mean.mul(mean);
  }

  const int min_d = sgbm_->getMinDisparity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat small_disparity(raw.size(), CV_32FC1);
  for (int r = 0; r < raw.rows; ++r) {
    const auto* in = raw.ptr<short>(r);
    const float* var = variance.empty() ? nullptr : variance.ptr<float>(r);
    auto* out = small_disparity.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      const float d = static_cast<float>(in[c]) / 16.0f;
      const bool blank = var != nullptr && static_cast<double>(var[c]) < min_variance;
      out[c] = (in[c] < min_d * 16 || d <= 0.0f || blank) ? nan : d * static_cast<float>(k);
    }
  }
  if (k == 1) return small_disparity;
  cv::Mat full;
  cv::resize(small_disparity, full, left.size(), 0.0, 0.0, cv::INTER_NEAREST);
  return full;
}

StereoPoints StereoMatcher::reproject(cv::Mat disparity) const {
  const RectifiedStereo& m = rectifier_.rectified();
  if (disparity.type() != CV_32FC1 || disparity.size() != m.size()) {
    throw std::invalid_argument(
        "StereoMatcher::reproject: need a CV_32FC1 disparity of the "
        "rectified size");
  }
  StereoPoints result;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Eigen::Matrix3d& R = rectifier_.R_left_rect();
  const bool rotate = !R.isIdentity(0.0);
  const double R00 = R(0, 0), R01 = R(0, 1), R02 = R(0, 2);
  const double R10 = R(1, 0), R11 = R(1, 1), R12 = R(1, 2);
  const double R20 = R(2, 0), R21 = R(2, 1), R22 = R(2, 2);
  const double fb = m.fx * m.baseline;
  const double min2 = params_.min_range * params_.min_range;
  const double max2 = params_.max_range * params_.max_range;
  const int b = params_.border;
  const int stride = params_.stride;
  // Left-border filter (StereoParams::drop_unchecked_left), at full resolution: x - d >= k * num
  // with num SGBM's search width at the matching resolution 1/k.
  const bool check_left = params_.drop_unchecked_left && params_.sgbm.disp12_max_diff >= 0;
  const double full_search =
      static_cast<double>(params_.downscale) * static_cast<double>(sgbm_->getNumDisparities());
  result.points.reserve(static_cast<std::size_t>(disparity.total() / (stride * stride) / 2));
  for (int r = 0; r < disparity.rows; ++r) {
    auto* row = disparity.ptr<float>(r);
    const bool keep_row = r >= b && r < disparity.rows - b;
    for (int c = 0; c < disparity.cols; ++c) {
      const float d = row[c];
      if (!(d > 0.0f)) continue;  // also NaN
      if (!keep_row || c < b || c >= disparity.cols - b) {
        row[c] = nan;
        continue;
      }
      ++result.pixels_matched;
      // Rectified pinhole: z = fx B / d, x = (u - cx) z / fx, y = (v - cy) z / fy.
      // Plain scalars: this loop runs per pixel and must stay fast in unoptimised builds.
      const double z = fb / static_cast<double>(d);
      const double x = (c - m.cx) * z / m.fx, y = (r - m.cy) * z / m.fy;
      const double range2 = x * x + y * y + z * z;
      if (range2 < min2 || range2 > max2) {
        row[c] = nan;
        ++result.pixels_out_of_range;
        continue;
      }
      if (check_left && c - static_cast<double>(d) < full_search) {
        ++result.pixels_unchecked;  // kept in `disparity` for the visual odometry
        continue;
      }
      if (r % stride != 0 || c % stride != 0) continue;
      if (rotate) {
        result.points.emplace_back(static_cast<float>(R00 * x + R01 * y + R02 * z),
                                   static_cast<float>(R10 * x + R11 * y + R12 * z),
                                   static_cast<float>(R20 * x + R21 * y + R22 * z));
      } else {
        result.points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                   static_cast<float>(z));
      }
    }
  }
  result.disparity = std::move(disparity);
  return result;
}

StereoPoints StereoMatcher::compute(const cv::Mat& left,
                                    const cv::Mat& right,
                                    const std::string& name) const {
  // Type errors first: they say more than a size mismatch of a wrongly loaded image.
  const cv::Mat left_gray = to_gray8(left, name + " (left)");
  const cv::Mat right_gray = to_gray8(right, name + " (right)");
  const cv::Mat left_rect = rectifier_.rectify_left(left_gray, name + " (left)");
  const cv::Mat right_rect = rectifier_.rectify_right(right_gray, name + " (right)");
  StereoPoints result = reproject(disparity(left_rect, right_rect, name));
  result.left_rectified = left_rect;
  return result;
}

StereoPoints compute_points(const cv::Mat& left,
                            const cv::Mat& right,
                            const StereoRectifier& rectifier,
                            const StereoParams& params,
                            const std::string& name) {
  return StereoMatcher(rectifier, params).compute(left, right, name);
}

}  // namespace undergrowth::apps
