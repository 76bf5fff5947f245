// SPDX-License-Identifier: BSD-3-Clause
#include "pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <fmt/format.h>

#include "adapters/stereo_dataset.hpp"
#include "adapters/visual_odometry.hpp"
#include "memory_estimate.hpp"
#include "render/render.hpp"
#include "run_frame.hpp"
#include "undergrowth/global_ground_map.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/io/height_model_file.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/wheel_track_correction.hpp"

namespace undergrowth::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// summary.json's name of a painted state (its by_state keys; measured cells are "observed").
const char* state_name(GroundState s) {
  switch (s) {
    case GroundState::kUnknown:
      return "unknown";
    case GroundState::kMeasured:
      return "observed";
    case GroundState::kBridged:
      return "bridged";
    case GroundState::kFrozen:
      return "frozen";
  }
  return "unknown";
}

/// Centre of the model's fullest bin [m] (the first of equals), relative to the contact plane.
double model_mode(const HeightModel<double>& model) {
  const std::vector<double>& counts = model.counts();
  const auto fullest = std::max_element(counts.begin(), counts.end());
  return model.bin_center(static_cast<std::size_t>(fullest - counts.begin()));
}

/// "x [a, b], y [c, d] m" of a box, or "nowhere" for an empty one.
std::string describe_box(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  if (!(lo.x() <= hi.x() && lo.y() <= hi.y())) return "nowhere";
  return fmt::format("x [{:.3f}, {:.3f}], y [{:.3f}, {:.3f}] m", lo.x(), hi.x(), lo.y(), hi.y());
}

}  // namespace

PipelineResult run_pipeline(const apps::Dataset& dataset, const PipelineOptions& options) {
  const Clock::time_point started = Clock::now();
  const apps::DatasetDescription& desc = dataset.description();
  const bool world_frame = dataset.is_world_frame();
  const auto read_cloud = [&](std::size_t k) {
    return options.read_cloud ? options.read_cloud(dataset, k) : dataset.load_cloud(k);
  };
  VehicleGeometry vehicle;
  if (world_frame) {
    // No base frame: the vehicle section (optional) is ignored; a one-wheel stand-in at the base
    // origin keeps the estimator's fixed pose on the median z (nothing learns from it).
    vehicle.wheels = {Eigen::Vector2d::Zero()};
  } else {
    vehicle = desc.vehicle;
  }

  EstimatorParams params = options.params;
  std::optional<HeightModel<double>> warm;
  if (options.warm_start) {
    warm = io::load_height_model(*options.warm_start);
    params.model = warm->params();
  }
  params.grid.bin_size = params.model.bin_size;
  params.validate();

  PipelineResult result(HeightModel<double>(params.model));
  result.dataset = dataset.root();
  result.world_frame = world_frame;
  result.crs_epsg = options.crs_epsg ? options.crs_epsg : dataset.description().crs_epsg;
  result.started = started;
  result.warm_start_loaded_weight = warm ? warm->sample_weight() : 0.0;
  if (warm) warm->cap_sample_weight(params.warm_start_weight);  // as the estimator will
  result.warm_start_weight = warm ? warm->sample_weight() : 0.0;
  result.truth = dataset.load_ground_truth();
  const RunFrame run =
      plan_run_frame(dataset, result.truth, params, vehicle, read_cloud, options.skip_bad_frames);
  const LocalFrame& frame = run.frame;
  const Survey& survey = run.survey;
  const GridGeometry& out_local = run.out_local;
  result.origin = frame.origin;
  GridGeometry out_geometry = out_local;  // ... and in the world
  out_geometry.origin += frame.origin.head<2>();
  // The estimator's lattice is the output raster's: cell edges at its origin + k * resolution,
  // so each estimator cell is exactly one output cell.
  params.grid_anchor = out_local.origin;
  // World-frame runs: the window is the raster, fixed, keeping every cloud; nothing to learn.
  Eigen::Isometry3d T_world_survey = Eigen::Isometry3d::Identity();
  if (world_frame) {
    const double res = params.grid.resolution;
    const auto [cols, rows] = survey_window(
        out_local.cols * out_local.resolution, out_local.rows * out_local.resolution, res,
        dataset.root().string() +
            (result.truth ? ": the ground truth's raster" : ": the survey (its points' box)"));
    params.grid.cols = cols;
    params.grid.rows = rows;
    params.grid.horizon_frames = 0;  // no expiry
    params.learn_model = false;
    params.window_ahead = 0.0;
    // The centre of cell (cols / 2, rows / 2): RollingWindow::center_on() then puts the window's
    // first cell on the anchor, so the window is exactly the raster's cells.
    const auto centre_col = cols / 2;  // the centre cell's index (rounded down)
    const auto centre_row = rows / 2;
    T_world_survey.translation() =
        frame.origin +
        Eigen::Vector3d(out_local.origin.x() + res * (static_cast<double>(centre_col) + 0.5),
                        out_local.origin.y() + res * (static_cast<double>(centre_row) + 0.5),
                        survey.median_z - frame.origin.z());
  }

  // Before the big allocations (and, but for a world-frame survey's first pass, before any
  // frame is read): do the window and the output rasters fit in the memory available?
  if (const std::optional<std::uint64_t> available =
          options.memory_available ? options.memory_available : memory_available()) {
    const int pixels_per_cell =
        std::min(render::MapStyle{}.pixels_per_cell,
                 render::fit_pixels_per_cell(out_local, 4800));  // ground.png
    const std::string output_what =
        result.truth ? "the ground truth's raster: crop it, or coarsen its resolution"
        : world_frame
            ? "the survey's box at grid.resolution: raise grid.resolution"
            : "the area the drive covers at grid.resolution: raise grid.resolution or add "
              "a ground truth raster";
    check_run_memory(estimate_run_memory(params.grid, out_local, pixels_per_cell), *available,
                     dataset.root().string(), output_what);
  }

  GlobalGroundMap global_map(out_local);  // the rolling window, stitched
  std::vector<Eigen::Vector3d> contacts;  // for the track correction (local frame)
  BaselineAccumulator baselines(out_local);

  OnlineGroundEstimator<HeightModel<double>> estimator =
      warm ? OnlineGroundEstimator<HeightModel<double>>(vehicle, params, *warm)
           : OnlineGroundEstimator<HeightModel<double>>(vehicle, params);

  const Eigen::Isometry3d& T_base_sensor = desc.sensor.T_base_sensor;
  std::vector<Eigen::Vector3f> world;  // this frame's points, in the LOCAL frame
  std::vector<Eigen::Vector3f> seen;
  std::optional<apps::StereoFrontEnd> stereo;
  if (dataset.is_stereo()) {
    apps::StereoParams stereo_params =
        apps::stereo_params_for(apps::rectified_stereo(*desc.sensor.stereo));
    options.stereo.apply(stereo_params);
    stereo.emplace(dataset, stereo_params, apps::VoParams{}, options.visual_odometry,
                   Eigen::Isometry3d::Identity(), options.stereo.below_ground);
  } else if (options.visual_odometry) {
    throw std::runtime_error(dataset.root().string() +
                             ": visual odometry needs a stereo dataset (sensor type: stereo)");
  }
  constexpr double kAssumedFrameRate = 10.0;  // [Hz] frame times when there is no poses.txt
  const std::string pose_source = options.visual_odometry
                                      ? dataset.root().string() + " (visual odometry)"
                                  : world_frame ? dataset.root().string() + " (world-frame clouds)"
                                                : (dataset.root() / "poses.txt").string();
  // Where the finite points were (local x, y), for the message when none fell on the raster.
  Eigen::Vector2f points_lo = Eigen::Vector2f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector2f points_hi = -points_lo;

  const std::size_t n = dataset.num_frames();
  result.frames_total = n;
  for (std::size_t k = 0; k < n; ++k) {
    io::PointCloudData cloud;
    apps::TimedPose pose;
    try {
      if (stereo) {
        apps::StereoFrame frame_k = stereo->process(k);
        cloud.points = std::move(frame_k.stereo.points);
        pose.T_world_base = frame_k.T_world_base;
        pose.timestamp = dataset.poses().empty() ? static_cast<double>(k) / kAssumedFrameRate
                                                 : dataset.poses()[k].timestamp;
        if (frame_k.vo) result.vo_poses.push_back(pose);
      } else if (world_frame) {
        if (const auto bad = survey.unreadable.find(k); bad != survey.unreadable.end()) {
          throw std::runtime_error(bad->second);  // skipped (the survey pass kept its message)
        }
        cloud = read_cloud(k);
        pose.T_world_base = T_world_survey;
        pose.timestamp = static_cast<double>(k) / kAssumedFrameRate;
      } else {
        cloud = read_cloud(k);
        pose = dataset.poses()[k];
      }
    } catch (const std::exception& e) {
      if (!options.skip_bad_frames) throw;
      ++result.frames_skipped;
      result.skipped_messages.emplace_back(e.what());
      if (options.progress) options.progress(k + 1, n);
      continue;
    }
    const Clock::time_point start = Clock::now();
    const Eigen::Isometry3d T_local_base = frame.to_local(pose.T_world_base);
    // World-frame clouds: only the local frame's shift (the fixed base pose carries none).
    cloud_to_local(
        cloud,
        world_frame ? frame.to_local(Eigen::Isometry3d::Identity()) : T_local_base * T_base_sensor,
        world);
    for (const Eigen::Vector3f& p : world) {
      if (p.allFinite()) {
        points_lo = points_lo.cwiseMin(p.head<2>());
        points_hi = points_hi.cwiseMax(p.head<2>());
      }
    }
    const double transform_ms = ms_since(start);

    UpdateResult update;
    try {
      update = estimator.update_world(world, T_local_base, pose.timestamp);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(
          fmt::format("{}: frame {} ({}): {}", pose_source, k, dataset.frame_names()[k], e.what()));
    }
    UpdateTiming timing = update;
    timing.other_ms += transform_ms;
    timing.total_ms += transform_ms;
    result.timings.push_back(timing);

    // The baselines see the same observations as the estimator: the points in its window now.
    const RollingWindow& window = estimator.grid().window();
    seen.clear();
    for (const Eigen::Vector3f& p : world) {
      if (window.slot_at(p.head<2>().cast<double>())) seen.push_back(p);
    }
    result.points_in_output += baselines.insert(seen);
    global_map.paint(estimator);
    // Where each wheel stood (its contact plane's point), for the track correction; world-frame
    // clouds have no vehicle.
    if (params.track_sigma > 0.0 && !world_frame) {
      const Pose3 T_local_contact = vehicle.contact_pose(T_local_base);
      for (const Position2& w : vehicle.wheels) {
        contacts.push_back(T_local_contact * Eigen::Vector3d(w.x(), w.y(), 0.0));
      }
    }

    ++result.frames;
    result.points += cloud.points.size();
    result.points_read += cloud.points.size() + cloud.dropped_non_finite;
    result.points_non_finite += cloud.dropped_non_finite + update.stats.non_finite;
    result.points_used += update.stats.used;
    result.points_outside_window += update.stats.outside_window;
    if (options.progress) options.progress(k + 1, n);
  }
  if (result.frames == 0 && !result.skipped_messages.empty()) {  // every frame skipped
    throw std::runtime_error(dataset.root().string() + ": no readable frame (all " +
                             std::to_string(n) +
                             " skipped; the first: " + result.skipped_messages.front() + ")");
  }
  if (result.points_in_output == 0) {
    const Eigen::Vector2d shift = frame.origin.head<2>();
    const Eigen::Vector2d raster_lo = out_geometry.origin;
    const Eigen::Vector2d raster_hi =
        raster_lo + out_geometry.resolution * Eigen::Vector2d(out_geometry.cols, out_geometry.rows);
    throw std::runtime_error(fmt::format(
        "{}: nothing estimated: no point fell inside the output raster ({}{}) in any of the {} "
        "frames read ({} points; the finite ones spanned {}); are the {} and the ground truth "
        "in the same world frame?",
        dataset.root().string(), describe_box(raster_lo, raster_hi),
        result.truth ? ", the ground truth's" : "", result.frames, result.points_read,
        describe_box(points_lo.cast<double>() + shift, points_hi.cast<double>() + shift),
        world_frame ? "clouds" : "poses"));
  }
  if (stereo && stereo->vo()) result.vo_fallback_frames = stereo->vo()->fallback_frames();
  result.contact_samples = estimator.builder().samples_added();
  GlobalGroundMap::Layers layers = std::move(global_map).release();
  if (params.track_sigma > 0.0) {
    apply_wheel_track_correction(layers.height, contacts,
                                 TrackCorrectionParams{params.track_sigma, params.track_shrinkage});
  }
  for (std::size_t i = 0; i < layers.height.data.size(); ++i) {
    if (!std::isfinite(layers.height.data[i])) continue;
    ++result.cells_estimated;
    ++result.cells_by_state[state_name(static_cast<GroundState>(layers.state.data[i]))];
  }
  result.ground = frame.to_world(std::move(layers.height), true);
  result.ground_state = std::move(layers.state);
  result.ground_state.geometry = result.ground.geometry;
  result.ground_std = frame.to_world(std::move(layers.height_std), false);
  result.baselines = baselines.maps();
  result.baselines.mean = frame.to_world(std::move(result.baselines.mean), true);
  result.baselines.median = frame.to_world(std::move(result.baselines.median), true);
  result.baselines.minimum = frame.to_world(std::move(result.baselines.minimum), true);
  result.baselines.q10 = frame.to_world(std::move(result.baselines.q10), true);
  result.baselines.q25 = frame.to_world(std::move(result.baselines.q25), true);
  result.baselines.count = frame.to_world(std::move(result.baselines.count), false);
  result.model = estimator.model();
  result.wheel_checks = estimator.builder().map_error();
  result.model_mode = model_mode(result.model);

  if (result.truth) {
    const Grid<float>& truth = *result.truth;
    for (std::size_t i = 0; i < truth.data.size(); ++i) {
      if (!std::isfinite(truth.data[i])) continue;
      ++result.truth_cells;
      if (std::isfinite(result.ground.data[i])) {
        ++result.truth_cells_estimated;
      } else if (result.baselines.count.data[i] >= 1.0F) {
        ++result.cells_observed_without_estimate;
      }
    }
    Evaluation evaluation = evaluate(truth, {&result.baselines.mean, &result.baselines.median,
                                             &result.baselines.minimum, &result.ground});
    const char* names[] = {"mean", "median", "minimum", "proposed"};
    for (std::size_t m = 0; m < evaluation.methods.size(); ++m) {
      result.metrics[names[m]] = evaluation.methods[m];
    }
    result.evaluated_cells = std::move(evaluation.cells);
    // The std's calibration over the truth cells of each state (all of them, not only the
    // common set: bridged cells have no observation, hence no baseline).
    const std::pair<GroundState, const char*> states[] = {{GroundState::kMeasured, "measured"},
                                                          {GroundState::kBridged, "bridged"}};
    for (const auto& [state, name] : states) {
      std::vector<bool> mask(truth.data.size(), false);
      for (std::size_t i = 0; i < mask.size(); ++i) {
        mask[i] = result.ground_state.data[i] == static_cast<std::uint8_t>(state);
      }
      result.calibration[name] =
          calibration(result.ground.data, result.ground_std.data, truth.data, mask);
    }
  }
  for (std::string& w : run_warnings(result, params, vehicle.contact_height)) {
    result.warnings.push_back(std::move(w));
  }
  return result;
}

void cloud_to_local(const io::PointCloudData& cloud,
                    const Eigen::Isometry3d& T_local_sensor,
                    std::vector<Eigen::Vector3f>& out) {
  out.resize(cloud.points.size());
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    out[i] = (T_local_sensor * (cloud.origin + cloud.points[i].cast<double>())).cast<float>();
  }
}

}  // namespace undergrowth::cli
