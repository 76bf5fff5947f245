// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/evaluate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/core.h>

#include "cli/config.hpp"
#include "cli/pipeline.hpp"
#include "cli/run_reports.hpp"
#include "dataset/dataset.hpp"
#include "dataset/json_writer.hpp"
#include "experiments/evaluation_targets.hpp"
#include "sim/field_simulator.hpp"
#include "undergrowth/params_fields.hpp"

namespace undergrowth::experiments {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string weighting_name(DataWeighting w) {
  for (const auto& [name, value] : kDataWeightingNames) {
    if (value == w) return name;
  }
  return "unknown";
}

/// Observed truth cells with an estimate in `ground`, over observed truth cells.
double coverage(const Grid<float>& ground,
                const Grid<float>& count,
                const Grid<float>& truth,
                std::size_t& observed) {
  std::size_t estimated = 0;
  observed = 0;
  for (std::size_t i = 0; i < truth.data.size(); ++i) {
    if (!std::isfinite(truth.data[i]) || !(count.data[i] >= 1.0F)) continue;
    ++observed;
    if (std::isfinite(ground.data[i])) ++estimated;
  }
  return observed == 0 ? std::numeric_limits<double>::quiet_NaN()
                       : static_cast<double>(estimated) / static_cast<double>(observed);
}

RunScore score(const cli::PipelineResult& proposed, const cli::PipelineResult& normalised) {
  if (!proposed.truth) throw std::runtime_error("evaluate: the simulated dataset has no truth");
  const Grid<float>& truth = *proposed.truth;
  const BaselineMaps& b = proposed.baselines;
  const std::vector<const Grid<float>*> maps{
      &proposed.ground, &normalised.ground, &b.mean, &b.median, &b.minimum, &b.q10, &b.q25};
  const Evaluation e = evaluate(truth, maps);
  RunScore s;
  const std::vector<std::string>& names = evaluation_methods();
  for (std::size_t m = 0; m < names.size(); ++m) s.metrics[names[m]] = e.methods[m];
  s.cells = e.methods.front().cells;
  s.coverage["proposed"] = coverage(proposed.ground, b.count, truth, s.observed_truth_cells);
  s.coverage["normalised"] = coverage(normalised.ground, b.count, truth, s.observed_truth_cells);
  s.calibration = proposed.calibration;
  s.frames = proposed.frames;
  s.points = proposed.points;
  return s;
}

double median_of(const std::vector<RunScore>& runs,
                 const std::string& method,
                 double ErrorMetrics::*field) {
  std::vector<double> v;
  v.reserve(runs.size());
  for (const RunScore& r : runs) v.push_back(r.metrics.at(method).*field);
  return median(std::move(v));
}

void write_metrics(apps::JsonWriter& json, double me, double rmse, double p95) {
  json.key("me_mm").value(1000.0 * me);
  json.key("rmse_mm").value(1000.0 * rmse);
  json.key("p95_mm").value(1000.0 * p95);
}

}  // namespace

std::string pose_error_name(PoseError e) {
  switch (e) {
    case PoseError::kScenario:
      return "scenario";
    case PoseError::kOff:
      return "off";
    case PoseError::kDrift:
      return "drift";
  }
  return "scenario";
}

PoseError parse_pose_error(const std::string& name) {
  for (const PoseError e : {PoseError::kScenario, PoseError::kOff, PoseError::kDrift}) {
    if (pose_error_name(e) == name) return e;
  }
  throw std::runtime_error("evaluate: unknown pose error '" + name +
                           "' (known: scenario, off, drift)");
}

std::vector<std::string> standard_scenarios() {
  std::vector<std::string> names = sim::scenario_names();
  names.erase(std::remove(names.begin(), names.end(), "lawn"), names.end());
  return names;
}

EvaluationOptions quick_options() {
  EvaluationOptions o;
  // Stubble (the paper's scene), bare ground, and the slope, whose local frame is far from the
  // world's in z (so a map left in the wrong frame shows).
  o.scenarios = {"stubble", "bare", "slope"};
  o.seeds = {1, 2};
  o.max_frames = 64;  // the first 16 m pass of the survey
  return o;
}

ScenarioSummary summarise_scenario(const std::string& scenario, std::vector<RunScore> runs) {
  if (runs.empty()) throw std::runtime_error("evaluate: scenario '" + scenario + "' has no runs");
  for (const RunScore& r : runs) {
    for (const std::string& m : evaluation_methods()) {
      if (r.metrics.count(m) == 0) {
        throw std::runtime_error(
            fmt::format("evaluate: scenario '{}' seed {} lacks method '{}'", scenario, r.seed, m));
      }
    }
  }
  ScenarioSummary s;
  s.scenario = scenario;
  s.runs = std::move(runs);
  for (const std::string& m : evaluation_methods()) {
    MethodSummary ms;
    ms.mean_error = median_of(s.runs, m, &ErrorMetrics::mean_error);
    ms.rmse = median_of(s.runs, m, &ErrorMetrics::rmse);
    ms.p95_abs_error = median_of(s.runs, m, &ErrorMetrics::p95_abs_error);
    s.methods[m] = ms;
  }
  const auto best_of = [&](const std::vector<std::string>& names) {
    std::string best = names.front();
    for (const std::string& n : names) {
      if (s.methods.at(n).rmse < s.methods.at(best).rmse) best = n;
    }
    return best;
  };
  s.best_baseline = best_of(evaluation_baselines());
  std::vector<std::string> reference = evaluation_baselines();
  reference.emplace_back("normalised");
  s.best_reference = best_of(reference);
  const double best_rmse = s.methods.at(s.best_baseline).rmse;
  for (auto& [name, ms] : s.methods) ms.ratio_to_best_baseline = ms.rmse / best_rmse;
  s.proposed_ratio_to_best_reference =
      s.methods.at("proposed").rmse / s.methods.at(s.best_reference).rmse;
  for (const std::string& e : evaluation_estimators()) {
    std::vector<double> v;
    for (const RunScore& r : s.runs) v.push_back(r.coverage.count(e) ? r.coverage.at(e) : 0.0);
    s.coverage[e] = median(std::move(v));
  }
  for (const char* state : {"measured", "bridged"}) {
    std::vector<double> cells, within, z;
    for (const RunScore& r : s.runs) {
      const auto it = r.calibration.find(state);
      if (it == r.calibration.end() || it->second.cells == 0) continue;
      cells.push_back(static_cast<double>(it->second.cells));
      within.push_back(it->second.within_two_std);
      z.push_back(it->second.median_abs_z);
    }
    Calibration c;
    if (!cells.empty()) {
      c.cells = static_cast<std::size_t>(median(std::move(cells)));
      c.within_two_std = median(std::move(within));
      c.median_abs_z = median(std::move(z));
    }
    s.calibration[state] = c;
  }
  return s;
}

EvaluationReport run_evaluation(const EvaluationOptions& options) {
  const Clock::time_point t0 = Clock::now();
  const std::vector<std::string> scenarios =
      options.scenarios.empty() ? standard_scenarios() : options.scenarios;
  std::vector<std::uint64_t> seeds = options.seeds;
  if (seeds.empty()) seeds = {1, 2, 3};
  if (options.threads < 1) throw std::runtime_error("evaluate: threads must be >= 1");
  if (options.max_frames == 0) throw std::runtime_error("evaluate: frames must be > 0");
  if (options.work_dir.empty() || !std::filesystem::is_directory(options.work_dir)) {
    throw std::runtime_error("evaluate: work folder '" + options.work_dir.string() +
                             "' does not exist");
  }
  if (options.sensor != "stereo" && options.sensor != "lidar") {
    throw std::runtime_error("evaluate: unknown sensor '" + options.sensor +
                             "' (known: stereo, lidar)");
  }
  // Every name first, so a typo fails before minutes of simulation.
  std::vector<sim::ScenarioParams> params;
  for (const std::string& name : scenarios) {
    if (std::count(scenarios.begin(), scenarios.end(), name) > 1) {
      throw std::runtime_error("evaluate: scenario '" + name +
                               "' is listed more than once in --scenarios");
    }
    try {
      params.push_back(sim::scenario(name));
      if (options.sensor == "lidar") params.back().sensor = sim::SensorModel::kLidar;
      sim::PoseNoiseParams& noise = params.back().pose_noise;
      if (options.pose_error == PoseError::kOff) {
        noise = sim::PoseNoiseParams{};
      } else if (options.pose_error == PoseError::kDrift) {
        noise.translation_drift = 0.01;
        noise.height_drift = 0.003;
        noise.yaw_drift = 0.0003;
      }
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("evaluate: ") + e.what());
    }
  }

  const EstimatorParams& defaults = options.proposed;
  EvaluationReport report;
  report.seeds = seeds;
  report.max_frames = options.max_frames;
  report.pose_error = options.pose_error;
  report.sensor = options.sensor;
  report.default_weighting = weighting_name(defaults.grid.weighting);
  EstimatorParams paper_form;
  paper_form.use_paper_form();
  // The proposed configuration is the paper's form (then its two rows are the same runs).
  report.default_is_normalised =
      cli::estimator_config_yaml(defaults) == cli::estimator_config_yaml(paper_form);
  report.custom_config =
      cli::estimator_config_yaml(defaults) != cli::estimator_config_yaml(EstimatorParams{});

  const auto say = [&](const std::string& line) {
    if (options.progress) options.progress(line);
  };
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    std::vector<RunScore> runs;
    for (const std::uint64_t seed : seeds) {
      const std::string label = fmt::format("{} seed {}", scenarios[k], seed);
      const std::filesystem::path dir =
          options.work_dir / fmt::format("{}-seed{}", scenarios[k], seed);
      const std::filesystem::path dataset_dir = dir / "dataset";
      if (std::filesystem::exists(dir)) {
        throw std::runtime_error("evaluate: " + dir.string() + " already exists");
      }
      std::filesystem::create_directories(dir);
      try {
        say(label + ": simulating");
        const Clock::time_point ts = Clock::now();
        sim::SimulationOptions sim_options;
        sim_options.max_frames = options.max_frames;
        sim_options.threads = options.threads;
        sim::simulate_dataset(dataset_dir, params[k], seed, sim_options);
        const double simulate_s = seconds_since(ts);

        const Clock::time_point tr = Clock::now();
        const apps::Dataset dataset = apps::Dataset::open(dataset_dir);
        cli::PipelineOptions run_options;
        run_options.params = defaults;
        run_options.params.grid.seed = seed;
        run_options.params.grid.threads = options.threads;
        say(label + ": estimating (default configuration)");
        const cli::PipelineResult proposed = cli::run_pipeline(dataset, run_options);
        run_options.params = paper_form;
        run_options.params.grid.seed = seed;
        run_options.params.grid.threads = options.threads;
        say(label +
            ": estimating (the paper's form: grid.weighting normalised, builder.relief_cap 0)");
        const cli::PipelineResult normalised = cli::run_pipeline(dataset, run_options);
        const double run_s = seconds_since(tr);

        RunScore s = score(proposed, normalised);
        s.seed = seed;
        s.simulate_s = simulate_s;
        s.run_s = run_s;
        runs.push_back(std::move(s));
        if (options.keep) {
          cli::write_run_outputs(dir / "run", proposed);
          cli::write_run_outputs(dir / "run_normalised", normalised);
        }
      } catch (const std::exception& e) {
        throw std::runtime_error(fmt::format("evaluate: {}: {}", label, e.what()));
      }
      if (!options.keep) {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
      }
    }
    report.scenarios.push_back(summarise_scenario(scenarios[k], std::move(runs)));
    report.scenarios.back().vegetated = params[k].vegetation.any();
  }
  report.seconds = seconds_since(t0);
  return report;
}

std::string evaluation_json(const EvaluationReport& report) {
  apps::JsonWriter json;
  json.begin_object();
  json.key("seeds").begin_array();
  for (const std::uint64_t s : report.seeds) json.value(s);
  json.end_array();
  json.key("frames").value(static_cast<long long>(report.max_frames));
  json.key("pose_error").value(pose_error_name(report.pose_error));
  json.key("sensor").value(report.sensor);
  json.key("default_weighting").value(report.default_weighting);
  json.key("default_is_normalised").value(report.default_is_normalised);
  json.key("custom_config").value(report.custom_config);
  json.key("seconds").value(report.seconds);
  json.key("methods").begin_array();
  for (const std::string& m : evaluation_methods()) json.value(m);
  json.end_array();
  json.key("baselines").begin_array();
  for (const std::string& m : evaluation_baselines()) json.value(m);
  json.end_array();
  json.key("scenarios").begin_array();
  for (const ScenarioSummary& s : report.scenarios) {
    json.begin_object();
    json.key("name").value(s.scenario);
    json.key("vegetated").value(s.vegetated);
    json.key("best_baseline").value(s.best_baseline);
    json.key("best_reference").value(s.best_reference);
    json.key("proposed_ratio_to_best_reference").value(s.proposed_ratio_to_best_reference);
    json.key("coverage").begin_object();
    for (const auto& [name, c] : s.coverage) json.key(name).value(c);
    json.end_object();
    cli::write_calibration(json, s.calibration);
    json.key("methods").begin_object();
    for (const std::string& m : evaluation_methods()) {
      const MethodSummary& ms = s.methods.at(m);
      json.key(m).begin_object();
      write_metrics(json, ms.mean_error, ms.rmse, ms.p95_abs_error);
      json.key("ratio_to_best_baseline").value(ms.ratio_to_best_baseline);
      json.end_object();
    }
    json.end_object();
    json.key("targets").begin_array();
    for (const TargetCheck& t : check_targets(s)) {
      json.begin_object();
      json.key("target").value(t.target);
      json.key("value").value(t.value);
      json.key("low").value(t.low);
      json.key("high").value(t.high);
      json.key("measurable").value(t.measurable);
      json.key("met").value(t.met);
      json.end_object();
    }
    json.end_array();
    json.key("runs").begin_array();
    for (const RunScore& r : s.runs) {
      json.begin_object();
      json.key("seed").value(r.seed);
      json.key("frames").value(r.frames);
      json.key("points").value(r.points);
      json.key("cells").value(r.cells);
      json.key("observed_truth_cells").value(r.observed_truth_cells);
      json.key("simulate_s").value(r.simulate_s);
      json.key("run_s").value(r.run_s);
      json.key("coverage").begin_object();
      for (const auto& [name, c] : r.coverage) json.key(name).value(c);
      json.end_object();
      json.key("methods").begin_object();
      for (const std::string& m : evaluation_methods()) {
        const ErrorMetrics& em = r.metrics.at(m);
        json.key(m).begin_object();
        write_metrics(json, em.mean_error, em.rmse, em.p95_abs_error);
        json.end_object();
      }
      json.end_object();
      json.end_object();
    }
    json.end_array();
    json.end_object();
  }
  json.end_array();
  json.end_object();
  return json.str();
}

}  // namespace undergrowth::experiments
