// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/drive_experiment.hpp"

#include <utility>

namespace undergrowth::experiments {

RegionStats region_stats(const DriveRun& run, const std::vector<HazardInterval>& intervals) {
  RegionStats s;
  s["overall"] = acceleration_stats(run);
  for (const std::string& kind : hazard_kinds()) {
    const std::vector<std::pair<double, double>> stretches = stretches_of(intervals, kind);
    if (!stretches.empty()) s[kind] = acceleration_stats(run, stretches);
  }
  return s;
}

DriveReport drive_experiment(const sim::Field& field,
                             const DriveParams& params,
                             std::uint64_t seed,
                             int threads,
                             const std::function<void(double, double)>& progress) {
  DriveReport r{sim::traverse_path(field.params()), {}, {}, {}, {}, {}, 0.05, {}};
  r.hazards = field.hazards_along(r.route);
  r.intervals = hazard_intervals(r.hazards, r.route.length());
  r.runs =
      run_drive_experiment(field, r.route, all_speed_controls(), params, seed, threads, progress);
  for (const DriveRun& run : r.runs) {
    r.stats.push_back(region_stats(run, r.intervals));
    r.series.push_back(decimate(run, r.series_spacing));
  }
  r.regions.emplace_back("overall");
  for (const std::string& kind : hazard_kinds()) {
    if (r.stats.front().count(kind) != 0) r.regions.push_back(kind);
  }
  return r;
}

}  // namespace undergrowth::experiments
