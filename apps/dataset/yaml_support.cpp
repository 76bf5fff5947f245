// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/yaml_support.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace undergrowth::apps {

std::string yaml_number(double value) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument("yaml_number: cannot write a non-finite value");
  }
  std::array<char, 64> buffer{};
  const std::to_chars_result result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  std::string text(buffer.data(), result.ptr);
  // "1" would read back as an integer scalar, which is fine for yaml-cpp's as<double>(), but
  // "1.0" says what it is.
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

YamlDocument::YamlDocument(const std::filesystem::path& file) : file_(file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw std::runtime_error(file.string() + ": cannot open: no such file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open for reading");
  std::stringstream text;
  text << in.rdbuf();
  parse(text.str());
}

YamlDocument YamlDocument::from_text(const std::string& text, const std::string& name) {
  YamlDocument doc;
  doc.file_ = name;
  doc.parse(text);
  return doc;
}

void YamlDocument::parse(const std::string& text) {
  const std::filesystem::path& file = file_;
  try {
    root_ = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() + ": YAML syntax error at line " +
                             std::to_string(e.mark.line + 1) + ", column " +
                             std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  if (!root_.IsMap()) {
    throw std::runtime_error(
        file.string() + ": expected a YAML mapping of 'key: value' lines, got " + describe(root_));
  }
  check_unique_keys(root_, "");
}

void YamlDocument::check_unique_keys(const YAML::Node& node, const std::string& key) const {
  // yaml-cpp keeps every entry of a mapping, duplicates included; lookups see only one of them.
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& entry : node) {
      const std::string name = entry.first.IsScalar() ? entry.first.Scalar() : std::string();
      const std::string full = join(key, name);
      if (entry.first.IsScalar() && !seen.insert(name).second) {
        fail(full, "duplicate key (each key may appear once in a mapping)", &entry.first);
      }
      check_unique_keys(entry.second, full);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      check_unique_keys(node[i], key + "[" + std::to_string(i) + "]");
    }
  }
}

void YamlDocument::fail(const std::string& key,
                        const std::string& problem,
                        const YAML::Node* at) const {
  std::string message = file_.string() + ": " + key + ": " + problem;
  if (at != nullptr && at->IsDefined() && at->Mark().line >= 0) {
    message += " (line " + std::to_string(at->Mark().line + 1) + ")";
  }
  throw std::runtime_error(message);
}

std::string YamlDocument::join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

YAML::Node YamlDocument::require(const YAML::Node& map,
                                 const std::string& key,
                                 const std::string& prefix) const {
  const YAML::Node node = map[key];
  if (!node.IsDefined() || node.IsNull()) fail(join(prefix, key), "missing (required)", &map);
  return node;
}

void YamlDocument::check_mapping(const YAML::Node& node,
                                 const std::string& key,
                                 std::initializer_list<const char*> allowed) const {
  if (!node.IsMap())
    fail(key, "expected a mapping of 'key: value' lines, got " + describe(node), &node);
  for (const auto& entry : node) {
    const std::string name = entry.first.Scalar();
    bool known = false;
    for (const char* a : allowed) known = known || name == a;
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(join(key, name), "unknown key (expected one of: " + list + ")", &entry.first);
    }
  }
}

double YamlDocument::number(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(key, "expected a number, got " + describe(node), &node);
  double value = 0.0;
  if (!YAML::convert<double>::decode(node, value) || !std::isfinite(value)) {
    fail(key, "expected a finite number, got " + describe(node), &node);
  }
  return value;
}

double YamlDocument::positive_number(const YAML::Node& node, const std::string& key) const {
  const double value = number(node, key);
  if (!(value > 0.0)) fail(key, "expected a number > 0, got " + describe(node), &node);
  return value;
}

int YamlDocument::non_negative_int(const YAML::Node& node, const std::string& key) const {
  long long value = 0;
  if (!node.IsScalar() || !YAML::convert<long long>::decode(node, value) || value < 0 ||
      value > std::numeric_limits<int>::max()) {
    fail(key, "expected an integer >= 0, got " + describe(node), &node);
  }
  return static_cast<int>(value);
}

int YamlDocument::positive_int(const YAML::Node& node, const std::string& key) const {
  long long value = 0;
  if (!node.IsScalar() || !YAML::convert<long long>::decode(node, value) || value <= 0 ||
      value > std::numeric_limits<int>::max()) {
    fail(key, "expected an integer > 0, got " + describe(node), &node);
  }
  return static_cast<int>(value);
}

std::string YamlDocument::string(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(key, "expected a string, got " + describe(node), &node);
  return node.Scalar();
}

std::vector<double> YamlDocument::numbers(const YAML::Node& node,
                                          const std::string& key,
                                          std::size_t n) const {
  const std::string expected = "expected a list of " + std::to_string(n) + " numbers";
  if (!node.IsSequence() || node.size() != n)
    fail(key, expected + ", got " + describe(node), &node);
  std::vector<double> values;
  values.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    double value = 0.0;
    const YAML::Node item = node[i];
    if (!item.IsScalar() || !YAML::convert<double>::decode(item, value) || !std::isfinite(value)) {
      fail(key, expected + ", got " + describe(item) + " at position " + std::to_string(i), &item);
    }
    values.push_back(value);
  }
  return values;
}

Eigen::Vector2d YamlDocument::vector2(const YAML::Node& node, const std::string& key) const {
  const std::vector<double> v = numbers(node, key, 2);
  return {v[0], v[1]};
}

std::string YamlDocument::describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) {
    return "a list of " + std::to_string(node.size()) + (node.size() == 1 ? " item" : " items");
  }
  return "a mapping";
}

}  // namespace undergrowth::apps
