// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/image_file.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <png.h>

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

namespace {

// "PNG, PNM or TIFF" for the formats in `formats`.
std::string format_names(unsigned formats) {
  std::vector<std::string> names;
  if ((formats & kPngImage) != 0U) names.emplace_back("PNG");
  if ((formats & kPnmImage) != 0U) names.emplace_back("PNM");
  if ((formats & kTiffImage) != 0U) names.emplace_back("TIFF");
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i) {
    text += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  return text;
}

// The first bytes as hex, for messages.
std::string hex_start(const std::vector<char>& bytes) {
  static const char* const kDigits = "0123456789abcdef";
  std::string text;
  for (std::size_t i = 0; i < bytes.size() && i < 8; ++i) {
    const auto b = static_cast<unsigned char>(bytes[i]);
    if (i > 0) text += ' ';
    text += kDigits[b >> 4U];
    text += kDigits[b & 15U];
  }
  return text;
}

// Decodes a PNG once with libpng's simplified API, which reports problems in its `message`
// instead of printing them. @throws std::runtime_error naming `file` with libpng's reason.
void check_png(const std::filesystem::path& file, const std::vector<char>& bytes) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  const auto fail = [&](const char* what) {
    const std::string reason = png.message[0] != '\0' ? png.message : what;
    png_image_free(&png);
    throw std::runtime_error(file.string() + ": cannot read PNG image (" + reason + ")");
  };
  if (png_image_begin_read_from_memory(&png, bytes.data(), bytes.size()) == 0) fail("bad header");
  // OpenCV's own limit (CV_IO_MAX_IMAGE_PIXELS); also bounds the scratch buffer below.
  constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 30;
  if (static_cast<std::uint64_t>(png.width) * png.height > kMaxPixels) {
    fail("more than 2^30 pixels");
  }
  png.format = PNG_FORMAT_GRAY;
  std::vector<unsigned char> scratch(PNG_IMAGE_SIZE(png));
  if (png_image_finish_read(&png, nullptr, scratch.data(), 0, nullptr) == 0) fail("corrupt data");
  png_image_free(&png);
}

// Sends std::cerr nowhere while alive (one at a time). For the CLI, which prints with fmt.
class CerrMuted {
 public:
  CerrMuted() : lock_(mutex()), saved_(std::cerr.rdbuf(nullptr)) {}
  ~CerrMuted() {
    std::cerr.clear();
    std::cerr.rdbuf(saved_);
  }
  CerrMuted(const CerrMuted&) = delete;
  CerrMuted& operator=(const CerrMuted&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::streambuf* saved_;
};

// What a file that is none of ImageFormats seems to be, for messages.
std::string other_format(const std::vector<char>& bytes) {
  const auto starts = [&](const char* magic, std::size_t offset = 0) {
    const std::size_t n = std::strlen(magic);
    return bytes.size() >= offset + n && std::memcmp(bytes.data() + offset, magic, n) == 0;
  };
  if (starts("\xff\xd8\xff")) return "it is JPEG, which is not supported";
  if (starts("BM")) return "it is BMP, which is not supported";
  if (starts("DICM", 128)) return "it is DICOM, which is not supported";
  return "unrecognised content, first bytes " + hex_start(bytes);
}

}  // namespace

unsigned image_format_of(const void* data, std::size_t size) noexcept {
  const auto* b = static_cast<const unsigned char*>(data);
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size >= 8 && std::memcmp(b, kPng, 8) == 0) return kPngImage;
  if (size >= 4 && ((b[0] == 'I' && b[1] == 'I' && b[2] == '*' && b[3] == 0) ||
                    (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == '*'))) {
    return kTiffImage;
  }
  if (size >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' &&
      (b[2] == ' ' || b[2] == '\t' || b[2] == '\n' || b[2] == '\r' || b[2] == '\v' ||
       b[2] == '\f')) {
    return kPnmImage;
  }
  return 0U;
}

cv::Mat read_image(const std::filesystem::path& file, int flags, unsigned allowed) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw std::runtime_error(file.string() + ": cannot open: no such file");
  }
  // One read: the bytes checked are the bytes decoded (the file cannot change in between).
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open for reading");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw std::runtime_error(file.string() + ": read error");
  if (bytes.empty()) throw std::runtime_error(file.string() + ": cannot read image (empty file)");
  const unsigned format = image_format_of(bytes.data(), bytes.size());
  if ((format & allowed) == 0U) {
    throw std::runtime_error(file.string() + ": not a " + format_names(allowed) + " image" +
                             (format != 0U ? " (it is " + format_names(format) + ")"
                                           : " (" + other_format(bytes) + ")"));
  }
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error(file.string() + ": cannot read image (larger than 2 GiB)");
  }
  // libpng prints its errors itself: find them first with its silent simplified API.
  if (format == kPngImage) check_png(file, bytes);
  cv::Mat image;
  try {
    const CerrMuted quiet;  // OpenCV 4.6 prints decoder exceptions to std::cerr, then rethrows
    image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()), flags);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(file.string() + ": cannot read image (" + e.err + ")");
  }
  if (image.empty()) {
    throw std::runtime_error(file.string() + ": cannot read " + format_names(format) +
                             " image (corrupt or unsupported variant)");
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
