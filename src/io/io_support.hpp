// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Internal helpers shared by the point-file readers (not installed, not API).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/io/point_file.hpp"

namespace undergrowth::io::internal {

/// Throws std::runtime_error("<file>: <problem>").
[[noreturn]] void fail(const std::filesystem::path& file, const std::string& problem);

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

/// Sequential reader over a file through one reused buffer (about 1 MiB), so that big files are
/// read in large bulk reads without first copying them whole into fresh memory. Text is read a
/// line at a time, binary payloads a block of records at a time.
class FileReader {
 public:
  /// Opens `file`. @throws std::runtime_error "cannot open" (missing, not a regular file,
  /// unreadable) or "empty file".
  explicit FileReader(const std::filesystem::path& file);

  [[nodiscard]] const std::filesystem::path& path() const noexcept { return file_; }
  /// Size of the file when it was opened [bytes].
  [[nodiscard]] std::uint64_t size() const noexcept { return size_; }
  /// Offset of the next unconsumed byte.
  [[nodiscard]] std::uint64_t position() const noexcept { return file_pos_ - (end_ - begin_); }
  /// Bytes from position() to the end of the file.
  [[nodiscard]] std::uint64_t remaining() const noexcept {
    return size_ > position() ? size_ - position() : 0;
  }

  /// Next line without its '\n' and a trailing '\r'; false at the end of the file. The view is
  /// valid until the next call on this reader.
  /// @throws std::runtime_error for a line longer than `max_length` bytes (not a text file).
  bool next_line(std::string_view& line, std::size_t max_length = std::size_t{1} << 20);
  /// Number of the line last returned by next_line() (1-based).
  [[nodiscard]] std::size_t line_number() const noexcept { return line_number_; }

  /// Makes up to `n` bytes available at the returned pointer; `available` says how many there
  /// are (fewer than `n` only at the end of the file). Valid until the next call on this reader.
  const char* peek(std::size_t n, std::size_t& available);
  /// Consumes `n` bytes (at most what peek() made available).
  void consume(std::size_t n) noexcept { begin_ += n; }
  /// Skips `n` bytes (n <= remaining()).
  void skip(std::uint64_t n);

 private:
  // Moves the unconsumed bytes to the front and reads until `wanted` are buffered or the file
  // ends.
  void refill(std::size_t wanted);

  std::filesystem::path file_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t file_pos_ = 0;  // offset of the byte after the buffered ones
  std::vector<char> buffer_;
  std::size_t begin_ = 0;  // first unconsumed buffered byte
  std::size_t end_ = 0;    // one past the last buffered byte
  bool eof_ = false;
  std::size_t line_number_ = 0;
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

/// `file`'s extension in lower case, with its dot (".ply"); empty when it has none.
std::string lower_extension(const std::filesystem::path& file);

}  // namespace undergrowth::io::internal
