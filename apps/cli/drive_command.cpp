// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth drive --out DIR`: the closed-loop speed-control experiment (paper 4.2 / 5.2,
// Figure 6) on the simulated traverse: constant speed, control on the proposed map, on the
// online median map and on the true ground. Prints the acceleration table, writes figure6.png
// and drive.json (apps/experiments runs the experiment).

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "commands.hpp"
#include "dataset/atomic_file.hpp"
#include "dataset/image_file.hpp"
#include "dataset/json_writer.hpp"
#include "experiments/drive_experiment.hpp"
#include "progress.hpp"
#include "render/render.hpp"
#include "seed_flag.hpp"
#include "sim/field_simulator.hpp"

namespace undergrowth::cli {
namespace {

using namespace undergrowth::experiments;

struct DriveCommandOptions {
  std::string out;
  std::string scenario = "stubble";
  std::uint64_t seed = 1;
  double speed = DriveParams{}.planner_speed;
  double a_max = default_drive_limiter().a_max;
  double smoothing = default_drive_limiter().smoothing_length;
  double look_ahead = DriveParams{}.look_ahead;
  std::optional<double> unknown_speed;
  double wheel_radius = DriveParams{}.wheel_radius;
  int ray_step = 4;
  int threads = 2;
  double max_filter = 0.5;
  bool use_uncertainty = false;
  bool quiet = false;
};

void print_table(const DriveReport& report) {
  const std::vector<DriveRun>& runs = report.runs;
  const std::vector<RegionStats>& summaries = report.stats;
  const std::vector<std::string>& regions = report.regions;
  fmt::print(
      "\n|vertical acceleration| at the INS [m/s^2] (p95 weighted by distance); v_min [m/s]\n");
  fmt::print("{:<10} {:>7}", "", "");
  for (const std::string& r : regions) {
    fmt::print(" | {:^20}", r == "overall" ? std::string("overall") : hazard_label(r));
  }
  fmt::print("\n{:<10} {:>7}", "run", "time[s]");
  for (std::size_t i = 0; i < regions.size(); ++i)
    fmt::print(" | {:>6} {:>6} {:>6}", "peak", "p95", "v_min");
  fmt::print("\n");
  for (std::size_t k = 0; k < runs.size(); ++k) {
    fmt::print("{:<10} {:>7.1f}", to_string(runs[k].control), runs[k].completion_time);
    for (const std::string& r : regions) {
      const AccelerationStats& st = summaries[k].at(r);
      fmt::print(" | {:>6.2f} {:>6.2f} {:>6.2f}", st.peak, st.p95, st.min_speed);
    }
    fmt::print("\n");
  }
  fmt::print(
      "\nreduction vs constant speed [%] (paper: peak -{:.0f} % overall, -{:.0f} % in the "
      "ditch)\n",
      kPaperPeakReduction, kPaperDitchReduction);
  fmt::print("{:<10} {:>7}", "run", "time");
  for (const std::string& r : regions) {
    const std::string name = r == "overall" ? std::string("overall") : hazard_label(r);
    fmt::print(" | {:>13} {:>6}", name + " peak", "p95");
  }
  fmt::print("\n");
  const RegionStats& base = summaries.front();
  for (std::size_t k = 1; k < runs.size(); ++k) {
    fmt::print("{:<10} {:>+6.0f}%", to_string(runs[k].control),
               100.0 * (runs[k].completion_time / runs.front().completion_time - 1.0));
    for (const std::string& r : regions) {
      const AccelerationStats& st = summaries[k].at(r);
      const AccelerationStats& b = base.at(r);
      fmt::print(" | {:>12.1f}% {:>5.1f}%", -reduction_percent(st.peak, b.peak),
                 -reduction_percent(st.p95, b.p95));
    }
    fmt::print("\n");
  }
}

void write_stats(apps::JsonWriter& json, const AccelerationStats& st) {
  json.begin_object();
  json.key("peak").value(st.peak);
  json.key("p95").value(st.p95);
  json.key("rms").value(st.rms);
  json.key("min_speed").value(st.min_speed);
  json.key("distance").value(st.distance);
  json.key("time").value(st.time);
  json.end_object();
}

void write_array(apps::JsonWriter& json, const char* key, const std::vector<double>& values) {
  json.key(key).begin_array();
  for (const double v : values) json.value(v);
  json.end_array();
}

std::string drive_json(const DriveCommandOptions& o,
                       const DriveParams& params,
                       const sim::Field& field,
                       const DriveReport& report) {
  const std::vector<DriveRun>& runs = report.runs;
  const std::vector<RegionStats>& summaries = report.stats;
  apps::JsonWriter json;
  json.begin_object();
  json.key("scenario").value(o.scenario);
  json.key("seed").value(o.seed);
  json.key("route_length_m").value(report.route.length());
  json.key("units").value(
      "SI: m, s, m/s, m/s^2; accelerations are the body's vertical acceleration at the INS "
      "(statistics of its magnitude, p95 weighted by distance); reduction_percent = 100 (1 - run "
      "/ constant), positive when lower than at constant speed");
  json.key("parameters").begin_object();
  json.key("planner_speed").value(params.planner_speed);
  json.key("a_max").value(params.limiter.a_max);
  json.key("smoothing_length").value(params.limiter.smoothing_length);
  json.key("limiter_accel").value(params.limiter.accel);
  json.key("limiter_decel").value(params.limiter.decel);
  json.key("limiter_ds").value(params.limiter.ds);
  json.key("unknown_speed").value(params.limiter.unknown_speed);
  json.key("use_uncertainty").value(params.limiter.use_uncertainty);
  json.key("vehicle_accel").value(params.vehicle_accel);
  json.key("vehicle_decel").value(params.vehicle_decel);
  json.key("dt").value(params.dt);
  json.key("control_rate").value(params.control_rate);
  json.key("frame_rate").value(field.params().camera.frame_rate);
  json.key("ray_step").value(field.params().camera.ray_step);
  json.key("look_ahead").value(params.look_ahead);
  json.key("wheel_radius").value(params.wheel_radius);
  json.end_object();

  json.key("hazards").begin_array();
  for (const sim::Hazard& h : report.hazards) {
    json.begin_object();
    json.key("kind").value(h.kind);
    json.key("s").value(h.s);
    json.key("x").value(h.position.x());
    json.key("y").value(h.position.y());
    json.key("depth").value(h.depth);
    json.end_object();
  }
  json.end_array();
  json.key("intervals").begin_array();
  for (const HazardInterval& h : report.intervals) {
    json.begin_object();
    json.key("kind").value(h.kind);
    json.key("s0").value(h.s0);
    json.key("s1").value(h.s1);
    json.key("depth").value(h.depth);
    json.end_object();
  }
  json.end_array();

  json.key("paper").begin_object();
  json.key("peak_reduction_percent").value(kPaperPeakReduction);
  json.key("ditch_peak_reduction_percent").value(kPaperDitchReduction);
  json.end_object();

  json.key("runs").begin_array();
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const DriveRun& run = runs[k];
    json.begin_object();
    json.key("name").value(to_string(run.control));
    json.key("completion_time").value(run.completion_time);
    json.key("frames").value(run.frames);
    json.key("points").value(run.points);
    json.key("mapping_seconds").value(run.mapping_seconds);
    for (const auto& [region, st] : summaries[k]) {
      json.key(region);
      write_stats(json, st);
    }
    json.key("reduction_percent").begin_object();
    for (const auto& [region, st] : summaries[k]) {
      const AccelerationStats& b = summaries.front().at(region);
      json.key(region + "_peak").value(reduction_percent(st.peak, b.peak));
      json.key(region + "_p95").value(reduction_percent(st.p95, b.p95));
    }
    json.end_object();
    json.key("series").begin_object();
    json.key("bin_m").value(report.series_spacing);
    write_array(json, "distance", report.series[k].distance);
    write_array(json, "time", report.series[k].time);
    write_array(json, "speed", report.series[k].speed);
    write_array(json, "command", report.series[k].command);
    write_array(json, "acceleration", report.series[k].acceleration);
    json.end_object();
    json.end_object();
  }
  json.end_array();
  json.end_object();
  return json.str();
}

cv::Mat figure6(const DriveCommandOptions& o,
                const DriveParams& params,
                const sim::Field& field,
                const DriveReport& report) {
  const std::vector<DriveRun>& runs = report.runs;
  std::vector<render::Series> accel;
  std::vector<render::Series> speed;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const std::string name =
        fmt::format("{} ({:.1f} s)", to_string(runs[k].control), runs[k].completion_time);
    accel.push_back(
        {name, report.series[k].distance, report.series[k].max_abs_acceleration, std::nullopt, 2});
    speed.push_back({to_string(runs[k].control), report.series[k].distance, report.series[k].speed,
                     std::nullopt, 2});
  }
  std::vector<render::Interval> bands;
  for (const HazardInterval& h : report.intervals)
    bands.push_back({h.s0, h.s1, hazard_label(h.kind)});

  // The map: the true ground around the route, its second-order trend removed so that ruts and
  // the washout stand out from the field's slope.
  const Grid<float> truth = field.ground_truth(route_grid(report.route, 3.0, 0.1));
  Grid<float> relief = render::subtract(truth, render::fit_quadratic_surface(truth));
  std::vector<Eigen::Vector2d> route_xy;
  for (const Eigen::Vector3d& q : report.route.sample_distance(0.2))
    route_xy.push_back(q.head<2>());
  std::vector<render::Route> routes{{"route (start: dot)", route_xy, cv::Scalar(20, 20, 20)}};
  std::vector<render::Marker> markers;
  for (const HazardInterval& h : report.intervals) {
    for (const sim::Hazard& z : report.hazards) {
      if (z.kind == h.kind && z.s >= h.s0 && z.s <= h.s1) {
        markers.push_back({z.position, hazard_label(h.kind), h.kind == "ditch" ? 0.9 : 0.5});
        break;
      }
    }
  }

  render::Figure6Options options;
  options.title = fmt::format(
      "Vertical acceleration along the traverse ({} scenario, planner {:.1f} m/s, a_max {:.1f} "
      "m/s^2)",
      o.scenario, params.planner_speed, params.limiter.a_max);
  options.plot.title = fmt::format(
      "|body vertical acceleration| at the INS, max-filtered over {:.1f} m", o.max_filter);
  options.plot.xlabel = "distance along the route [m]";
  options.plot.ylabel = "|a| [m/s^2]";
  options.plot.max_filter_window = o.max_filter;
  options.plot.include_zero = true;
  options.plot.reference_lines = {{params.limiter.a_max, "a_max (wheel contact)"}};
  options.map_title = "True ground minus its second-order trend, with the route and the hazards";
  options.map_scale =
      render::robust_scale({&relief}, 1.0, 99.0, "relief [mm]", render::ColorMap::kViridis, 1000.0);
  const cv::Mat top = render::compose_figure6(accel, bands, relief, routes, markers, options);

  render::PlotOptions sp;
  sp.title = "Speed along the route";
  sp.xlabel = "distance along the route [m]";
  sp.ylabel = "speed [m/s]";
  sp.size = options.plot.size;
  sp.size.height = 400;
  sp.include_zero = true;
  sp.y_max = 1.1 * params.planner_speed;
  const cv::Mat speed_plot = render::draw_line_plot(speed, bands, sp);
  return render::stack_vertical({top, speed_plot}, 16);
}

void drive(const DriveCommandOptions& o) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  DriveParams params;
  params.planner_speed = o.speed;
  params.limiter.a_max = o.a_max;
  params.limiter.smoothing_length = o.smoothing;
  params.limiter.unknown_speed = o.unknown_speed.value_or(o.speed);
  params.limiter.use_uncertainty = o.use_uncertainty;
  params.look_ahead = o.look_ahead;
  params.wheel_radius = o.wheel_radius;
  params.validate();

  sim::ScenarioParams scenario = sim::scenario(o.scenario);
  scenario.camera.ray_step = o.ray_step;
  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out);

  if (!o.quiet) fmt::print(stderr, "drive: building the {} field (seed {})\n", o.scenario, o.seed);
  const sim::Field field(scenario, o.seed);
  ProgressReporter progress("drive: metres driven (4 runs)", o.quiet);
  const DriveReport report =
      drive_experiment(field, params, o.seed, o.threads, [&progress](double done, double total) {
        progress.update(static_cast<std::size_t>(done), static_cast<std::size_t>(total));
      });
  progress.finish();

  apps::write_text_atomically(out / "drive.json", drive_json(o, params, field, report));
  apps::write_png_atomically(out / "figure6.png", figure6(o, params, field, report));

  if (o.quiet) return;
  fmt::print(
      "drive: {} scenario, seed {}; traverse {:.1f} m (along the rows, at 45 degrees, across "
      "them, over the washout)\n",
      o.scenario, o.seed, report.route.length());
  fmt::print(
      "planner {:.1f} m/s; limiter a_max {:.1f} m/s^2, smoothing {:.2f} m, decel {:.1f} / "
      "accel {:.1f} m/s^2, look-ahead {:.1f} m; vehicle brakes {:.1f} / accelerates {:.1f} "
      "m/s^2; dynamics {:.0f} ms, frames and control {:.0f} Hz; sensor ray step {} px\n",
      params.planner_speed, params.limiter.a_max, params.limiter.smoothing_length,
      params.limiter.decel, params.limiter.accel, params.look_ahead, params.vehicle_decel,
      params.vehicle_accel, 1000.0 * params.dt, params.control_rate, o.ray_step);
  fmt::print("hazard stretches:");
  for (const HazardInterval& h : report.intervals) {
    fmt::print(" {} [{:.1f}, {:.1f}] m", hazard_label(h.kind), h.s0, h.s1);
  }
  fmt::print("\n");
  print_table(report);
  std::size_t frames = 0;
  double mapping = 0.0;
  for (const DriveRun& r : report.runs) {
    frames += r.frames;
    mapping += r.mapping_seconds;
  }
  fmt::print("\n{} frames sensed and mapped ({:.1f} s of {} threads); whole command {:.1f} s\n",
             frames, mapping, o.threads, std::chrono::duration<double>(Clock::now() - t0).count());
  fmt::print("drive: wrote {} and {}\n", (out / "figure6.png").string(),
             (out / "drive.json").string());
}

}  // namespace

void add_drive_command(CLI::App& app) {
  auto o = std::make_shared<DriveCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "drive",
      "Closed-loop speed control on the simulated traverse (paper 4.2, Figure 6): constant speed, "
      "control on the proposed map, on the median map and on the true ground");
  cmd->add_option("--out,-o", o->out, "Output folder (created if absent)")->required();
  cmd->add_option("--scenario", o->scenario, "Simulated scenario (" + sim::scenario_list() + ")")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Field, sensor and sampler seed")
      ->transform(seed_flag())
      ->capture_default_str();
  cmd->add_option("--speed", o->speed, "Planner speed [m/s]")
      ->check(CLI::Range(0.1, 20.0))
      ->capture_default_str();
  cmd->add_option("--a-max", o->a_max, "Allowed vertical acceleration of a wheel contact [m/s^2]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--smoothing", o->smoothing,
                  "Limiter smoothing window along each wheel path [m] (>= 0.2)")
      ->check(CLI::Range(0.2, 5.0))
      ->capture_default_str();
  cmd->add_option("--look-ahead", o->look_ahead, "Length of the route ahead the limiter reads [m]")
      ->check(CLI::Range(0.5, 50.0))
      ->capture_default_str();
  cmd->add_option("--unknown-speed", o->unknown_speed,
                  "Wheel-contact speed on ground the map has not seen [m/s] (default: the planner "
                  "speed)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--wheel-radius", o->wheel_radius,
                  "Wheel radius for the quarter-cars' road input [m]; 0: the contact patch's "
                  "highest point")
      ->check(CLI::Range(0.0, 2.0))
      ->capture_default_str();
  cmd->add_option("--ray-step", o->ray_step, "Sensor: one ray per N pixels (4: ~20k points/frame)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads,
                  "Runs simulated in parallel (results do not depend on it)")
      ->check(CLI::Range(1, 4))
      ->capture_default_str();
  cmd->add_option("--max-filter", o->max_filter, "Figure: max-filter window [m]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--use-uncertainty", o->use_uncertainty,
                "Proposed map: inflate curvature by the per-cell height std");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress and no table");
  cmd->callback([o]() { drive(*o); });
}

}  // namespace undergrowth::cli
