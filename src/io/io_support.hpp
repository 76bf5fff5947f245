// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Internal helpers shared by the point-file readers (not installed, not API).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/io/point_file.hpp"

namespace undergrowth::io::internal {

/// Throws std::runtime_error("<file>: <problem>").
[[noreturn]] void fail(const std::filesystem::path& file, const std::string& problem);

/// The whole file in memory, read with one bulk read.
/// @throws std::runtime_error "cannot open" (missing, not a regular file, unreadable) or
/// "empty file".
std::string read_whole_file(const std::filesystem::path& file);

/// Parses a complete token as a floating-point number ("nan", "inf" and a leading '+' accepted;
/// out-of-range magnitudes become +-inf or 0). False when the token is not entirely a number.
bool parse_double(std::string_view token, double& value);

/// Parses a complete token as a non-negative integer.
bool parse_count(std::string_view token, std::uint64_t& value);

/// Splits `line` at blanks (space, tab, \r, \v, \f), and also at commas when `commas` is set,
/// into `tokens` (cleared first).
void split_blanks(std::string_view line,
                  std::vector<std::string_view>& tokens,
                  bool commas = false);

/// Reads lines of a text buffer one at a time, counting them (1-based). The returned view
/// excludes the '\n' and a trailing '\r'.
class LineReader {
 public:
  explicit LineReader(std::string_view text, std::size_t start = 0, std::size_t first_line = 1)
      : text_(text), pos_(start), next_line_(first_line) {}
  /// False at the end of the text.
  bool next(std::string_view& line);
  /// Number of the line last returned by next().
  [[nodiscard]] std::size_t line_number() const noexcept { return next_line_ - 1; }
  /// Offset of the first byte after the line last returned (after its '\n').
  [[nodiscard]] std::size_t position() const noexcept { return pos_; }

 private:
  std::string_view text_;
  std::size_t pos_;
  std::size_t next_line_;
};

/// True on little-endian hosts.
inline bool host_is_little_endian() noexcept {
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

/// Loads a little-endian value of type T from unaligned memory.
template <typename T>
T load_little_endian(const char* bytes, bool swap) noexcept {
  T value;
  if (!swap) {
    std::memcpy(&value, bytes, sizeof(T));
  } else {
    char reversed[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) reversed[i] = bytes[sizeof(T) - 1 - i];
    std::memcpy(&value, reversed, sizeof(T));
  }
  return value;
}

/// Appends p when all coordinates are finite, counts it as dropped otherwise.
inline void add_point(PointCloudData& cloud, double x, double y, double z) {
  const Eigen::Vector3f p(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
  if (p.allFinite()) {
    cloud.points.push_back(p);
  } else {
    ++cloud.dropped_non_finite;
  }
}

/// Quotes a token for an error message, shortening it and replacing unprintable bytes.
std::string quote_token(std::string_view token);

}  // namespace undergrowth::io::internal
