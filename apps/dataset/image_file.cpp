// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/image_file.hpp"

#include <stdexcept>
#include <system_error>
#include <vector>

#include "dataset/atomic_file.hpp"

namespace undergrowth::apps {

void write_image_atomically(const std::filesystem::path& file,
                            const cv::Mat& image,
                            const std::string& extension) {
  if (image.empty()) throw std::invalid_argument(file.string() + ": cannot write an empty image");
  std::vector<uchar> encoded;
  try {
    if (!cv::imencode(extension, image, encoded)) {
      throw std::runtime_error(file.string() + ": OpenCV cannot encode a " +
                               describe_mat_type(image.type()) + " image as " + extension);
    }
  } catch (const cv::Exception& e) {
    throw std::runtime_error(file.string() + ": OpenCV cannot encode a " +
                             describe_mat_type(image.type()) + " image as " + extension + " (" +
                             e.err + ")");
  }
  write_bytes_atomically(file, encoded.data(), encoded.size());
}

void write_png_atomically(const std::filesystem::path& file, const cv::Mat& image) {
  write_image_atomically(file, image, ".png");
}

cv::Mat read_image(const std::filesystem::path& file, int flags) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw std::runtime_error(file.string() + ": cannot open: no such file");
  }
  cv::Mat image;
  try {
    image = cv::imread(file.string(), flags);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(file.string() + ": cannot read image (" + e.err + ")");
  }
  if (image.empty()) {
    throw std::runtime_error(file.string() + ": cannot read image (corrupt or unsupported format)");
  }
  return image;
}

std::string describe_mat_type(int type) {
  const int depth = CV_MAT_DEPTH(type);
  const int channels = CV_MAT_CN(type);
  const char* depth_name = "unknown-depth";
  switch (depth) {
    case CV_8U:
      depth_name = "8-bit unsigned";
      break;
    case CV_8S:
      depth_name = "8-bit signed";
      break;
    case CV_16U:
      depth_name = "16-bit unsigned";
      break;
    case CV_16S:
      depth_name = "16-bit signed";
      break;
    case CV_32S:
      depth_name = "32-bit signed";
      break;
    case CV_32F:
      depth_name = "32-bit float";
      break;
    case CV_64F:
      depth_name = "64-bit float";
      break;
    case CV_16F:
      depth_name = "16-bit float";
      break;
    default:
      break;
  }
  return std::to_string(channels) + "-channel " + depth_name;
}

}  // namespace undergrowth::apps
