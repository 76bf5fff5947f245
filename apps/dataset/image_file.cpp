// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/image_file.hpp"

#include <algorithm>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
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

// libpng prints its errors and warnings to stderr unless given handlers: these keep the first
// error's text instead, and read from memory. Plain data only (libpng longjmps across it).
struct PngCheck {
  const unsigned char* data = nullptr;
  std::size_t size = 0;
  std::size_t position = 0;
  png_bytep row = nullptr;
  char message[256] = {};
};

void png_check_read(png_structp png, png_bytep out, std::size_t n) {
  auto* check = static_cast<PngCheck*>(png_get_io_ptr(png));
  if (n > check->size - check->position) png_error(png, "the file ends inside the image data");
  std::memcpy(out, check->data + check->position, n);
  check->position += n;
}

[[noreturn]] void png_check_error(png_structp png, png_const_charp message) {
  auto* check = static_cast<PngCheck*>(png_get_error_ptr(png));
  std::snprintf(check->message, sizeof(check->message), "%s", message);
  png_longjmp(png, 1);
}

void png_check_warning(png_structp /*png*/, png_const_charp /*message*/) {}

// Decodes every row of a PNG once, one row buffer (no transformations), through the handlers
// above. Returns "" when libpng reads it without error, else libpng's reason.
std::string png_problem(const std::vector<char>& bytes) {
  // On the heap: what the handlers change after setjmp() must not be an automatic variable.
  const auto check = std::make_unique<PngCheck>();
  check->data = reinterpret_cast<const unsigned char*>(bytes.data());
  check->size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, check.get(), png_check_error,
                                           png_check_warning);
  if (png == nullptr) return "out of memory";
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return "out of memory";
  }
  if (setjmp(png_jmpbuf(png)) != 0) {
    png_free(png, check->row);
    png_destroy_read_struct(&png, &info, nullptr);
    return check->message[0] != '\0' ? check->message : "unknown libpng error";
  }
  png_set_read_fn(png, check.get(), png_check_read);
  png_read_info(png, info);
  // OpenCV's own limit (CV_IO_MAX_IMAGE_PIXELS).
  constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 30;
  if (static_cast<std::uint64_t>(png_get_image_width(png, info)) * png_get_image_height(png, info) >
      kMaxPixels) {
    png_error(png, "more than 2^30 pixels");
  }
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  check->row = static_cast<png_bytep>(png_malloc(png, png_get_rowbytes(png, info)));
  const png_uint_32 rows = png_get_image_height(png, info);
  for (int pass = 0; pass < passes; ++pass) {
    for (png_uint_32 r = 0; r < rows; ++r) png_read_row(png, check->row, nullptr);
  }
  png_read_end(png, nullptr);
  png_free(png, check->row);
  png_destroy_read_struct(&png, &info, nullptr);
  return {};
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

// ---- declared sizes, checked before a decoder allocates them -------------------------------

// Decoders allocate the whole image from its header before reading the pixels: a 150-byte TIFF
// claiming 11009 x 65535 float pixels made OpenCV allocate 2.9 GB. Headers are checked first.
constexpr std::uint64_t kMaxImageBytes = std::uint64_t{1} << 30;  // decoded, all channels

// The unsigned integer of `n` bytes at `offset` (little- or big-endian); false past the end.
bool read_uint(const std::vector<char>& b, std::size_t offset, int n, bool big, std::uint64_t& v) {
  if (offset > b.size() || b.size() - offset < static_cast<std::size_t>(n)) return false;
  v = 0;
  for (int i = 0; i < n; ++i) {
    const auto byte = static_cast<std::uint64_t>(
        static_cast<unsigned char>(b[offset + static_cast<std::size_t>(big ? i : n - 1 - i)]));
    v = (v << 8U) | byte;
  }
  return true;
}

// TIFF: the first image's width x height x samples x bytes per sample, from its IFD (tags 256,
// 257, 277, 258); "" when the header cannot be read that far (the decoder then reports it).
// Entries are read in file order without sorting, and a repeated tag counts at its largest.
std::string tiff_size_problem(const std::vector<char>& b) {
  const bool big = b[0] == 'M';
  std::uint64_t ifd = 0;
  std::uint64_t count = 0;
  if (!read_uint(b, 4, 4, big, ifd) ||
      !read_uint(b, static_cast<std::size_t>(ifd), 2, big, count)) {
    return {};
  }
  std::uint64_t width = 0;
  std::uint64_t height = 0;
  std::uint64_t samples = 1;
  std::uint64_t bits = 1;
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::size_t at = static_cast<std::size_t>(ifd) + 2 + 12 * static_cast<std::size_t>(i);
    std::uint64_t tag = 0;
    std::uint64_t type = 0;
    std::uint64_t n = 0;
    if (!read_uint(b, at, 2, big, tag) || !read_uint(b, at + 2, 2, big, type) ||
        !read_uint(b, at + 4, 4, big, n)) {
      break;
    }
    if (n == 0 || (type != 3 && type != 4)) continue;  // SHORT or LONG values only
    const int width_of = type == 3 ? 2 : 4;
    std::uint64_t value = 0;
    std::size_t value_at = at + 8;  // the first value: inline when the values fit in 4 bytes
    if (n * static_cast<std::uint64_t>(width_of) > 4) {
      std::uint64_t offset = 0;
      if (!read_uint(b, at + 8, 4, big, offset)) continue;
      value_at = static_cast<std::size_t>(offset);
    }
    if (!read_uint(b, value_at, width_of, big, value)) continue;
    // A tag given twice: the larger value (decoders differ in which one they take).
    if (tag == 256) width = std::max(width, value);
    if (tag == 257) height = std::max(height, value);
    if (tag == 277) samples = std::max(samples, value);
    if (tag == 258) bits = std::max(bits, value);
  }
  const std::uint64_t bytes_per_sample = std::max<std::uint64_t>((bits + 7) / 8, 1);
  // Each factor is below 2^32: the products cannot overflow before the comparisons.
  const std::uint64_t pixels = width * height;
  if (pixels == 0) return {};
  // OpenCV decodes a photometric interpretation it does not read natively through libtiff's
  // RGBA path, 4 bytes a pixel whatever the samples (a 1-bit 11009 x 65535 header made it
  // allocate 2.2 GB): a pixel counts at least 4 bytes.
  const std::uint64_t bytes_per_pixel = std::max<std::uint64_t>(samples * bytes_per_sample, 4);
  if (pixels > kMaxImageBytes || samples * bytes_per_sample > 64 ||
      pixels * bytes_per_pixel > kMaxImageBytes) {
    return "its header declares " + std::to_string(width) + " x " + std::to_string(height) +
           " pixels of " + std::to_string(samples) + " x " + std::to_string(bits) +
           " bits, more than the " + std::to_string(kMaxImageBytes >> 20U) +
           " MiB an image may decode to";
  }
  return {};
}

// PNM: width x height x channels from the text header; every sample needs at least one byte of
// the file (P4: one bit), so a header promising more than the file holds is rejected.
std::string pnm_size_problem(const std::vector<char>& b) {
  const char kind = b[1];
  std::size_t i = 2;
  std::uint64_t values[3] = {0, 0, 1};
  const int wanted = (kind == '1' || kind == '4') ? 2 : 3;
  for (int k = 0; k < wanted; ++k) {
    // Up to the next digit: '#' comments, whitespace, and any other byte (OpenCV's reader takes
    // the byte after a number as its end, whatever it is): the largest reading is checked.
    while (i < b.size() && (b[i] < '0' || b[i] > '9')) {
      if (b[i] == '#') {
        while (i < b.size() && b[i] != '\n' && b[i] != '\r') ++i;
      } else {
        ++i;
      }
    }
    std::uint64_t v = 0;
    std::size_t digits = 0;
    for (; i < b.size() && b[i] >= '0' && b[i] <= '9'; ++i, ++digits) {
      if (digits == 9) return "its header holds a number of 10 or more digits";
      v = 10 * v + static_cast<std::uint64_t>(b[i] - '0');  // < 1e9: products stay below 2^63
    }
    if (digits == 0) {
      // No width or height: not a header the decoder reads either. No maxval (cut off, or inside
      // a comment): OpenCV still decodes the pixels, so check with one byte per sample.
      if (k < 2) return {};
      break;
    }
    values[k] = v;
    // OpenCV's reader consumes the byte that ends a number, whatever it is: a '#' there starts
    // no comment.
    if (i < b.size()) ++i;
  }
  const std::uint64_t width = values[0];
  const std::uint64_t height = values[1];
  const std::uint64_t channels = (kind == '3' || kind == '6') ? 3 : 1;
  const std::uint64_t sample_bytes = values[2] > 255 ? 2 : 1;
  std::uint64_t needed = 0;
  if (kind == '4') {
    needed = (width + 7) / 8 * height;
  } else if (kind == '5' || kind == '6') {
    needed = width * height * channels * sample_bytes;
  } else {
    needed = width * height * channels;  // ASCII: at least one character per sample
  }
  if (needed > b.size()) {
    return "its header declares " + std::to_string(width) + " x " + std::to_string(height) +
           " pixels, which need at least " + std::to_string(needed) + " bytes; the file has " +
           std::to_string(b.size());
  }
  return {};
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
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec) throw std::runtime_error(file.string() + ": cannot open: " + ec.message());
  if (size > static_cast<std::uintmax_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error(file.string() + ": cannot read image (larger than 2 GiB)");
  }
  std::vector<char> bytes(static_cast<std::size_t>(size));
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<std::size_t>(in.gcount()));  // the file may have shrunk
  if (in.bad()) throw std::runtime_error(file.string() + ": read error");
  if (bytes.empty()) throw std::runtime_error(file.string() + ": cannot read image (empty file)");
  const unsigned format = image_format_of(bytes.data(), bytes.size());
  if ((format & allowed) == 0U) {
    throw std::runtime_error(file.string() + ": not a " + format_names(allowed) + " image" +
                             (format != 0U ? " (it is " + format_names(format) + ")"
                                           : " (" + other_format(bytes) + ")"));
  }
  // libpng would print its errors itself while OpenCV decodes: find them first, silently.
  if (format == kPngImage) {
    const std::string problem = png_problem(bytes);
    if (!problem.empty()) {
      throw std::runtime_error(file.string() + ": cannot read PNG image (" + problem + ")");
    }
  }
  const std::string size_problem = format == kTiffImage  ? tiff_size_problem(bytes)
                                   : format == kPnmImage ? pnm_size_problem(bytes)
                                                         : std::string();
  if (!size_problem.empty()) {
    throw std::runtime_error(file.string() + ": cannot read " + format_names(format) + " image (" +
                             size_problem + ")");
  }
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
