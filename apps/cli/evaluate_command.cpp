// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth evaluate [--quick] [--seeds N] [--scenarios a,b] [--frames N] [--json FILE]
// [--threads N] [--out DIR]`: the accuracy benchmark over the scenario matrix
// (apps/experiments/evaluate.hpp, docs/evaluate.md). Parses the flags, makes one call and prints
// one table per scenario.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/core.h>

#include "commands.hpp"
#include "config.hpp"
#include "dataset/atomic_file.hpp"
#include "experiments/evaluate.hpp"
#include "experiments/evaluation_targets.hpp"

namespace undergrowth::cli {
namespace {

struct EvaluateFlags {
  bool quick = false;
  std::optional<int> seeds;
  std::vector<std::string> scenarios;
  std::optional<long> frames;
  std::string json;
  int threads = 2;
  std::string pose_error = "scenario";
  std::string sensor = "stereo";
  std::string out;
  std::string config;
};

/// Removes a folder on scope exit (the default work folder).
class ScratchFolder {
 public:
  explicit ScratchFolder(std::filesystem::path dir) : dir_(std::move(dir)) {}
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  ~ScratchFolder() {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }

 private:
  std::filesystem::path dir_;
};

void print_scenario(const experiments::ScenarioSummary& s,
                    bool default_is_normalised,
                    const std::string& default_weighting) {
  const std::size_t cells = s.runs.front().cells;
  fmt::print(
      "\n{}: ground-height errors [mm], medians over {} seed{} ({} frames, {} cells for "
      "seed {})\n",
      s.scenario, s.runs.size(), s.runs.size() == 1 ? "" : "s", s.runs.front().frames, cells,
      s.runs.front().seed);
  fmt::print("{:<34} {:>8} {:>8} {:>8} {:>10}\n", "method", "ME", "RMSE", "P95", "RMSE/best");
  for (const std::string& m : experiments::evaluation_methods()) {
    const experiments::MethodSummary& ms = s.methods.at(m);
    std::string label = m;
    if (m == "proposed") {
      label = default_is_normalised ? "proposed (paper's form)"
                                    : "proposed (" + default_weighting + ")";
    } else if (m == "normalised") {
      label = "normalised (paper's form)";
    }
    if (m == s.best_baseline) label += " *";
    fmt::print("{:<34} {:>8.1f} {:>8.1f} {:>8.1f} {:>10.2f}\n", label, 1000.0 * ms.mean_error,
               1000.0 * ms.rmse, 1000.0 * ms.p95_abs_error, ms.ratio_to_best_baseline);
  }
  fmt::print(
      "* best per-cell baseline: {}; proposed RMSE / best of baselines and normalised ({}): "
      "{:.2f}\n",
      s.best_baseline, s.best_reference, s.proposed_ratio_to_best_reference);
  fmt::print("observed truth cells with an estimate: proposed {:.1f} %, normalised {:.1f} %\n",
             100.0 * s.coverage.at("proposed"), 100.0 * s.coverage.at("normalised"));
  for (const auto& [state, c] : s.calibration) {
    if (c.cells == 0) continue;
    fmt::print(
        "proposed std, {} cells ({}): {:.1f} % of errors within +-2 std, median "
        "|error|/std {:.2f}\n",
        state, c.cells, 100.0 * c.within_two_std, c.median_abs_z);
  }
}

/// The accuracy targets (experiments/evaluation_targets.hpp), one line each, and a count.
void print_targets(const std::vector<experiments::ScenarioSummary>& scenarios) {
  fmt::print("\nTargets (docs/evaluate.md), on these medians over seeds:\n");
  fmt::print("{:<10} {:<42} {:>8} {:>14} {:>8}\n", "scenario", "target", "value", "limit",
             "verdict");
  std::size_t met = 0;
  std::size_t measured = 0;
  for (const experiments::ScenarioSummary& s : scenarios) {
    for (const experiments::TargetCheck& t : experiments::check_targets(s)) {
      const std::string limit = t.low <= 0.0 ? fmt::format("<= {:g}", t.high)
                                             : fmt::format("{:g} .. {:g}", t.low, t.high);
      const std::string verdict = !t.measurable ? "n/a" : (t.met ? "met" : "MISSED");
      const std::string value = t.measurable ? fmt::format("{:.3f}", t.value) : "-";
      fmt::print("{:<10} {:<42} {:>8} {:>14} {:>8}\n", t.scenario, t.target, value, limit, verdict);
      measured += t.measurable ? 1U : 0U;
      met += t.met ? 1U : 0U;
    }
  }
  fmt::print("{} of {} targets met (n/a: fewer than {} cells of that state)\n", met, measured,
             experiments::kMinCalibrationCells);
}

void evaluate_command(const EvaluateFlags& f) {
  experiments::EvaluationOptions o =
      f.quick ? experiments::quick_options() : experiments::EvaluationOptions{};
  if (f.seeds) {
    o.seeds.resize(static_cast<std::size_t>(*f.seeds));
    std::iota(o.seeds.begin(), o.seeds.end(), std::uint64_t{1});
  }
  if (!f.scenarios.empty()) o.scenarios = f.scenarios;
  if (f.frames) o.max_frames = *f.frames;
  o.threads = f.threads;
  o.pose_error = experiments::parse_pose_error(f.pose_error);
  o.sensor = f.sensor;
  if (!f.config.empty()) o.proposed = read_estimator_config(f.config);

  std::filesystem::path work;
  std::optional<ScratchFolder> scratch;
  if (f.out.empty()) {
    work = std::filesystem::temp_directory_path() /
           fmt::format("undergrowth-evaluate-{}",
                       std::chrono::steady_clock::now().time_since_epoch().count());
    std::filesystem::create_directories(work);
    scratch.emplace(work);
  } else {
    work = f.out;
    std::filesystem::create_directories(work);
    o.keep = true;
  }
  o.work_dir = work;
  o.progress = [](const std::string& line) {
    fmt::print(stderr, "evaluate: {}\n", line);
  };

  const experiments::EvaluationReport report = experiments::run_evaluation(o);
  fmt::print(
      "undergrowth evaluate: {} scenario{} x {} seed{}, sensor {}, pose error {}, default "
      "grid.weighting: {}{}\n",
      report.scenarios.size(), report.scenarios.size() == 1 ? "" : "s", report.seeds.size(),
      report.seeds.size() == 1 ? "" : "s", report.sensor,
      experiments::pose_error_name(report.pose_error), report.default_weighting,
      report.default_is_normalised && !report.custom_config
          ? " (the paper's form: its own row is the same run)"
          : "");
  if (report.custom_config) fmt::print("proposed: the configuration of {}\n", f.config);
  for (const experiments::ScenarioSummary& s : report.scenarios) {
    print_scenario(s, report.default_is_normalised, report.default_weighting);
  }
  print_targets(report.scenarios);
  fmt::print("\n{:.1f} s in all\n", report.seconds);
  if (!f.json.empty()) {
    apps::write_text_atomically(f.json, experiments::evaluation_json(report));
    fmt::print("wrote {}\n", f.json);
  }
  if (!f.out.empty()) fmt::print("datasets and run outputs kept in {}\n", f.out);
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto f = std::make_shared<EvaluateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate",
      "Accuracy benchmark: simulate every scenario at several seeds, run the estimator (default "
      "and the paper's normalised form), score it against the per-cell baselines and check "
      "the accuracy targets");
  cmd->add_flag("--quick", f->quick,
                "Small matrix for tests: stubble, bare and slope, 2 seeds, the first 64 frames");
  cmd->add_option("--seeds", f->seeds, "Seeds 1..N (default 3; --quick: 2)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option(
         "--scenarios", f->scenarios,
         "Comma-separated scenario names (default: the standard matrix, every scenario but lawn)")
      ->delimiter(',');
  cmd->add_option("--frames", f->frames, "Simulate at most N frames of each survey (default: all)")
      ->check(CLI::Range(1L, 1000000L));
  cmd->add_option("--json", f->json, "Also write the tables as JSON to FILE");
  cmd->add_option("--threads", f->threads,
                  "Simulation and sampler threads (results do not "
                  "depend on it)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_option("--pose-error", f->pose_error,
                  "Error on the poses the estimator reads: scenario (0.1 deg attitude jitter), "
                  "off (exact) or drift (jitter + odometry-like random walks)")
      ->check(CLI::IsMember({"scenario", "off", "drift"}))
      ->capture_default_str();
  cmd->add_option("--sensor", f->sensor,
                  "stereo (the paper's rig and its error model) or lidar (independent returns, "
                  "range noise, some from inside the canopy)")
      ->check(CLI::IsMember({"stereo", "lidar"}))
      ->capture_default_str();
  cmd->add_option("--config", f->config,
                  "The proposed row's configuration (YAML, as `run --config`; default: the "
                  "defaults)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", f->out,
                  "Keep the simulated datasets and run outputs in DIR (default: a temporary "
                  "folder, removed at the end)");
  cmd->callback([f]() { evaluate_command(*f); });
}

}  // namespace undergrowth::cli
