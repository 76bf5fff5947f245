// SPDX-License-Identifier: BSD-3-Clause
// The --config reader, printer and docs against the one field list (undergrowth/params_fields.hpp):
// every member listed, every documented range enforced by validate(), integers never truncated,
// docs/config.md up to date.

#include "config.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include <catch2/catch.hpp>

#include "seed_flag.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/params_fields.hpp"

namespace ug = undergrowth;
using ug::cli::read_run_config;
using ug::cli::RunConfig;

namespace {

// ---- How many members an aggregate has (C++17: the longest brace list it accepts) ----------
struct AnyMember {
  template <class T>
  operator T() const;  // unevaluated only
};
// Probing with fewer initialisers than members is the point: no warning for the ones left out.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
template <class T, class... A>
constexpr auto brace_init_ok(int) -> decltype(T{std::declval<A>()...}, true) {
  return true;
}
#pragma GCC diagnostic pop
template <class T, class... A>
constexpr bool brace_init_ok(...) {
  return false;
}
template <class T, class... A>
constexpr std::size_t member_count() {
  if constexpr (brace_init_ok<T, A..., AnyMember>(0)) {
    return member_count<T, A..., AnyMember>();
  } else {
    return sizeof...(A);
  }
}

template <class Params>
std::size_t listed_fields() {
  Params p;
  std::size_t n = 0;
  visit_fields(p, [&](const ug::ParamField&, auto&) { ++n; });
  return n;
}

std::string write_file(const ug::testing::TempDir& dir,
                       const std::string& name,
                       const std::string& text) {
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

// The message read_run_config() throws for `text`, or "" when it accepts it.
std::string config_error(const std::string& text) {
  ug::testing::TempDir dir;
  const std::string file = write_file(dir, "c.yaml", text);
  try {
    read_run_config(file);
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    REQUIRE(what.rfind(file + ": ", 0) == 0);  // the file's path first
    return what.substr(file.size() + 2);
  }
  return "";
}

RunConfig config_of(const std::string& text) {
  ug::testing::TempDir dir;
  return read_run_config(write_file(dir, "c.yaml", text));
}

// validate()'s message for `p`, or "" when it accepts it.
template <class Params>
std::string validate_error(const Params& p) {
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// For each numeric field of Params with a finite bound: a value just beyond the bound must be
// rejected by validate() naming the field, and the bound itself accepted (unless a cross-field
// limit of the defaults forbids it: `cross`).
template <class Params>
void check_ranges(const std::set<std::string>& cross = {}) {
  std::size_t index = 0;
  for (;; ++index) {
    Params p;
    std::size_t i = 0;
    bool found = false;
    std::string key;
    std::vector<std::pair<double, bool>> probes;  // value, accepted?
    visit_fields(p, [&](const ug::ParamField& f, auto& member) {
      if (i++ != index) return;
      found = true;
      key = f.key;
      using T = std::decay_t<decltype(member)>;
      if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
        constexpr bool integer = std::is_integral_v<T>;
        const double step_lo = integer ? 1.0 : 1e-9 * std::max(1.0, std::abs(f.lo.value));
        const double step_hi = integer ? 1.0 : 1e-9 * std::max(1.0, std::abs(f.hi.value));
        if (std::isfinite(f.lo.value)) {
          const bool below_type = integer && f.lo.value - 1 < std::numeric_limits<T>::lowest();
          if (f.lo.inclusive) {
            probes.push_back({f.lo.value, true});
            if (!below_type) probes.push_back({f.lo.value - step_lo, false});
          } else {
            probes.push_back({f.lo.value, false});
          }
        } else if (!integer && !f.lo.inclusive) {
          probes.push_back({-std::numeric_limits<double>::infinity(), false});
        }
        if (std::isfinite(f.hi.value)) {
          probes.push_back({f.hi.value, f.hi.inclusive});
          if (f.hi.inclusive) probes.push_back({f.hi.value + step_hi, false});
        } else if (!integer) {
          probes.push_back({std::numeric_limits<double>::infinity(), f.hi.inclusive});
        }
        if (!integer) probes.push_back({std::numeric_limits<double>::quiet_NaN(), false});
      } else if constexpr (std::is_same_v<T, ug::Position2>) {
        probes.push_back({f.hi.value, true});
        probes.push_back({f.hi.value * (1 + 1e-9), false});
        probes.push_back({f.lo.value * (1 + 1e-9), false});
        probes.push_back({std::numeric_limits<double>::quiet_NaN(), false});
      }
    });
    if (!found) break;
    for (const auto& probe : probes) {
      const double x = probe.first;  // (a structured binding cannot be captured in C++17)
      const bool ok = probe.second;
      Params q;
      std::size_t j = 0;
      visit_fields(q, [&](const ug::ParamField&, auto& member) {
        using T = std::decay_t<decltype(member)>;
        if (j++ != index) return;
        if constexpr (std::is_same_v<T, ug::Position2>) {
          member.x() = x;
        } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
          member = static_cast<T>(x);
        }
      });
      const std::string error = validate_error(q);
      INFO(key << " = " << x << ": " << error);
      if (ok) {
        if (cross.count(key) == 0) CHECK(error.empty());
      } else {
        CHECK(error.find(key) != std::string::npos);
      }
    }
  }
  CHECK(index > 0);
}

}  // namespace

TEST_CASE("Every member of every parameter struct is in the field list", "[config]") {
  CHECK(member_count<ug::HeightModelParams>() == listed_fields<ug::HeightModelParams>());
  CHECK(member_count<ug::ModelBuilderParams>() == listed_fields<ug::ModelBuilderParams>());
  // GroundGridParams::bin_size is not listed: it follows HeightModelParams::bin_size.
  CHECK(member_count<ug::GroundGridParams>() == listed_fields<ug::GroundGridParams>() + 1);
  CHECK(member_count<ug::SpeedLimiterParams>() == listed_fields<ug::SpeedLimiterParams>());
  CHECK(member_count<ug::cli::StereoRunSettings>() + 2 ==  // below_ground: 3 keys, 1 member
        listed_fields<ug::cli::StereoRunSettings>());
  ug::EstimatorParams est;
  std::size_t sections = 0;
  visit_sections(est, [&](const ug::ParamSection&, auto&) { ++sections; });
  CHECK(member_count<ug::EstimatorParams>() == listed_fields<ug::EstimatorParams>() + sections);

  // Keys are unique within a section.
  std::set<std::string> keys;
  const ug::GroundGridParams grid;
  visit_fields(grid,
               [&](const ug::ParamField& f, const auto&) { CHECK(keys.insert(f.key).second); });
}

TEST_CASE("validate() enforces every documented range and names the field", "[config]") {
  // min_offset at +50 or max_offset at -50 passes the other default (min_offset < max_offset).
  SECTION("model") {
    check_ranges<ug::HeightModelParams>({"min_offset", "max_offset"});
  }
  SECTION("builder") {
    check_ranges<ug::ModelBuilderParams>();
  }
  SECTION("grid") {
    // Radii above 16 cells need bound_quantile 0 (the robust lows are order statistics over
    // (2 r + 1)^2 cells): the cross-field rule is checked below.
    check_ranges<ug::GroundGridParams>({"bound_radius", "bridge_radius"});
    ug::GroundGridParams p;
    p.bridge_radius = ug::GroundGridParams::kMaxRobustRadius;
    p.bound_radius = ug::GroundGridParams::kMaxRobustRadius;
    CHECK(validate_error(p).empty());
    p.bridge_radius = 17;
    CHECK(validate_error(p).find("bound_quantile") != std::string::npos);
    p.bound_quantile = 0.0;
    p.bridge_radius = 1000;
    p.bound_radius = 1000;
    CHECK(validate_error(p).empty());
  }
  SECTION("top level") {
    check_ranges<ug::EstimatorParams>();
  }
  SECTION("speed limiter") {
    check_ranges<ug::SpeedLimiterParams>();
  }
}

TEST_CASE("Limits joining two keys are enforced", "[config]") {
  ug::GroundGridParams g;
  g.cols = 10000;
  g.rows = 4001;
  CHECK(validate_error(g).find("cols * rows") != std::string::npos);
  g.rows = 4000;
  CHECK(validate_error(g).empty());
  ug::HeightModelParams m;
  m.bin_size = 1e-4;  // 15000 bins over the default 1.5 m
  CHECK(validate_error(m).find("10000 bins") != std::string::npos);
  m.bin_size = 1.5e-4;
  CHECK(validate_error(m).empty());
}

TEST_CASE("docs/config.md is what `undergrowth config --markdown` prints", "[config]") {
  std::ifstream in("docs/config.md");
  REQUIRE(in);
  std::stringstream text;
  text << in.rdbuf();
  const std::string generated = ug::cli::config_reference_markdown();
  INFO("regenerate with: undergrowth config --markdown > docs/config.md");
  CHECK(text.str() == generated);
  // Every key of every section is documented.
  ug::EstimatorParams est;
  const auto documented = [&](const ug::ParamField& f, const auto&) {
    CHECK(generated.find("| `" + std::string(f.key) + "` |") != std::string::npos);
  };
  visit_fields(est, documented);
  visit_sections(est,
                 [&](const ug::ParamSection&, const auto& sub) { visit_fields(sub, documented); });
  const ug::cli::StereoRunSettings stereo;
  visit_fields(stereo, documented);
}

TEST_CASE("The printed config reads back to the same parameters", "[config]") {
  RunConfig c = config_of(
      "window_ahead: -2.5\n"
      "grid_anchor: [12.25, -3]\n"
      "builder:\n"
      "  forget_when_stationary: true\n"
      "  stationary_distance: 0.02\n"
      "  forgetting_half_life: .inf\n"
      "  seed: 18446744073709551615\n"
      "grid:\n"
      "  weighting: tempered\n"
      "  seed: 18446744073709551615\n"
      "  rows: 010\n");
  CHECK(c.estimator.window_ahead == -2.5);
  CHECK(c.estimator.grid_anchor == ug::Position2(12.25, -3.0));
  CHECK(c.estimator.builder.forget_when_stationary);
  CHECK(c.estimator.builder.stationary_distance == 0.02);
  CHECK(std::isinf(c.estimator.builder.forgetting_half_life));
  CHECK(c.estimator.builder.seed == std::numeric_limits<std::uint64_t>::max());
  CHECK(c.estimator.grid.seed == std::numeric_limits<std::uint64_t>::max());
  CHECK(c.estimator.grid.rows == 10);  // decimal, not octal
  CHECK(c.estimator.grid.weighting == ug::DataWeighting::kTempered);

  const std::string printed = ug::cli::run_config_yaml(c);
  const RunConfig back = config_of(printed);
  CHECK(ug::cli::run_config_yaml(back) == printed);
  CHECK(back.estimator.grid_anchor == c.estimator.grid_anchor);
  CHECK(std::isinf(back.estimator.builder.forgetting_half_life));
  CHECK(back.estimator.builder.seed == c.estimator.builder.seed);
}

TEST_CASE("model.bin_size can be set from a config file", "[config]") {
  const RunConfig c = config_of("model:\n  bin_size: 0.02\n");
  CHECK(c.estimator.model.bin_size == 0.02);
  CHECK(c.estimator.grid.bin_size == 0.02);
  CHECK_NOTHROW(c.estimator.validate());
}

TEST_CASE("Integers out of their type's or documented range are rejected naming the key",
          "[config]") {
  CHECK(config_error("grid:\n  rows: 4294967297\n")
            .find("grid.rows: expected an integer in "
                  "[1, 100000], got '4294967297'") == 0);
  CHECK(config_error("grid:\n  threads: 4294967298\n").find("grid.threads: expected an integer") ==
        0);
  CHECK(config_error("grid:\n  rows: 0\n").find("grid.rows: expected an integer") == 0);
  CHECK(config_error("grid:\n  rows: 3.5\n").find("grid.rows: expected an integer") == 0);
  CHECK(config_error("grid:\n  rows: 0x10\n").find("grid.rows: expected an integer") == 0);
  CHECK(config_error("grid:\n  seed: -1\n")
            .find("grid.seed: expected an integer in "
                  "[0, 18446744073709551615]") == 0);
  CHECK(config_error("builder:\n  seed: 18446744073709551616\n").find("builder.seed: expected") ==
        0);
  CHECK(config_error("builder:\n  max_points_per_cell: -1\n")
            .find("builder.max_points_per_cell: expected") == 0);
  CHECK(config_error("stereo:\n  border: 99999999999\n").find("stereo.border: expected") == 0);
}

TEST_CASE("Sizes no run could handle are rejected by `config` naming the key", "[config]") {
  CHECK(config_error("grid:\n  horizon_frames: 2000000000\n").find("grid.horizon_frames: ") == 0);
  CHECK(config_error("grid:\n  budget_ms: 1e9\n").find("grid.budget_ms: ") == 0);
  CHECK(config_error("grid:\n  sweeps_per_update: 1000000\n").find("grid.sweeps_per_update: ") ==
        0);
  CHECK(config_error("window_ahead: 1e300\n").find("window_ahead: ") == 0);
  CHECK(config_error("builder:\n  max_tracked_points: 100000000000\n")
            .find("builder.max_tracked_points: ") == 0);
  CHECK(config_error("grid:\n  cols: 10000\n  rows: 10000\n").find("grid: ") == 0);
  CHECK(config_error("grid:\n  cols: 10000\n  rows: 10000\n").find("cols * rows") !=
        std::string::npos);
  CHECK(config_error("model:\n  bin_size: 0.000001\n").find("model: ") == 0);
  CHECK(config_error("grid_anchor: [1e300, 0]\n").find("grid_anchor: ") == 0);
  CHECK(config_error("grid:\n  lambda_g: .nan\n").find("grid.lambda_g: ") == 0);
  CHECK(config_error("grid:\n  sigma_g: .inf\n").find("grid.sigma_g: ") == 0);
}

TEST_CASE("A sequence or mapping where a name or value belongs names the file and the key",
          "[config]") {
  CHECK(config_error("[a, b]: 1\n").find("expected parameter names as keys, got a sequence") == 0);
  CHECK(config_error("grid:\n  ? {a: 1}\n  : 2\n")
            .find("grid: expected parameter names as keys, got a mapping") == 0);
  CHECK(config_error("grid:\n  rows: [1, 2]\n").find("grid.rows: expected an integer") == 0);
  CHECK(config_error("grid:\n  rows: [1, 2]\n").find("got a sequence") != std::string::npos);
  CHECK(config_error("model:\n  bin_size: {a: 1}\n").find("model.bin_size: expected") == 0);
  CHECK(config_error("learn_model: [true]\n").find("learn_model: expected true or false") == 0);
  CHECK(config_error("grid_anchor: 3\n").find("grid_anchor: expected a pair") == 0);
  CHECK(config_error("grid: [1]\n").find("grid: expected a mapping") == 0);
  CHECK(config_error("grid:\n  rows: 5\n  rows: 6\n").find("duplicate key 'grid.rows'") == 0);
}

TEST_CASE("The seed flag takes exactly the integers 0 to UINT64_MAX in decimal", "[config]") {
  using ug::cli::parse_seed;
  CHECK(parse_seed("0") == std::uint64_t{0});
  CHECK(parse_seed("42") == std::uint64_t{42});
  CHECK(parse_seed("010") == std::uint64_t{10});
  CHECK(parse_seed("18446744073709551615") == std::numeric_limits<std::uint64_t>::max());
  CHECK_FALSE(parse_seed("18446744073709551616"));
  CHECK_FALSE(parse_seed("99999999999999999999"));
  CHECK_FALSE(parse_seed("-1"));
  CHECK_FALSE(parse_seed("+1"));
  CHECK_FALSE(parse_seed(""));
  CHECK_FALSE(parse_seed("0x10"));
  CHECK_FALSE(parse_seed("1 "));

  // Through CLI11, as the commands declare it.
  const auto parse = [](const std::string& value) -> std::optional<std::uint64_t> {
    CLI::App app;
    std::uint64_t seed = 1;
    app.add_option("--seed", seed)->transform(ug::cli::seed_flag());
    try {
      app.parse("--seed " + value, false);
    } catch (const CLI::ParseError&) {
      return std::nullopt;
    }
    return seed;
  };
  CHECK(parse("18446744073709551615") == std::numeric_limits<std::uint64_t>::max());
  CHECK(parse("010") == std::uint64_t{10});
  CHECK_FALSE(parse("-1"));
  CHECK_FALSE(parse("99999999999999999999"));
}
