// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Image files through OpenCV, with errors naming the file. Include only where OpenCV is wanted
/// (dataset.hpp stays OpenCV-free).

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

/// cv::imread(file, flags), but throws std::runtime_error naming `file` when it is missing or
/// not a readable image instead of returning an empty matrix.
cv::Mat read_image(const std::filesystem::path& file, int flags = cv::IMREAD_UNCHANGED);

/// "3-channel 8-bit unsigned" and the like, for messages.
std::string describe_mat_type(int type);

}  // namespace undergrowth::apps
