// SPDX-License-Identifier: BSD-3-Clause
#include "run_summary.hpp"

#include <chrono>
#include <fstream>
#include <iterator>
#include <string_view>

#include "dataset/atomic_file.hpp"
#include "dataset/json_writer.hpp"
#include "sha256.hpp"

namespace undergrowth::cli {

std::string summary_json(const PipelineResult& r,
                         const std::vector<ManifestEntry>& outputs,
                         double wall_time_s) {
  apps::JsonWriter w;
  w.begin_object();
  w.key("format").value(kSummaryFormat);
  w.key("dataset").value(r.dataset.string());
  w.key("origin").begin_array();
  for (int i = 0; i < 3; ++i) w.value(r.origin[i]);
  w.end_array();
  w.key("frames").begin_object();
  w.key("total").value(r.frames_total).key("processed").value(r.frames);
  w.key("skipped").value(r.frames_skipped);
  w.end_object();
  w.key("points").begin_object();
  w.key("read").value(r.points_read).key("used").value(r.points_used);
  w.key("outside_window").value(r.points_outside_window);
  w.key("non_finite").value(r.points_non_finite);
  w.key("in_output").value(r.points_in_output);
  w.end_object();
  w.key("cells").begin_object();
  w.key("output").value(r.ground.data.size()).key("estimated").value(r.cells_estimated);
  w.key("by_state").begin_object();
  for (const char* state : {"observed", "bridged", "frozen"}) {
    const auto it = r.cells_by_state.find(state);
    w.key(state).value(it == r.cells_by_state.end() ? std::size_t{0} : it->second);
  }
  w.end_object();
  if (r.truth) {
    w.key("truth").value(r.truth_cells).key("truth_estimated").value(r.truth_cells_estimated);
    w.key("truth_coverage")
        .value(r.truth_cells > 0 ? static_cast<double>(r.truth_cells_estimated) /
                                       static_cast<double>(r.truth_cells)
                                 : 0.0);
  }
  w.end_object();
  w.key("model").begin_object();
  w.key("sample_weight").value(r.model.sample_weight());
  w.key("contact_samples").value(r.contact_samples);
  w.key("warm_start_weight").value(r.warm_start_weight);
  w.key("warm_start_loaded_weight").value(r.warm_start_loaded_weight);
  w.key("mode").value(r.model_mode);
  w.end_object();
  // The wheels' checks of the map by depth class (WheelCheckedError; docs/outputs.md).
  const WheelCheckedError& checks = r.wheel_checks;
  w.key("wheel_checks").begin_array();
  for (std::size_t k = 0; k < WheelCheckedError::kClasses; ++k) {
    w.begin_object();
    w.key("depth_below_m");
    if (k < WheelCheckedError::kDepthEdges.size()) {
      w.value(WheelCheckedError::kDepthEdges[k]);
    } else {
      w.null();
    }
    w.key("checks").value(checks.weight(k));
    w.key("mean_depth_m").value(checks.mean_depth(k));
    w.key("mean_error_m").value(checks.mean_error(k));
    w.key("median_abs_error_m").value(checks.median_abs_error(k));
    w.key("error_std_m").value(checks.error_std(checks.mean_depth(k)));
    w.end_object();
  }
  w.end_array();
  w.key("warnings").begin_array();
  for (const std::string& message : r.warnings) w.value(message);
  w.end_array();
  w.key("wall_time_s").value(wall_time_s);
  w.key("outputs").begin_array();
  for (const ManifestEntry& e : outputs) {
    w.begin_object();
    w.key("file").value(e.file).key("bytes").value(e.bytes).key("sha256").value(e.sha256);
    w.end_object();
  }
  w.end_array();
  w.end_object();
  return w.str();
}

void write_run_summary(const std::filesystem::path& out,
                       const PipelineResult& result,
                       const std::vector<std::string>& files) {
  std::vector<ManifestEntry> entries;
  entries.reserve(files.size());
  for (const std::string& name : files) {
    const FileDigest d = digest_file(out / name);
    entries.push_back({name, d.bytes, d.sha256});
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - result.started).count();
  apps::write_text_atomically(out / kSummaryFile, summary_json(result, entries, wall_s));
}

std::vector<std::string> manifest_files(const std::filesystem::path& summary) {
  std::vector<std::string> names;
  std::ifstream in(summary, std::ios::binary);
  if (!in) return names;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // summary_json() writes each entry as "file": "<name>"; names are plain (no escapes needed).
  constexpr std::string_view kKey = "\"file\": \"";
  for (std::size_t at = text.find(kKey); at != std::string::npos; at = text.find(kKey, at)) {
    at += kKey.size();
    const std::size_t end = text.find('"', at);
    if (end == std::string::npos) break;
    const std::string name = text.substr(at, end - at);
    const bool plain = !name.empty() && name != "." && name != ".." &&
                       name.find_first_of("/\\") == std::string::npos;
    if (plain) names.push_back(name);
    at = end;
  }
  return names;
}

}  // namespace undergrowth::cli
