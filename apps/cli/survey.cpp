// SPDX-License-Identifier: BSD-3-Clause
#include "survey.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>

#include <fmt/format.h>

namespace undergrowth::cli {

Survey survey_clouds(const apps::Dataset& dataset,
                     const std::function<io::PointCloudData(std::size_t)>& read_cloud,
                     bool skip_bad) {
  Survey survey;
  constexpr std::size_t kMaxZBins = 65536;
  std::map<double, std::size_t> z_bins;  // floor(z / z_bin) -> points
  for (std::size_t k = 0; k < dataset.num_frames(); ++k) {
    io::PointCloudData cloud;
    try {
      cloud = read_cloud(k);
    } catch (const std::exception& e) {
      if (!skip_bad) throw;
      survey.unreadable.emplace(k, e.what());
      continue;
    }
    for (const Eigen::Vector3f& p : cloud.points) {
      const Eigen::Vector3d w = cloud.origin + p.cast<double>();
      if (!w.allFinite()) continue;
      survey.lo = survey.lo.cwiseMin(w.head<2>());
      survey.hi = survey.hi.cwiseMax(w.head<2>());
      ++z_bins[std::floor(w.z() / survey.z_bin)];
      ++survey.finite;
      if (z_bins.size() > kMaxZBins) {
        std::map<double, std::size_t> merged;
        for (const auto& [bin, count] : z_bins) merged[std::floor(bin / 2.0)] += count;
        z_bins.swap(merged);
        survey.z_bin *= 2.0;
      }
    }
  }
  std::size_t seen = 0;
  for (const auto& [bin, count] : z_bins) {
    seen += count;
    if (2 * seen >= survey.finite) {
      survey.median_z = (bin + 0.5) * survey.z_bin;
      break;
    }
  }
  return survey;
}

std::pair<int, int> survey_window(double width,
                                  double height,
                                  double resolution,
                                  const std::string& what) {
  const double cols = std::max(1.0, std::ceil(width / resolution - 1e-9));
  const double rows = std::max(1.0, std::ceil(height / resolution - 1e-9));
  constexpr double kMaxSide = 100000.0;  // GroundGridParams::validate()
  constexpr double kMaxCells = 4e7;
  if (!(cols <= kMaxSide && rows <= kMaxSide && cols * rows <= kMaxCells)) {
    throw std::runtime_error(fmt::format(
        "{} covers {:.0f} m x {:.0f} m: {:.0f} x {:.0f} cells of {} m, more than the estimator's "
        "window may hold (4e7 cells, at most {:.0f} a side); lower the resolution "
        "(grid.resolution in --config)",
        what, width, height, cols, rows, resolution, kMaxSide));
  }
  return {static_cast<int>(cols), static_cast<int>(rows)};
}

}  // namespace undergrowth::cli
