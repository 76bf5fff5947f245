// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// `--seed N`: exactly the integers 0 .. 2^64-1, written in decimal. CLI11 alone parses with
/// strtoull, which takes "-1" and any overflow as 2^64-1 and a leading 0 as octal.

#include <cstdint>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace undergrowth::cli {

/// `text` as a seed: decimal digits only (no sign, no spaces), value <= 2^64-1; leading zeros
/// are allowed and mean nothing. std::nullopt otherwise.
inline std::optional<std::uint64_t> parse_seed(const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::uint64_t value = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    const auto digit = static_cast<std::uint64_t>(c - '0');
    if (value > (UINT64_MAX - digit) / 10) return std::nullopt;  // value * 10 + digit overflows
    value = value * 10 + digit;
  }
  return value;
}

/// The check for a --seed option (`->transform(seed_flag())`): rejects what parse_seed()
/// rejects, naming the range, and hands CLI11 the plain decimal value.
inline CLI::Validator seed_flag() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const std::optional<std::uint64_t> seed = parse_seed(text);
        if (!seed) return "expected an integer in [0, 18446744073709551615], got '" + text + "'";
        text = std::to_string(*seed);
        return {};
      },
      "");
}

}  // namespace undergrowth::cli
