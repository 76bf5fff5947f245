// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/hazards.hpp"

#include <algorithm>

namespace undergrowth::experiments {

const std::vector<std::string>& hazard_kinds() {
  static const std::vector<std::string> kinds{"ditch", "rut", "cross_track"};
  return kinds;
}

std::string hazard_label(const std::string& kind) {
  return kind == "cross_track" ? "cross track" : kind;
}

std::vector<HazardInterval> hazard_intervals(const std::vector<sim::Hazard>& hazards,
                                             double length,
                                             double before,
                                             double after) {
  std::vector<HazardInterval> out;
  std::vector<sim::Hazard> sorted = hazards;
  std::sort(sorted.begin(), sorted.end(),
            [](const sim::Hazard& a, const sim::Hazard& b) { return a.s < b.s; });
  for (const sim::Hazard& h : sorted) {
    const double s0 = std::max(0.0, h.s - before);
    const double s1 = std::min(length, h.s + after);
    bool merged = false;
    for (auto it = out.rbegin(); it != out.rend(); ++it) {
      if (it->kind == h.kind && s0 <= it->s1) {
        it->s1 = std::max(it->s1, s1);
        it->depth = std::max(it->depth, h.depth);
        merged = true;
        break;
      }
    }
    if (!merged) out.push_back({h.kind, s0, s1, h.depth});
  }
  std::sort(out.begin(), out.end(),
            [](const HazardInterval& a, const HazardInterval& b) { return a.s0 < b.s0; });
  return out;
}

std::vector<std::pair<double, double>> stretches_of(const std::vector<HazardInterval>& intervals,
                                                    const std::string& kind) {
  std::vector<std::pair<double, double>> out;
  for (const HazardInterval& h : intervals) {
    if (h.kind == kind) out.emplace_back(h.s0, h.s1);
  }
  return out;
}

}  // namespace undergrowth::experiments
