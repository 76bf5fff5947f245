// SPDX-License-Identifier: BSD-3-Clause
#include "config.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "config_text.hpp"
#include "undergrowth/params_fields.hpp"

namespace undergrowth::cli {

namespace {

std::string node_kind(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Null:
      return "nothing";
    default:
      return "'" + node.Scalar() + "'";
  }
}

// Reads the keys of one YAML mapping into the fields visited.
class Reader {
 public:
  Reader(std::string file, const YAML::Node& map, std::string section)
      : file_(std::move(file)), map_(map), section_(std::move(section)) {}

  template <typename T>
  void operator()(const ParamField& f, T& value) {
    known_.insert(f.key);
    const YAML::Node node = map_[f.key];
    if (!node) return;
    const std::string where = fmt::format("{}: {}{}", file_, section_, f.key);
    const auto fail = [&] {
      return std::runtime_error(fmt::format("{}: expected {}, got {}", where,
                                            config_text::accepted<T>(f), node_kind(node)));
    };
    if constexpr (std::is_same_v<T, Position2>) {
      if (!node.IsSequence() || node.size() != 2) throw fail();
      Position2 p;
      for (int i = 0; i < 2; ++i) {
        if (!node[i].IsScalar() || !YAML::convert<double>::decode(node[i], p[i]) ||
            !f.contains(p[i])) {
          throw fail();
        }
      }
      value = p;
      return;
    } else {
      if (!node.IsScalar()) throw fail();
      if constexpr (std::is_same_v<T, DataWeighting>) {
        for (const auto& [name, w] : kDataWeightingNames) {
          if (node.Scalar() == name) {
            value = w;
            return;
          }
        }
        throw fail();
      } else if constexpr (config_text::kIsInteger<T>) {
        // Decimal digits (and a '-' for signed T) into exactly T: a value T cannot hold is an
        // error, never wrapped or clamped; a leading 0 is not octal.
        const std::string& text = node.Scalar();
        T v{};
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v, 10);
        if (ec != std::errc() || end != text.data() + text.size()) throw fail();
        if (!f.contains(static_cast<double>(v))) throw fail();
        value = v;
      } else {
        T v{};
        if (!YAML::convert<T>::decode(node, v)) throw fail();
        if constexpr (!std::is_same_v<T, bool>) {
          if (!f.contains(static_cast<double>(v))) throw fail();
        }
        value = v;
      }
    }
  }

  /// Every key of the map must be a name this reader (or `extra`) knows, and appear once.
  void reject_unknown(const std::set<std::string>& extra = {}) const {
    std::set<std::string> seen;
    for (const auto& kv : map_) {
      if (!kv.first.IsScalar()) {
        const std::string section =
            section_.empty() ? "" : section_.substr(0, section_.size() - 1) + ": ";
        throw std::runtime_error(fmt::format("{}: {}expected parameter names as keys, got {}",
                                             file_, section, node_kind(kv.first)));
      }
      const std::string& key = kv.first.Scalar();
      if (known_.count(key) == 0 && extra.count(key) == 0) {
        std::string known;
        for (const std::string& k : known_) known += (known.empty() ? "" : ", ") + k;
        throw std::runtime_error(
            fmt::format("{}: unknown key '{}{}' (known here: {})", file_, section_, key, known));
      }
      if (!seen.insert(key).second) {
        throw std::runtime_error(fmt::format("{}: duplicate key '{}{}'", file_, section_, key));
      }
    }
  }

 private:
  std::string file_;
  YAML::Node map_;
  std::string section_;
  std::set<std::string> known_;
};

// Writes the fields visited as `key: value` lines that Reader reads back.
class Writer {
 public:
  Writer(std::ostringstream& out, std::string indent) : out_(out), indent_(std::move(indent)) {}
  template <typename T>
  void operator()(const ParamField& f, const T& value) {
    out_ << indent_ << f.key << ": " << config_text::value(value) << '\n';
  }

 private:
  std::ostringstream& out_;
  std::string indent_;
};

template <typename Params>
void read_section(const std::string& file, const YAML::Node& root, const char* name, Params& p) {
  const YAML::Node node = root[name];
  if (!node || node.IsNull()) return;  // absent or empty: every default
  if (!node.IsMap()) {
    throw std::runtime_error(fmt::format("{}: {}: expected a mapping of parameters, got {}", file,
                                         name, node_kind(node)));
  }
  Reader reader(file, node, std::string(name) + ".");
  visit_fields(p, reader);
  reader.reject_unknown();
}

// Runs check(), prefixing its std::invalid_argument with the file and section.
template <typename Check>
void validated(const std::string& file, const char* section, Check&& check) {
  try {
    check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(
        fmt::format("{}: {}{}{}", file, section, *section ? ": " : "", e.what()));
  }
}

}  // namespace

void StereoRunSettings::apply(apps::StereoParams& params) const {
  params.min_range = min_range;
  params.max_range = max_range;
  params.border = border;
  params.min_texture = min_texture;
  params.drop_unchecked_left = drop_unchecked_left;
  params.sgbm.uniqueness_ratio = uniqueness_ratio;
  params.sgbm.speckle_window_size = speckle_window_size;
}

namespace {
// The --config document `root` (from the file or text `name`), read and validated.
RunConfig parse_run_config(const YAML::Node& root, const std::string& name);
}  // namespace

RunConfig read_run_config(const std::filesystem::path& file) {
  const std::string name = file.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(name);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(name + ": cannot open");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(
        fmt::format("{}: line {}: invalid YAML: {}", name, e.mark.line + 1, e.msg));
  }
  return parse_run_config(root, name);
}

RunConfig read_run_config_text(const std::string& yaml, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(
        fmt::format("{}: line {}: invalid YAML: {}", name, e.mark.line + 1, e.msg));
  }
  return parse_run_config(root, name);
}

namespace {
RunConfig parse_run_config(const YAML::Node& root, const std::string& name) {
  RunConfig config;
  if (root.IsNull()) return config;  // an empty file keeps every default
  if (!root.IsMap()) throw std::runtime_error(name + ": expected a mapping of parameters");
  EstimatorParams& p = config.estimator;
  Reader top(name, root, "");
  visit_fields(p, top);
  std::set<std::string> sections{"stereo"};
  visit_sections(p, [&](const ParamSection& s, auto& sub) {
    sections.insert(s.key);
    read_section(name, root, s.key, sub);
  });
  top.reject_unknown(sections);
  read_section(name, root, "stereo", config.stereo);

  // grid.bin_size is not a key: it follows model.bin_size (set before validation).
  p.grid.bin_size = p.model.bin_size;
  validated(name, "model", [&] { p.model.validate(); });
  validated(name, "builder", [&] { p.builder.validate(); });
  validated(name, "grid", [&] { p.grid.validate(); });
  validated(name, "", [&] { p.validate(); });
  // The settings must make valid front-end parameters (the messages name StereoParams or
  // BelowGroundFilter).
  validated(name, "", [&] {
    apps::StereoParams stereo;
    config.stereo.apply(stereo);
    stereo.validate();
    config.stereo.below_ground.validate();
  });
  return config;
}
}  // namespace

SpeedLimiterParams read_speed_limiter_text(const std::string& yaml, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(
        fmt::format("{}: line {}: invalid YAML: {}", name, e.mark.line + 1, e.msg));
  }
  SpeedLimiterParams p;
  if (root.IsNull()) return p;
  if (!root.IsMap()) throw std::runtime_error(name + ": expected a mapping of parameters");
  Reader reader(name, root, "");
  visit_fields(p, reader);
  reader.reject_unknown();
  validated(name, "", [&] { p.validate(); });
  return p;
}

EstimatorParams read_estimator_config(const std::filesystem::path& file) {
  return read_run_config(file).estimator;
}

std::string run_config_yaml(const RunConfig& config) {
  std::ostringstream out;
  out << estimator_config_yaml(config.estimator) << "stereo:\n";
  visit_fields(config.stereo, Writer(out, "  "));
  return out.str();
}

std::string estimator_config_yaml(const EstimatorParams& params) {
  std::ostringstream out;
  out << "# undergrowth estimator parameters (read by --config)\n";
  visit_fields(params, Writer(out, ""));
  visit_sections(params, [&](const ParamSection& s, const auto& sub) {
    out << s.key << ":\n";
    visit_fields(sub, Writer(out, "  "));
  });
  return out.str();
}

void apply_overrides(EstimatorParams& params,
                     std::optional<std::uint64_t> seed,
                     std::optional<int> threads,
                     std::optional<double> budget_ms,
                     std::optional<int> sweeps) {
  if (seed) {
    params.grid.seed = *seed;
    params.builder.seed = *seed;
  }
  if (threads) params.grid.threads = *threads;
  if (budget_ms) params.grid.budget_ms = *budget_ms;
  if (sweeps) params.grid.sweeps_per_update = *sweeps;
}

}  // namespace undergrowth::cli
