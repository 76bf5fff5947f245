// SPDX-License-Identifier: BSD-3-Clause
#include "config.hpp"

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace undergrowth::cli {
namespace {

// One listing of each parameter struct's fields, used for reading and for writing.
template <typename Visitor>
void visit_fields(HeightModelParams& p, Visitor&& v) {
  v("bin_size", p.bin_size);
  v("min_offset", p.min_offset);
  v("max_offset", p.max_offset);
  v("floor_fraction", p.floor_fraction);
  v("prior_strength", p.prior_strength);
}

template <typename Visitor>
void visit_fields(ModelBuilderParams& p, Visitor&& v) {
  v("max_tracked_points", p.max_tracked_points);
  v("cell_size", p.cell_size);
  v("max_points_per_cell", p.max_points_per_cell);
  v("corridor_margin", p.corridor_margin);
  v("look_ahead", p.look_ahead);
  v("wheel_clearance", p.wheel_clearance);
  v("height_band", p.height_band);
  v("drop_behind_margin", p.drop_behind_margin);
  v("retain_margin", p.retain_margin);
  v("forgetting_half_life", p.forgetting_half_life);
  v("max_sweep_distance", p.max_sweep_distance);
  v("seed", p.seed);
}

template <typename Visitor>
void visit_fields(GroundGridParams& p, Visitor&& v) {
  v("cols", p.cols);
  v("rows", p.rows);
  v("resolution", p.resolution);
  v("lambda_g", p.lambda_g);
  v("sigma_g", p.sigma_g);
  v("weighting", p.weighting);
  v("tempering_count", p.tempering_count);
  v("proposal_sigma", p.proposal_sigma);
  v("bound_below", p.bound_below);
  v("bound_above", p.bound_above);
  v("bound_radius", p.bound_radius);
  v("bridge_radius", p.bridge_radius);
  v("init_subdivisions", p.init_subdivisions);
  v("sweeps_per_update", p.sweeps_per_update);
  v("budget_ms", p.budget_ms);
  v("sample_period", p.sample_period);
  v("average_window", p.average_window);
  v("horizon_frames", p.horizon_frames);
  v("threads", p.threads);
  v("seed", p.seed);
}

template <typename Visitor>
void visit_fields(StereoRunSettings& p, Visitor&& v) {
  v("min_range", p.min_range);
  v("max_range", p.max_range);
  v("border", p.border);
  v("min_texture", p.min_texture);
  v("drop_unchecked_left", p.drop_unchecked_left);
  v("uniqueness_ratio", p.uniqueness_ratio);
  v("speckle_window_size", p.speckle_window_size);
  v("below_ground_filter", p.below_ground.enabled);
  v("below_ground_margin", p.below_ground.margin);
  v("below_ground_max_grade_deg", p.below_ground.max_grade_deg);
}

template <typename Visitor>
void visit_top_level(EstimatorParams& p, Visitor&& v) {
  v("window_ahead", p.window_ahead);
  v("recenter_distance", p.recenter_distance);
  v("learn_model", p.learn_model);
}

constexpr std::pair<const char*, DataWeighting> kWeightings[] = {
    {"normalised", DataWeighting::kNormalised},
    {"count_weighted", DataWeighting::kCountWeighted},
    {"tempered", DataWeighting::kTempered}};

class Reader {
 public:
  Reader(std::string file, const YAML::Node& map, std::string section)
      : file_(std::move(file)), map_(map), section_(std::move(section)) {}

  template <typename T>
  void operator()(const char* key, T& value) {
    known_.insert(key);
    const YAML::Node node = map_[key];
    if (!node) return;
    const std::string where = fmt::format("{}: {}{}", file_, section_, key);
    if (!node.IsScalar()) throw std::runtime_error(where + ": expected a single value");
    try {
      if constexpr (std::is_same_v<T, DataWeighting>) {
        const auto name = node.as<std::string>();
        for (const auto& [n, w] : kWeightings) {
          if (name == n) {
            value = w;
            return;
          }
        }
        throw std::runtime_error(
            where + ": expected normalised, count_weighted or tempered, got '" + name + "'");
      } else if constexpr (std::is_same_v<T, bool>) {
        value = node.as<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        const auto v = node.as<long long>();
        if (std::is_unsigned_v<T> && v < 0) throw YAML::BadConversion(node.Mark());
        value = static_cast<T>(v);
      } else {
        value = node.as<T>();
        if (!std::isfinite(static_cast<double>(value))) throw YAML::BadConversion(node.Mark());
      }
    } catch (const YAML::BadConversion&) {
      throw std::runtime_error(
          fmt::format("{}: expected {}, got '{}'", where, type_name<T>(), node.as<std::string>()));
    }
  }

  /// Every key of the map must be one this reader (or `extra`) knows.
  void reject_unknown(const std::set<std::string>& extra = {}) const {
    for (const auto& kv : map_) {
      const auto key = kv.first.as<std::string>();
      if (known_.count(key) == 0 && extra.count(key) == 0) {
        std::string known;
        for (const std::string& k : known_) known += (known.empty() ? "" : ", ") + k;
        throw std::runtime_error(
            fmt::format("{}: unknown key '{}{}' (known here: {})", file_, section_, key, known));
      }
    }
  }

 private:
  template <typename T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) {
      return "true or false";
    } else if constexpr (std::is_integral_v<T>) {
      return std::is_unsigned_v<T> ? "a non-negative integer" : "an integer";
    } else {
      return "a finite number";
    }
  }

  std::string file_;
  YAML::Node map_;
  std::string section_;
  std::set<std::string> known_;
};

class Writer {
 public:
  explicit Writer(std::ostringstream& out, std::string indent)
      : out_(out), indent_(std::move(indent)) {}
  template <typename T>
  void operator()(const char* key, T& value) {
    out_ << indent_ << key << ": ";
    if constexpr (std::is_same_v<T, DataWeighting>) {
      for (const auto& [n, w] : kWeightings) {
        if (w == value) out_ << n;
      }
    } else if constexpr (std::is_same_v<T, bool>) {
      out_ << (value ? "true" : "false");
    } else if constexpr (std::is_integral_v<T>) {
      out_ << value;
    } else {
      out_ << fmt::format("{}", value);
    }
    out_ << '\n';
  }

 private:
  std::ostringstream& out_;
  std::string indent_;
};

template <typename Params>
void read_section(const std::string& file, const YAML::Node& root, const char* name, Params& p) {
  const YAML::Node node = root[name];
  if (!node) return;
  if (!node.IsMap())
    throw std::runtime_error(fmt::format("{}: {}: expected a mapping", file, name));
  Reader reader(file, node, std::string(name) + ".");
  visit_fields(p, reader);
  reader.reject_unknown();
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
  RunConfig config;
  if (root.IsNull()) return config;  // an empty file keeps every default
  if (!root.IsMap()) throw std::runtime_error(name + ": expected a mapping of parameters");
  EstimatorParams& p = config.estimator;
  Reader top(name, root, "");
  visit_top_level(p, top);
  top.reject_unknown({"model", "builder", "grid", "stereo"});
  read_section(name, root, "model", p.model);
  read_section(name, root, "builder", p.builder);
  read_section(name, root, "grid", p.grid);
  read_section(name, root, "stereo", config.stereo);
  try {
    p.validate();
    apps::StereoParams stereo;  // the settings must make valid front-end parameters
    config.stereo.apply(stereo);
    stereo.validate();
    config.stereo.below_ground.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(name + ": " + e.what());
  }
  return config;
}

EstimatorParams read_estimator_config(const std::filesystem::path& file) {
  return read_run_config(file).estimator;
}

std::string run_config_yaml(const RunConfig& config) {
  StereoRunSettings stereo = config.stereo;
  std::ostringstream out;
  out << estimator_config_yaml(config.estimator) << "stereo:\n";
  Writer writer(out, "  ");
  visit_fields(stereo, writer);
  return out.str();
}

std::string estimator_config_yaml(const EstimatorParams& params) {
  EstimatorParams p = params;
  std::ostringstream out;
  out << "# undergrowth estimator parameters (read by --config)\n";
  Writer top(out, "");
  visit_top_level(p, top);
  out << "model:\n";
  Writer model(out, "  ");
  visit_fields(p.model, model);
  out << "builder:\n";
  Writer builder(out, "  ");
  visit_fields(p.builder, builder);
  out << "grid:\n";
  Writer grid(out, "  ");
  visit_fields(p.grid, grid);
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
