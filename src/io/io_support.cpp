// SPDX-License-Identifier: BSD-3-Clause
#include "io_support.hpp"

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

std::string read_whole_file(const std::filesystem::path& file) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(status)) fail(file, "cannot open: no such file");
  if (!std::filesystem::is_regular_file(status)) fail(file, "cannot open: not a regular file");
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec) fail(file, "cannot open: " + ec.message());
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file, "cannot open for reading");
  if (size == 0) fail(file, "empty file");
  if (size > static_cast<std::uintmax_t>(std::numeric_limits<std::streamsize>::max())) {
    fail(file, "file too large");
  }
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) {
    fail(file, "read error: got " + std::to_string(in.gcount()) + " of " + std::to_string(size) +
                   " bytes");
  }
  return bytes;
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

bool LineReader::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  const std::size_t newline = text_.find('\n', pos_);
  const std::size_t end = newline == std::string_view::npos ? text_.size() : newline;
  line = text_.substr(pos_, end - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = newline == std::string_view::npos ? text_.size() : newline + 1;
  ++next_line_;
  return true;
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

}  // namespace undergrowth::io::internal
