// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A tiny streaming JSON writer for the CLI's timing.json and metrics.json (we have no JSON
/// library). Objects are written one member per line, arrays on one line. Numbers use the
/// shortest text that reads back exactly; NaN and infinities (which JSON lacks) become null.
///
///     JsonWriter json;
///     json.begin_object().key("rmse_mm").value(30.3).key("cells").value(9876);
///     json.key("per_update_ms").begin_array().value(12.5).value(13.0).end_array();
///     json.end_object();
///     write_text_atomically(out / "metrics.json", json.str());

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace undergrowth::apps {

class JsonWriter {
 public:
  JsonWriter& begin_object() { return open('{'); }
  JsonWriter& end_object() { return close('}'); }
  JsonWriter& begin_array() { return open('['); }
  JsonWriter& end_array() { return close(']'); }

  /// The next member's name; only inside an object, and followed by exactly one value.
  JsonWriter& key(std::string_view name) {
    if (stack_.empty() || !stack_.back().is_object || key_pending_) {
      throw std::logic_error("JsonWriter: key() outside an object or twice in a row");
    }
    separate();
    append_string(name);
    text_ += ": ";
    key_pending_ = true;
    return *this;
  }

  JsonWriter& value(double v) {
    before_value();
    if (!std::isfinite(v)) {
      text_ += "null";
    } else {
      std::array<char, 64> buffer{};
      const std::to_chars_result r = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
      text_.append(buffer.data(), r.ptr);
    }
    return *this;
  }
  JsonWriter& value(float v) { return value(static_cast<double>(v)); }
  template <typename Int,
            std::enable_if_t<std::is_integral_v<Int> && !std::is_same_v<Int, bool>, int> = 0>
  JsonWriter& value(Int v) {
    before_value();
    text_ += std::to_string(v);
    return *this;
  }
  JsonWriter& value(bool v) {
    before_value();
    text_ += v ? "true" : "false";
    return *this;
  }
  JsonWriter& value(std::string_view v) {
    before_value();
    append_string(v);
    return *this;
  }
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& value(const std::string& v) { return value(std::string_view(v)); }
  JsonWriter& null() {
    before_value();
    text_ += "null";
    return *this;
  }

  /// The document, newline-terminated. @throws std::logic_error while objects/arrays are open.
  [[nodiscard]] std::string str() const {
    if (!stack_.empty() || !has_root_) {
      throw std::logic_error("JsonWriter: str() on an incomplete document");
    }
    return text_ + "\n";
  }

  /// `text` as a JSON string literal, quotes included.
  [[nodiscard]] static std::string quote(std::string_view text) {
    JsonWriter w;
    w.append_string(text);
    return w.text_;
  }

 private:
  struct Level {
    bool is_object = false;
    std::size_t count = 0;
  };

  JsonWriter& open(char bracket) {
    before_value();
    text_ += bracket;
    stack_.push_back({bracket == '{', 0});
    return *this;
  }

  JsonWriter& close(char bracket) {
    const bool object = bracket == '}';
    if (stack_.empty() || stack_.back().is_object != object || key_pending_) {
      throw std::logic_error("JsonWriter: unbalanced end_object()/end_array()");
    }
    const bool empty = stack_.back().count == 0;
    stack_.pop_back();
    if (object && !empty) newline();
    text_ += bracket;
    return *this;
  }

  // Every value goes through here: as a member (after key()), an array item, or the root.
  void before_value() {
    if (stack_.empty()) {
      if (has_root_) throw std::logic_error("JsonWriter: more than one root value");
      has_root_ = true;
      return;
    }
    if (stack_.back().is_object) {
      if (!key_pending_) throw std::logic_error("JsonWriter: object member without key()");
      key_pending_ = false;
      return;
    }
    separate();
  }

  void separate() {
    Level& level = stack_.back();
    if (level.count++ > 0) text_ += level.is_object ? "," : ", ";
    if (level.is_object) newline();
  }

  void newline() {
    text_ += '\n';
    text_.append(2 * stack_.size(), ' ');
  }

  void append_string(std::string_view s) {
    static const char* const kHex = "0123456789abcdef";
    text_ += '"';
    for (const char c : s) {
      const auto u = static_cast<unsigned char>(c);
      switch (c) {
        case '"':
          text_ += "\\\"";
          break;
        case '\\':
          text_ += "\\\\";
          break;
        case '\n':
          text_ += "\\n";
          break;
        case '\r':
          text_ += "\\r";
          break;
        case '\t':
          text_ += "\\t";
          break;
        default:
          if (u < 0x20) {
            text_ += "\\u00";
            text_ += kHex[u >> 4];
            text_ += kHex[u & 0xF];
          } else {
            text_ += c;  // UTF-8 passes through
          }
      }
    }
    text_ += '"';
  }

  std::string text_;
  std::vector<Level> stack_;
  bool key_pending_ = false;
  bool has_root_ = false;
};

}  // namespace undergrowth::apps
