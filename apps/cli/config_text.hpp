// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// How parameter values and ranges are spelt in config files, in error messages and in
/// docs/config.md (one spelling for all three). Internal to the config reader and its docs.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "undergrowth/params_fields.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::cli::config_text {

template <typename T>
inline constexpr bool kIsInteger = std::is_integral_v<T> && !std::is_same_v<T, bool>;

/// A number as YAML reads it back (".inf", not "inf"); shortest round-trip decimal.
inline std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  return fmt::format("{}", v);
}

/// A field's value as the config file spells it.
template <typename T>
std::string value(const T& v) {
  if constexpr (std::is_same_v<T, DataWeighting>) {
    for (const auto& [name, w] : kDataWeightingNames) {
      if (w == v) return name;
    }
    return "?";
  } else if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (kIsInteger<T>) {
    return std::to_string(v);
  } else if constexpr (std::is_same_v<T, Position2>) {
    return "[" + number(v.x()) + ", " + number(v.y()) + "]";
  } else {
    return number(v);
  }
}

/// The closed range an integer field of type T accepts: its documented one within T's.
template <typename T>
std::pair<long double, long double> integer_range(const ParamField& f) {
  const auto t_lo = static_cast<long double>(std::numeric_limits<T>::min());
  const auto t_hi = static_cast<long double>(std::numeric_limits<T>::max());
  long double lo = std::max<long double>(f.lo.value, t_lo);
  long double hi = std::min<long double>(f.hi.value, t_hi);
  if (lo == static_cast<long double>(f.lo.value) && !f.lo.inclusive) lo += 1;
  if (hi == static_cast<long double>(f.hi.value) && !f.hi.inclusive) hi -= 1;
  return {lo, hi};
}

/// An integer bound, exact up to T's limits.
template <typename T>
std::string integer(long double v) {
  if (v >= static_cast<long double>(std::numeric_limits<T>::max())) {
    return std::to_string(std::numeric_limits<T>::max());
  }
  return std::to_string(static_cast<long long>(v));
}

/// A real range: "in [0, 10000]", "in (0, 1)", ">= 0", "> 0, or .inf"; "" for any finite number.
inline std::string real_range(const ParamField& f) {
  const bool lo_any = std::isinf(f.lo.value);
  const bool hi_any = std::isinf(f.hi.value);
  if (lo_any && hi_any) return "";
  if (hi_any) {
    return fmt::format("{} {}{}", f.lo.inclusive ? ">=" : ">", number(f.lo.value),
                       f.hi.inclusive ? ", or .inf" : "");
  }
  if (lo_any) return fmt::format("{} {}", f.hi.inclusive ? "<=" : "<", number(f.hi.value));
  return fmt::format("in {}{}, {}{}", f.lo.inclusive ? '[' : '(', number(f.lo.value),
                     number(f.hi.value), f.hi.inclusive ? ']' : ')');
}

/// What a field of type T accepts, in words ("an integer in [1, 100000]", "true or false").
template <typename T>
std::string accepted(const ParamField& f) {
  if constexpr (std::is_same_v<T, DataWeighting>) {
    std::string names;
    for (const auto& [name, w] : kDataWeightingNames) {
      names += (names.empty() ? "" : ", ") + std::string(name);
    }
    return "one of " + names;
  } else if constexpr (std::is_same_v<T, bool>) {
    return "true or false";
  } else if constexpr (kIsInteger<T>) {
    const auto [lo, hi] = integer_range<T>(f);
    return fmt::format("an integer in [{}, {}]", integer<T>(lo), integer<T>(hi));
  } else if constexpr (std::is_same_v<T, Position2>) {
    const std::string range = real_range(f);
    return "a pair [x, y] of finite numbers" + (range.empty() ? "" : ", each " + range);
  } else {
    // "finite" unless the range says it (both ends finite) or admits .inf.
    const bool says_finite = std::isfinite(f.lo.value) && std::isfinite(f.hi.value);
    const bool admits_inf = std::isinf(f.hi.value) && f.hi.inclusive;
    const std::string range = real_range(f);
    return (says_finite || admits_inf ? "a number" : "a finite number") +
           (range.empty() ? std::string() : " " + range);
  }
}

}  // namespace undergrowth::cli::config_text
