// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Image files through OpenCV, with errors naming the file. Include only where OpenCV is wanted
/// (dataset.hpp stays OpenCV-free).

#include <cstddef>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace undergrowth::apps {

/// Encodes `image` as PNG and writes it atomically (8- or 16-bit, 1, 3 or 4 channels).
/// @throws std::invalid_argument for an empty image; std::runtime_error naming `file` when OpenCV
/// cannot encode it or the file cannot be written.
void write_png_atomically(const std::filesystem::path& file, const cv::Mat& image);

/// Encodes `image` in the format named by `extension` (".png", ".tif", ...) and writes it
/// atomically. @throws as write_png_atomically().
void write_image_atomically(const std::filesystem::path& file,
                            const cv::Mat& image,
                            const std::string& extension);

/// Image formats read_image() decodes (a bit set). OpenCV picks its decoder by content, not by
/// extension, and some of its decoders abort on crafted input (Debian's build includes DICOM), so
/// the content must first be one of these, recognised by its magic bytes:
/// PNG "\x89PNG\r\n\x1a\n"; PNM "P1".."P6" then a blank; TIFF "II*\0" or "MM\0*".
enum ImageFormats : unsigned {
  kPngImage = 1U,
  kPnmImage = 2U,
  kTiffImage = 4U,
  kAnyImage = kPngImage | kPnmImage | kTiffImage,
};

/// The format `bytes` (a file's start) announces among ImageFormats, 0 for none of them.
[[nodiscard]] unsigned image_format_of(const void* bytes, std::size_t size) noexcept;

/// Reads `file` into memory, checks that it is one of `allowed` (ImageFormats) by its magic
/// bytes, and decodes it with cv::imdecode(flags). Unlike cv::imread, it throws
/// std::runtime_error naming `file` when it is missing, of another format, or not decodable,
/// instead of returning an empty matrix (or aborting in a decoder for another format).
cv::Mat read_image(const std::filesystem::path& file,
                   int flags = cv::IMREAD_UNCHANGED,
                   unsigned allowed = kAnyImage);

/// "3-channel 8-bit unsigned" and the like, for messages.
std::string describe_mat_type(int type);

}  // namespace undergrowth::apps
