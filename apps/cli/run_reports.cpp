// SPDX-License-Identifier: BSD-3-Clause
#include "run_reports.hpp"

#include <utility>

#include "dataset/json_writer.hpp"

namespace undergrowth::cli {
StageStats stage_stats(const std::vector<UpdateTiming>& timings, double UpdateTiming::*field) {
  StageStats s;
  if (timings.empty()) return s;
  std::vector<double> v;
  v.reserve(timings.size());
  for (const UpdateTiming& t : timings) v.push_back(t.*field);
  double sum = 0.0;
  for (const double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.median = percentile(v, 50.0);
  s.p95 = percentile(std::move(v), 95.0);
  return s;
}

std::string timing_json(const std::vector<UpdateTiming>& timings) {
  const std::pair<const char*, double UpdateTiming::*> stages[] = {
      {"model_construction", &UpdateTiming::model_construction_ms},
      {"histogram_construction", &UpdateTiming::histogram_ms},
      {"new_sample_initialisation", &UpdateTiming::initialisation_ms},
      {"resampling", &UpdateTiming::resampling_ms},
      {"other", &UpdateTiming::other_ms},
      {"total", &UpdateTiming::total_ms}};
  apps::JsonWriter w;
  w.begin_object().key("units").value("ms").key("updates").value(timings.size());
  w.key("stages").begin_object();
  for (const auto& [name, field] : stages) {
    const StageStats st = stage_stats(timings, field);
    w.key(name).begin_object();
    w.key("median").value(st.median).key("mean").value(st.mean).key("p95").value(st.p95);
    w.end_object();
  }
  w.end_object();
  w.key("per_update_columns").begin_array();
  for (const auto& stage : stages) w.value(stage.first);
  w.end_array();
  w.key("per_update").begin_array();
  for (const UpdateTiming& t : timings) {
    w.begin_array();
    for (const auto& stage : stages) w.value(t.*(stage.second));
    w.end_array();
  }
  w.end_array().end_object();
  return w.str();
}

std::string metrics_json(const PipelineResult& result) {
  apps::JsonWriter w;
  w.begin_object().key("units").value("mm").key("error").value("estimate - truth");
  const std::size_t cells = result.metrics.empty() ? 0 : result.metrics.begin()->second.cells;
  w.key("cells").value(cells);
  w.key("cells_observed_without_estimate").value(result.cells_observed_without_estimate);
  w.key("methods").begin_object();
  for (const char* name : {"mean", "median", "minimum", "proposed"}) {
    const auto it = result.metrics.find(name);
    if (it == result.metrics.end()) continue;
    const ErrorMetrics& m = it->second;
    w.key(name).begin_object();
    w.key("me").value(1000.0 * m.mean_error).key("rmse").value(1000.0 * m.rmse);
    w.key("p95").value(1000.0 * m.p95_abs_error);
    w.end_object();
  }
  w.end_object();
  // How well ground_std.tif describes the errors, per cell state (docs/outputs.md).
  write_calibration(w, result.calibration);
  w.end_object();
  return w.str();
}

void write_calibration(apps::JsonWriter& w, const std::map<std::string, Calibration>& by_state) {
  w.key("calibration").begin_object();
  for (const auto& [state, c] : by_state) {
    w.key(state).begin_object();
    w.key("cells").value(c.cells);
    w.key("within_2std").value(c.within_two_std);
    w.key("median_abs_error_over_std").value(c.median_abs_z);
    w.end_object();
  }
  w.end_object();
}

}  // namespace undergrowth::cli
