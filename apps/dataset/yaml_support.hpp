// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Internal helpers for reading validated YAML (dataset.yaml, grid yaml) and writing numbers
/// that read back exactly. Every error names the file, the full key and the expectation:
/// "<file>: vehicle.wheels[2]: expected a list of 2 numbers, got a list of 3 items (line 7)".

#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

namespace undergrowth::apps {

/// Shortest text that parses back to exactly `value` (std::to_chars); finite values only.
std::string yaml_number(double value);

/// A parsed YAML file whose root is a mapping.
class YamlDocument {
 public:
  /// @throws std::runtime_error naming `file`: cannot open, syntax error (with line and column),
  /// a root that is not a mapping, or a key that appears twice in one mapping (named in full).
  explicit YamlDocument(const std::filesystem::path& file);
  /// The same checks on `text`; `name` stands for the file in messages.
  static YamlDocument from_text(const std::string& text, const std::string& name);

  [[nodiscard]] const YAML::Node& root() const noexcept { return root_; }
  [[nodiscard]] const std::filesystem::path& file() const noexcept { return file_; }

  /// Throws std::runtime_error("<file>: <key>: <problem>[ (line N)]").
  [[noreturn]] void fail(const std::string& key,
                         const std::string& problem,
                         const YAML::Node* at = nullptr) const;

  /// "prefix.key", or "key" for an empty prefix.
  [[nodiscard]] static std::string join(const std::string& prefix, const std::string& key);

  /// map[key], which must exist: "<prefix.key>: missing (required)".
  [[nodiscard]] YAML::Node require(const YAML::Node& map,
                                   const std::string& key,
                                   const std::string& prefix) const;
  /// `node` must be a mapping whose keys are all in `allowed`.
  void check_mapping(const YAML::Node& node,
                     const std::string& key,
                     std::initializer_list<const char*> allowed) const;

  [[nodiscard]] double number(const YAML::Node& node, const std::string& key) const;
  [[nodiscard]] double positive_number(const YAML::Node& node, const std::string& key) const;
  [[nodiscard]] int positive_int(const YAML::Node& node, const std::string& key) const;
  [[nodiscard]] int non_negative_int(const YAML::Node& node, const std::string& key) const;
  [[nodiscard]] std::string string(const YAML::Node& node, const std::string& key) const;
  /// A list of exactly `n` finite numbers.
  [[nodiscard]] std::vector<double> numbers(const YAML::Node& node,
                                            const std::string& key,
                                            std::size_t n) const;
  [[nodiscard]] Eigen::Vector2d vector2(const YAML::Node& node, const std::string& key) const;

  /// What a node holds, for messages: "'abc'", "a list of 3 items", "a mapping", "nothing".
  [[nodiscard]] static std::string describe(const YAML::Node& node);

 private:
  YamlDocument() = default;
  void parse(const std::string& text);  // root_ from text, with the checks above
  void check_unique_keys(const YAML::Node& node, const std::string& key) const;

  std::filesystem::path file_;
  YAML::Node root_;
};

}  // namespace undergrowth::apps
