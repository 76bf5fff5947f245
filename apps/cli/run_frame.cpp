// SPDX-License-Identifier: BSD-3-Clause
#include "run_frame.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "undergrowth/global_ground_map.hpp"

namespace undergrowth::cli {

RunFrame plan_run_frame(const apps::Dataset& dataset,
                        const std::optional<Grid<float>>& truth,
                        const EstimatorParams& params,
                        const VehicleGeometry& vehicle,
                        const std::function<io::PointCloudData(std::size_t)>& read_cloud,
                        bool skip_bad) {
  RunFrame run;
  LocalFrame& frame = run.frame;
  Survey& survey = run.survey;
  GridGeometry& out_local = run.out_local;
  const bool world_frame = dataset.is_world_frame();
  if (world_frame) {
    survey = survey_clouds(dataset, read_cloud, skip_bad);
    if (survey.unreadable.size() == dataset.num_frames()) {
      throw std::runtime_error(dataset.root().string() + ": no readable frame (all " +
                               std::to_string(dataset.num_frames()) +
                               " skipped; the first: " + survey.unreadable.begin()->second + ")");
    }
    if (survey.finite == 0) {
      throw std::runtime_error(dataset.root().string() +
                               ": nothing estimated: the clouds hold no finite point");
    }
    const double res = params.grid.resolution;
    frame.origin.head<2>() = truth ? truth->geometry.origin
                                   : Eigen::Vector2d(std::floor(survey.lo.x() / res) * res,
                                                     std::floor(survey.lo.y() / res) * res);
    const double bin = params.model.bin_size;
    frame.origin.z() = bin * std::round(survey.median_z / bin);
  } else if (truth) {
    frame.origin.head<2>() = truth->geometry.origin;
  } else if (!dataset.poses().empty()) {
    frame.origin.head<2>() = dataset.poses().front().T_world_base.translation().head<2>();
  }
  if (!world_frame && !dataset.poses().empty()) {
    frame.origin.z() =
        LocalFrame::contact_z(vehicle, dataset.poses().front().T_world_base, params.model.bin_size);
  }
  if (!frame.origin.allFinite()) frame.origin.setZero();  // the estimator names the bad pose
  if (truth) {
    out_local = truth->geometry;
    out_local.origin = Eigen::Vector2d::Zero();
  } else if (world_frame) {
    // The points' box, snapped outwards to the lattice (a point on an edge gets its cell).
    const double res = params.grid.resolution;
    const Eigen::Vector2d extent = survey.hi - frame.origin.head<2>();
    const double cols = std::floor(extent.x() / res) + 1.0;
    const double rows = std::floor(extent.y() / res) + 1.0;
    out_local.resolution = res;
    // The estimator's bound (checked again below), before the casts.
    survey_window(cols * res, rows * res, res,
                  dataset.root().string() + ": the survey (its points' box)");
    out_local.cols = static_cast<int>(cols);
    out_local.rows = static_cast<int>(rows);
  } else if (!dataset.poses().empty()) {
    // The union of every window the estimator can use (its wanted centres), in the local frame.
    std::vector<Position2> centres;
    centres.reserve(dataset.poses().size());
    for (const apps::TimedPose& pose : dataset.poses()) {
      centres.push_back(window_centre(vehicle.contact_pose(frame.to_local(pose.T_world_base)),
                                      params.window_ahead));
    }
    constexpr double kMaxCells = 5e7;  // 200 MB per float layer
    try {
      out_local = GlobalGroundMap::covering_windows(centres, params.grid, params.recenter_distance,
                                                    kMaxCells);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(fmt::format(
          "{}: the drive's estimator windows need an output raster too large: {}; add ground "
          "truth (whose geometry is then used) or split the dataset",
          dataset.root().string(), e.what()));
    }
  } else {
    // Visual odometry without ground truth: poses are unknown until the run, so the output is
    // a fixed kVoRegion x kVoRegion square centred on the start (where VO places frame 0).
    constexpr double kVoRegion = 100.0;  // [m]
    out_local.resolution = params.grid.resolution;
    out_local.cols = out_local.rows =
        static_cast<int>(std::ceil(kVoRegion / params.grid.resolution));
    out_local.origin = Eigen::Vector2d::Constant(-0.5 * kVoRegion);
  }
  return run;
}

}  // namespace undergrowth::cli
