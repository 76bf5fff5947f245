// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth demo [--out DIR]`: the main job with no input. Simulates the paper-like stubble
// survey, runs the estimator and the baselines, prints the analogues of the paper's Table 1 and
// Table 2 beside the paper's figures, and writes the Figure 5 analogue.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/core.h>

#include "commands.hpp"
#include "dataset/dataset.hpp"
#include "dataset/image_file.hpp"
#include "pipeline.hpp"
#include "progress.hpp"
#include "render/render.hpp"
#include "seed_flag.hpp"
#include "sim/field_simulator.hpp"

namespace undergrowth::cli {
namespace {

struct DemoOptions {
  std::string out = "demo_out";
  std::uint64_t seed = 1;
  std::string scenario = "stubble";
  bool keep_dataset = false;
  bool detrend = false;
};

struct PaperRow {
  const char* method;
  const char* label;
  double me, rmse, p95;  // paper Table 1 [mm]
};
constexpr PaperRow kPaperTable1[] = {{"mean", "Mean", 15.777, 92.379, 171.742},
                                     {"median", "Median", 9.387, 74.783, 94.563},
                                     {"minimum", "Minimum", -78.182, 307.761, 264.296},
                                     {"proposed", "Proposed", -1.504, 30.251, 59.305}};

/// Removes a directory on scope exit unless released.
class TemporaryDirectory {
 public:
  explicit TemporaryDirectory(std::filesystem::path dir) : dir_(std::move(dir)) {}
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  ~TemporaryDirectory() {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return dir_; }

 private:
  std::filesystem::path dir_;
};

/// Table 1: the baselines, the paper's method (its data term) and the default, all scored over
/// one common cell set (metrics.hpp's protocol). `r` is the default's run, `paper` the paper
/// form's on the same dataset (the baselines are the same observations in both).
void print_table1(const PipelineResult& r, const PipelineResult& paper) {
  const Grid<float>& truth = *r.truth;
  const Evaluation e = evaluate(truth, {&r.baselines.mean, &r.baselines.median,
                                        &r.baselines.minimum, &paper.ground, &r.ground});
  fmt::print("\nTable 1 analogue: errors in ground height [mm] over {} cells (paper in brackets)\n",
             e.methods.front().cells);
  fmt::print("{:<28} {:>18} {:>18} {:>18}\n", "method", "ME", "RMSE", "P95");
  for (std::size_t k = 0; k < 4; ++k) {
    const PaperRow& p = kPaperTable1[k];
    const ErrorMetrics& m = e.methods[k];
    const char* label = k == 3 ? "Proposed, the paper's form" : p.label;
    fmt::print("{:<28} {:>8.1f} ({:>7.1f}) {:>8.1f} ({:>7.1f}) {:>8.1f} ({:>7.1f})\n", label,
               1000.0 * m.mean_error, p.me, 1000.0 * m.rmse, p.rmse, 1000.0 * m.p95_abs_error,
               p.p95);
  }
  const ErrorMetrics& d = e.methods[4];
  fmt::print("{:<28} {:>8.1f} {:>9} {:>8.1f} {:>9} {:>8.1f} {:>9}\n", "Proposed, default",
             1000.0 * d.mean_error, "", 1000.0 * d.rmse, "", 1000.0 * d.p95_abs_error, "");
  const ErrorMetrics& median = e.methods[1];
  for (const std::size_t k : {std::size_t{3}, std::size_t{4}}) {
    const ErrorMetrics& m = e.methods[k];
    fmt::print(
        "{} vs median: RMSE {:+.0f} %, P95 {:+.0f} %, |ME| {:+.0f} % (paper: -60 %, -37 %, "
        "-84 %)\n",
        k == 3 ? "paper's form" : "default", 100.0 * (m.rmse / median.rmse - 1.0),
        100.0 * (m.p95_abs_error / median.p95_abs_error - 1.0),
        100.0 * (std::abs(m.mean_error) / std::abs(median.mean_error) - 1.0));
  }
}

void print_tables(const PipelineResult& r,
                  const PipelineResult& paper,
                  double simulate_s,
                  double run_s) {
  print_table1(r, paper);

  struct Stage {
    const char* name;
    double UpdateTiming::*field;
    double paper;
  };
  const Stage stages[] = {{"Model construction", &UpdateTiming::model_construction_ms, 37.4},
                          {"Histogram construction", &UpdateTiming::histogram_ms, 16.2},
                          {"New sample initialisation", &UpdateTiming::initialisation_ms, 9.8},
                          {"Resampling", &UpdateTiming::resampling_ms, 86.7},
                          {"Other", &UpdateTiming::other_ms, 76.8},
                          {"Total", &UpdateTiming::total_ms, 226.9}};
  fmt::print(
      "\nTable 2 analogue: time per update [ms] over {} updates of the default, one core (paper: "
      "i7-2640M, one core, incl. ROS overheads)\n",
      r.timings.size());
  fmt::print("{:<27} {:>9} {:>9} {:>9}\n", "step", "median", "mean", "paper");
  for (const Stage& s : stages) {
    const StageStats st = stage_stats(r.timings, s.field);
    fmt::print("{:<27} {:>9.2f} {:>9.2f} {:>9.1f}\n", s.name, st.median, st.mean, s.paper);
  }
  fmt::print("\nsimulation {:.1f} s, estimation {:.1f} s (both forms); {} frames, {} points\n",
             simulate_s, run_s, r.frames, r.points);
}

/// Figure 5 analogue: truth, each method's map, and its error over the cells the metrics score.
cv::Mat figure5(const PipelineResult& r, bool detrend) {
  const Grid<float>& truth = *r.truth;
  std::vector<render::Panel> maps{{"Mean", r.baselines.mean},
                                  {"Median", r.baselines.median},
                                  {"Minimum", r.baselines.minimum},
                                  {"Proposed", r.ground}};
  std::vector<render::Panel> errors;
  for (const render::Panel& m : maps) {
    errors.push_back({m.title + " error", error_map(m.grid, truth, r.evaluated_cells)});
  }
  render::Figure5Options options;
  options.title =
      "Ground height under wheat stubble: truth, estimates, and errors (estimate - truth)";
  options.detrend = detrend;
  return render::compose_figure5(truth, maps, errors, options);
}

void demo(const DemoOptions& o) {
  using Clock = std::chrono::steady_clock;
  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out);
  const sim::ScenarioParams scenario = sim::scenario(o.scenario);

  const std::filesystem::path dataset_dir =
      o.keep_dataset ? out / "dataset"
                     : std::filesystem::temp_directory_path() /
                           fmt::format("undergrowth-demo-{}-{}", o.seed,
                                       Clock::now().time_since_epoch().count());
  if (o.keep_dataset && std::filesystem::exists(dataset_dir)) {
    throw std::runtime_error(dataset_dir.string() +
                             ": already exists; remove it or choose another --out");
  }
  TemporaryDirectory temporary(o.keep_dataset ? std::filesystem::path() : dataset_dir);

  const Clock::time_point t0 = Clock::now();
  ProgressReporter sim_progress("demo: simulating");
  sim::SimulationOptions sim_options;
  sim_options.progress = [&](std::size_t done, std::size_t total) {
    sim_progress.update(done, total);
  };
  sim::simulate_dataset(dataset_dir, scenario, o.seed, sim_options);
  const double simulate_s = std::chrono::duration<double>(Clock::now() - t0).count();

  const Clock::time_point t1 = Clock::now();
  const apps::Dataset dataset = apps::Dataset::open(dataset_dir);
  PipelineOptions options;
  options.params.grid.seed = o.seed;
  ProgressReporter run_progress("demo: estimating");
  options.progress = [&](std::size_t done, std::size_t total) {
    run_progress.update(done, total);
  };
  const PipelineResult result = run_pipeline(dataset, options);
  PipelineOptions paper_options = options;
  paper_options.params.use_paper_form();
  ProgressReporter paper_progress("demo: estimating (the paper's form)");
  paper_options.progress = [&](std::size_t done, std::size_t total) {
    paper_progress.update(done, total);
  };
  const PipelineResult paper = run_pipeline(dataset, paper_options);
  const double run_s = std::chrono::duration<double>(Clock::now() - t1).count();

  write_run_outputs(out / "run", result);
  apps::write_png_atomically(out / "figure5.png", figure5(result, o.detrend));
  print_tables(result, paper, simulate_s, run_s);
  fmt::print("wrote {} (Figure 5 analogue) and the run's rasters in {}\n",
             (out / "figure5.png").string(), (out / "run").string());
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "Simulate a stubble field, run the estimator and the baselines, print the paper's "
      "Table 1 and 2 analogues, write the Figure 5 analogue");
  cmd->add_option("--out,-o", o->out, "Output folder")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Simulation and sampler seed")
      ->transform(seed_flag())
      ->capture_default_str();
  cmd->add_option("--scenario", o->scenario, "Simulated scenario (" + sim::scenario_list() + ")")
      ->capture_default_str();
  cmd->add_flag("--keep-dataset", o->keep_dataset, "Keep the simulated dataset in OUT/dataset");
  cmd->add_flag("--detrend", o->detrend,
                "Show maps relative to a fitted second-order surface (as the paper's Figure 5)");
  cmd->callback([o]() { demo(*o); });
}

}  // namespace undergrowth::cli
