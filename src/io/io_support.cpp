// SPDX-License-Identifier: BSD-3-Clause
#include "io_support.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <system_error>

namespace undergrowth::io::internal {

void fail(const std::filesystem::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

namespace {
constexpr std::size_t kChunkBytes = std::size_t{1} << 20;
}  // namespace

FileReader::FileReader(const std::filesystem::path& file) : file_(file) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(status)) fail(file, "cannot open: no such file");
  if (!std::filesystem::is_regular_file(status)) fail(file, "cannot open: not a regular file");
  size_ = std::filesystem::file_size(file, ec);
  if (ec) fail(file, "cannot open: " + ec.message());
  in_.open(file, std::ios::binary);
  if (!in_) fail(file, "cannot open for reading");
  if (size_ == 0) fail(file, "empty file");
  buffer_.resize(static_cast<std::size_t>(std::min<std::uint64_t>(size_, kChunkBytes)));
}

void FileReader::refill(std::size_t wanted) {
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  const std::uint64_t left = size_ > file_pos_ ? size_ - file_pos_ : 0;
  const auto target = static_cast<std::size_t>(std::min<std::uint64_t>(wanted, end_ + left));
  if (buffer_.size() < target) buffer_.resize(target);
  while (!eof_ && end_ < target) {
    // Fill all the free space: one large read per chunk.
    const std::uint64_t unread = size_ - file_pos_;
    const auto want =
        static_cast<std::size_t>(std::min<std::uint64_t>(buffer_.size() - end_, unread));
    in_.read(buffer_.data() + end_, static_cast<std::streamsize>(want));
    const auto got = static_cast<std::size_t>(in_.gcount());
    end_ += got;
    file_pos_ += got;
    if (got < want) {
      if (in_.bad()) fail(file_, "read error at byte " + std::to_string(file_pos_));
      eof_ = true;  // the file shrank while being read: its end is here
    }
  }
  if (file_pos_ >= size_) eof_ = true;
}

const char* FileReader::peek(std::size_t n, std::size_t& available) {
  if (end_ - begin_ < n && !eof_) refill(n);
  available = std::min(n, end_ - begin_);
  return buffer_.data() + begin_;
}

void FileReader::skip(std::uint64_t n) {
  const std::size_t buffered = end_ - begin_;
  if (n <= buffered) {
    begin_ += static_cast<std::size_t>(n);
    return;
  }
  const std::uint64_t beyond = n - buffered;
  begin_ = end_ = 0;
  in_.seekg(static_cast<std::streamoff>(beyond), std::ios::cur);
  if (!in_) fail(file_, "seek error at byte " + std::to_string(file_pos_));
  file_pos_ += beyond;
}

bool FileReader::next_line(std::string_view& line, std::size_t max_length) {
  std::size_t scanned = 0;
  for (;;) {
    const char* data = buffer_.data() + begin_;
    const std::size_t available = end_ - begin_;
    const void* newline = std::memchr(data + scanned, '\n', available - scanned);
    std::size_t length = available;
    if (newline != nullptr) {
      length = static_cast<std::size_t>(static_cast<const char*>(newline) - data);
    } else if (!eof_) {
      if (available > max_length) {
        fail(file_, "line " + std::to_string(line_number_ + 1) + " is longer than " +
                        std::to_string(max_length) + " bytes (not a text file?)");
      }
      scanned = available;
      refill(std::max(available + kChunkBytes, buffer_.size()));
      continue;
    } else if (available == 0) {
      return false;
    }
    line = std::string_view(data, length);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    begin_ += newline != nullptr ? length + 1 : length;
    ++line_number_;
    return true;
  }
}

bool parse_double(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* const first = token.data();
  const char* const last = token.data() + token.size();
  const std::from_chars_result result = std::from_chars(first, last, value);
  if (result.ptr != last) return false;
  if (result.ec == std::errc::result_out_of_range) {
    // from_chars leaves `value` unset on overflow/underflow; strtod gives +-HUGE_VAL or ~0.
    const std::string copy(token);
    value = std::strtod(copy.c_str(), nullptr);
    return true;
  }
  return result.ec == std::errc();
}

bool parse_count(std::string_view token, std::uint64_t& value) {
  if (token.empty()) return false;
  const char* const last = token.data() + token.size();
  const std::from_chars_result result = std::from_chars(token.data(), last, value);
  return result.ec == std::errc() && result.ptr == last;
}

namespace {
bool is_blank(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}
}  // namespace

void split_blanks(std::string_view line, std::vector<std::string_view>& tokens, bool commas) {
  tokens.clear();
  const auto separates = [commas](char c) {
    return is_blank(c) || (commas && c == ',');
  };
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && separates(line[i])) ++i;
    const std::size_t start = i;
    while (i < n && !separates(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

std::string quote_token(std::string_view token) {
  constexpr std::size_t kMaxShown = 32;
  std::string shown;
  for (std::size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    shown += std::isprint(c) != 0 ? static_cast<char>(c) : '?';
  }
  if (token.size() > kMaxShown) shown += "...";
  return "'" + shown + "'";
}

std::string lower_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace undergrowth::io::internal
