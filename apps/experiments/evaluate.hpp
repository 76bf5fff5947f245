// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The accuracy benchmark behind `undergrowth evaluate` (docs/evaluate.md): a matrix of simulated
/// scenarios x seeds. For each cell of the matrix: simulate the survey (sim::simulate_dataset, as
/// `simulate`), run the online pipeline (cli::run_pipeline, as `run`) with the default
/// EstimatorParams and the seed, run it again in the paper's form
/// (EstimatorParams::use_paper_form(): `grid.weighting: normalised`, `canopy_rise: 0`,
/// `builder.relief_cap: 0`), and score every method on one common cell set (metrics.hpp's protocol:
/// cells with ground truth, observed at least once, every method finite there). Methods: "proposed"
/// (the default configuration), "normalised" (the paper's form), and the per-cell baselines of the
/// same observations, "mean", "median", "minimum", "q10", "q25" (baselines.hpp).
///
/// Statistics per scenario (summarise_scenario()): for each method the median over seeds of ME,
/// RMSE and P95; the best baseline is the per-cell baseline with the smallest median RMSE, and each
/// method's ratio is its median RMSE over that one's. Errors are in metres here (the command and
/// the JSON print mm). The library never prints; progress goes to a callback.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "undergrowth/metrics.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::experiments {

/// Method names, in table order.
inline const std::vector<std::string>& evaluation_methods() {
  static const std::vector<std::string> methods{"proposed", "normalised", "mean", "median",
                                                "minimum",  "q10",        "q25"};
  return methods;
}
/// The per-cell baselines (the statistics of each cell's observed heights), a subset of the above.
inline const std::vector<std::string>& evaluation_baselines() {
  static const std::vector<std::string> baselines{"mean", "median", "minimum", "q10", "q25"};
  return baselines;
}
/// The estimator's runs (they may leave an observed cell without an estimate).
inline const std::vector<std::string>& evaluation_estimators() {
  static const std::vector<std::string> estimators{"proposed", "normalised"};
  return estimators;
}

/// Error on the poses the pipeline reads (the sensor always sees from the true pose;
/// sim::PoseNoiseParams).
enum class PoseError {
  kScenario,  ///< As the scenario defines it: 0.1 deg per-frame attitude jitter (rig vibration).
  kOff,       ///< Exact poses.
  /// The jitter plus visual-odometry-like random walks over the distance driven: 0.01 m/sqrt(m)
  /// horizontal, 0.003 m/sqrt(m) vertical, 0.3 mrad/sqrt(m) heading (after a 100 m survey about
  /// 0.1 m, 0.03 m and 0.17 deg: a good VO or wheel-IMU odometry without GNSS).
  kDrift,
};
/// "scenario", "off", "drift"; and back (@throws std::runtime_error for another name).
[[nodiscard]] std::string pose_error_name(PoseError e);
[[nodiscard]] PoseError parse_pose_error(const std::string& name);

struct EvaluationOptions {
  std::vector<std::string> scenarios;  ///< sim::scenario() names; empty: the standard matrix.
  std::vector<std::uint64_t> seeds;    ///< Simulation and sampler seeds; empty: 1, 2, 3.
  long max_frames = -1;                ///< Frames of each survey (from its start); < 0: all.
  int threads = 2;                     ///< Simulation and sampler worker threads (>= 1).
  PoseError pose_error = PoseError::kScenario;  ///< See PoseError.
  /// "stereo" (the paper's rig and its error model) or "lidar" (sim::LidarNoiseParams: a
  /// lidar-like sensor on the same mount).
  std::string sensor = "stereo";
  /// The proposed configuration (`--config`); grid.seed and grid.threads are set per run.
  EstimatorParams proposed;
  std::filesystem::path work_dir;  ///< Existing folder; each run writes under it.
  /// true: keep each run's dataset (work_dir/<scenario>-seed<k>/dataset) and write the two runs'
  /// outputs beside it (run/, run_normalised/, as `run --out`); false: each dataset is removed
  /// as soon as it is scored, and no outputs are written.
  bool keep = false;
  /// Called before each step with a line such as "stubble seed 2: simulating"; may be empty.
  std::function<void(const std::string&)> progress;
};

/// The standard matrix's scenarios: the simulator's named scenarios but "lawn", which joined
/// later and is run on request (`--scenarios lawn`), so that the matrix's figures stay
/// comparable with those measured before it.
[[nodiscard]] std::vector<std::string> standard_scenarios();

/// The `--quick` matrix: small enough for ctest (stubble, bare and slope, two seeds, the first
/// 64 frames: the first 16 m pass).
[[nodiscard]] EvaluationOptions quick_options();

/// One scenario x seed.
struct RunScore {
  std::uint64_t seed = 0;
  std::size_t frames = 0;
  std::size_t points = 0;
  std::map<std::string, ErrorMetrics> metrics;  ///< Every method, over one common cell set [m].
  std::size_t cells = 0;                        ///< That set's size.
  std::size_t observed_truth_cells = 0;         ///< Cells with truth and >= 1 observation.
  /// Per estimator: observed truth cells with an estimate / observed_truth_cells.
  std::map<std::string, double> coverage;
  /// The proposed run's std calibration over the truth cells of each state ("measured",
  /// "bridged"; cli::PipelineResult::calibration).
  std::map<std::string, Calibration> calibration;
  double simulate_s = 0.0;  ///< Wall time [s].
  double run_s = 0.0;       ///< Both pipeline runs, wall time [s].
};

/// Medians over seeds of one method.
struct MethodSummary {
  double mean_error = 0.0;  ///< [m]
  double rmse = 0.0;
  double p95_abs_error = 0.0;
  double ratio_to_best_baseline = 0.0;  ///< rmse / the best baseline's rmse.
};

struct ScenarioSummary {
  std::string scenario;
  bool vegetated = true;  ///< The scenario's field has vegetation (false: bare ground).
  std::vector<RunScore> runs;
  std::map<std::string, MethodSummary> methods;
  std::string best_baseline;  ///< Smallest median RMSE among evaluation_baselines().
  /// Smallest median RMSE among the baselines and "normalised" (the reference set for the
  /// proposed method), and proposed's RMSE over it.
  std::string best_reference;
  double proposed_ratio_to_best_reference = 0.0;
  std::map<std::string, double> coverage;  ///< Per estimator, median over seeds.
  /// Per state of the proposed run, medians over seeds (cells: the median cell count).
  std::map<std::string, Calibration> calibration;
};

struct EvaluationReport {
  std::vector<ScenarioSummary> scenarios;
  std::vector<std::uint64_t> seeds;
  long max_frames = -1;
  PoseError pose_error = PoseError::kScenario;
  std::string sensor = "stereo";
  std::string default_weighting;  ///< Config spelling of the proposed grid.weighting.
  /// The proposed configuration is the paper's form (the two rows are then the same runs).
  bool default_is_normalised = false;
  bool custom_config = false;  ///< The proposed configuration is not the default.
  double seconds = 0.0;        ///< Wall time of the whole matrix [s].
};

/// The statistics (see the file comment) of one scenario's runs, each of which must score every
/// method of evaluation_methods().
/// @throws std::runtime_error for no runs or a run missing a method.
[[nodiscard]] ScenarioSummary summarise_scenario(const std::string& scenario,
                                                 std::vector<RunScore> runs);

/// Runs the whole matrix.
/// @throws std::runtime_error for an unknown scenario, no seeds, a missing work_dir or a run that
/// fails (the scenario and seed named).
[[nodiscard]] EvaluationReport run_evaluation(const EvaluationOptions& options);

/// The report as JSON (docs/evaluate.md): errors in mm, NaN as null.
[[nodiscard]] std::string evaluation_json(const EvaluationReport& report);

}  // namespace undergrowth::experiments
