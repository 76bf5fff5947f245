// SPDX-License-Identifier: BSD-3-Clause
#include "pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <fmt/format.h>

#include "adapters/stereo_dataset.hpp"
#include "adapters/visual_odometry.hpp"
#include "dataset/atomic_file.hpp"
#include "dataset/image_file.hpp"
#include "dataset/json_writer.hpp"
#include "dataset/raster.hpp"
#include "render/render.hpp"
#include "undergrowth/io/height_model_file.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Output geometry without ground truth: the union of every window the estimator can use (its
/// wanted centres, widened by the recentring hysteresis and a cell), snapped to the lattice.
GridGeometry windows_union(const std::vector<apps::TimedPose>& poses, const EstimatorParams& p) {
  const double res = p.grid.resolution;
  const double margin = p.recenter_distance + res;
  const double half_x = 0.5 * p.grid.cols * res + margin;
  const double half_y = 0.5 * p.grid.rows * res + margin;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const apps::TimedPose& pose : poses) {
    const Eigen::Vector2d centre = window_centre(pose.T_world_base, p.window_ahead);
    lo = lo.cwiseMin(centre - Eigen::Vector2d(half_x, half_y));
    hi = hi.cwiseMax(centre + Eigen::Vector2d(half_x, half_y));
  }
  GridGeometry g;
  g.resolution = res;
  if (poses.empty()) return g;
  g.origin = Eigen::Vector2d(std::floor(lo.x() / res) * res, std::floor(lo.y() / res) * res);
  const double cols = std::ceil((hi.x() - g.origin.x()) / res);
  const double rows = std::ceil((hi.y() - g.origin.y()) / res);
  constexpr double kMaxCells = 5e7;  // 200 MB per float layer
  if (cols * rows > kMaxCells) {
    throw std::runtime_error(fmt::format(
        "the drive covers {:.0f} m x {:.0f} m, more than the {:.0f} cells an output raster may "
        "have; add ground truth (whose geometry is then used) or split the dataset",
        cols * res, rows * res, kMaxCells));
  }
  g.cols = static_cast<int>(cols);
  g.rows = static_cast<int>(rows);
  return g;
}

/// The output maps and, per cell, the observation weight behind the value painted there.
struct PaintedMaps {
  Grid<float> height;
  Grid<float> std;
  Grid<float> support;
};

/// Copies the window's estimate onto the output grid (by cell centre) wherever the window has at
/// least as much data behind it as the value already there. A cell keeps the estimate of the
/// window visit that saw it best: a later pass that glimpses it at the window's edge, with little
/// data and few sweeps, does not overwrite it.
void paint(const Grid<float>& height,
           const Grid<float>& std,
           const Grid<float>& count,
           PaintedMaps& out) {
  for (int r = 0; r < height.rows(); ++r) {
    for (int c = 0; c < height.cols(); ++c) {
      const float v = height(r, c);
      if (!std::isfinite(v)) continue;
      const auto cell = out.height.geometry.cell_of(height.geometry.cell_center({c, r}));
      if (!cell || count(r, c) < out.support.at(*cell)) continue;
      out.height.at(*cell) = v;
      out.std.at(*cell) = std(r, c);
      out.support.at(*cell) = count(r, c);
    }
  }
}

struct StageStats {
  double median = 0.0;
  double mean = 0.0;
  double p95 = 0.0;
};

StageStats stats_of(std::vector<double> v) {
  StageStats s;
  if (v.empty()) return s;
  double sum = 0.0;
  for (const double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.median = percentile(v, 50.0);
  s.p95 = percentile(std::move(v), 95.0);
  return s;
}

}  // namespace

PipelineResult run_pipeline(const apps::Dataset& dataset, const PipelineOptions& options) {
  const apps::DatasetDescription& desc = dataset.description();
  VehicleGeometry vehicle;
  vehicle.wheels = desc.vehicle.wheels;
  vehicle.wheel_width = desc.vehicle.wheel_width;
  vehicle.contact_length = desc.vehicle.contact_length;

  EstimatorParams params = options.params;
  std::optional<HeightModel<double>> warm;
  if (options.warm_start) {
    warm = io::load_height_model(*options.warm_start);
    params.model = warm->params();
  }
  params.grid.bin_size = params.model.bin_size;
  params.validate();

  PipelineResult result(HeightModel<double>(params.model));
  result.truth = dataset.load_ground_truth();
  GridGeometry out_geometry;
  if (result.truth) {
    out_geometry = result.truth->geometry;
  } else if (!dataset.poses().empty()) {
    out_geometry = windows_union(dataset.poses(), params);
  } else {
    // Visual odometry without ground truth: poses are unknown until the run, so the output is
    // a fixed kVoRegion x kVoRegion square centred on the start (where VO places frame 0).
    constexpr double kVoRegion = 100.0;  // [m]
    out_geometry.resolution = params.grid.resolution;
    out_geometry.cols = out_geometry.rows =
        static_cast<int>(std::ceil(kVoRegion / params.grid.resolution));
    out_geometry.origin = Eigen::Vector2d::Constant(-0.5 * kVoRegion);
  }
  PaintedMaps painted{make_unknown_grid<float>(out_geometry),
                      make_unknown_grid<float>(out_geometry), Grid<float>(out_geometry, 0.0F)};
  BaselineAccumulator baselines(out_geometry);

  OnlineGroundEstimator<HeightModel<double>> estimator =
      warm ? OnlineGroundEstimator<HeightModel<double>>(vehicle, params, *warm)
           : OnlineGroundEstimator<HeightModel<double>>(vehicle, params);

  const Eigen::Isometry3d& T_base_sensor = desc.sensor.T_base_sensor;
  std::vector<Eigen::Vector3f> world;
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

  const std::size_t n = dataset.num_frames();
  for (std::size_t k = 0; k < n; ++k) {
    io::PointCloudData cloud;
    apps::TimedPose pose;
    try {
      if (stereo) {
        apps::StereoFrame frame = stereo->process(k);
        cloud.points = std::move(frame.stereo.points);
        pose.T_world_base = frame.T_world_base;
        pose.timestamp = dataset.poses().empty() ? static_cast<double>(k) / kAssumedFrameRate
                                                 : dataset.poses()[k].timestamp;
        if (frame.vo) result.vo_poses.push_back(pose);
      } else {
        cloud = dataset.load_cloud(k);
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
    const Eigen::Isometry3f T_world_sensor = (pose.T_world_base * T_base_sensor).cast<float>();
    world.resize(cloud.points.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i)
      world[i] = T_world_sensor * cloud.points[i];
    const double transform_ms = ms_since(start);

    UpdateTiming timing = estimator.update_world(world, pose.T_world_base, pose.timestamp);
    timing.other_ms += transform_ms;
    timing.total_ms += transform_ms;
    result.timings.push_back(timing);

    // The baselines see the same observations as the estimator: the points in its window now.
    const RollingWindow& window = estimator.grid().window();
    seen.clear();
    for (const Eigen::Vector3f& p : world) {
      if (window.slot_at(p.head<2>().cast<double>())) seen.push_back(p);
    }
    baselines.insert(seen);
    paint(estimator.height(), estimator.height_std(), estimator.observation_count(), painted);

    ++result.frames;
    result.points += cloud.points.size();
    result.points_non_finite += cloud.dropped_non_finite;
    if (options.progress) options.progress(k + 1, n);
  }
  if (result.frames == 0 && !result.skipped_messages.empty()) {  // every frame skipped
    throw std::runtime_error(dataset.root().string() + ": no readable frame (all " +
                             std::to_string(n) +
                             " skipped; the first: " + result.skipped_messages.front() + ")");
  }
  if (stereo && stereo->vo()) result.vo_fallback_frames = stereo->vo()->fallback_frames();
  result.ground = std::move(painted.height);
  result.ground_std = std::move(painted.std);
  result.baselines = baselines.maps();
  result.model = estimator.model();

  if (result.truth) {
    const Grid<float>& truth = *result.truth;
    std::vector<bool> mask(truth.data.size(), false);
    const std::vector<const Grid<float>*> methods{&result.baselines.mean, &result.baselines.median,
                                                  &result.baselines.minimum, &result.ground};
    for (std::size_t i = 0; i < mask.size(); ++i) {
      if (!std::isfinite(truth.data[i]) || result.baselines.count.data[i] < 1.0F) continue;
      bool all = true;
      for (const Grid<float>* m : methods) all = all && std::isfinite(m->data[i]);
      mask[i] = all;
      if (!std::isfinite(result.ground.data[i])) ++result.cells_observed_without_estimate;
    }
    const char* names[] = {"mean", "median", "minimum", "proposed"};
    for (std::size_t m = 0; m < methods.size(); ++m) {
      result.metrics[names[m]] = error_metrics(methods[m]->data, truth.data, mask);
    }
  }
  return result;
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
    std::vector<double> v;
    v.reserve(timings.size());
    for (const UpdateTiming& t : timings) v.push_back(t.*field);
    const StageStats st = stats_of(v);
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
  w.end_object().end_object();
  return w.str();
}

void write_run_outputs(const std::filesystem::path& out, const PipelineResult& result) {
  std::filesystem::create_directories(out);
  apps::write_raster_tif(out / "ground.tif", result.ground);
  apps::write_raster_tif(out / "ground_std.tif", result.ground_std);
  apps::write_raster_tif(out / "baseline_mean.tif", result.baselines.mean);
  apps::write_raster_tif(out / "baseline_median.tif", result.baselines.median);
  apps::write_raster_tif(out / "baseline_min.tif", result.baselines.minimum);
  apps::write_grid_yaml(out / "ground.yaml", result.ground.geometry);
  const render::ColorScale scale =
      render::robust_scale({&result.ground}, 1.0, 99.0, "ground height [m]");
  render::MapStyle style;
  style.title = "Estimated ground height (undergrowth)";
  apps::write_png_atomically(out / "ground.png",
                             render::draw_height_map(result.ground, scale, style));
  apps::write_text_atomically(out / "timing.json", timing_json(result.timings));
  io::save_height_model(out / "height_model.txt", result.model);
  if (result.truth) apps::write_text_atomically(out / "metrics.json", metrics_json(result));
  if (!result.vo_poses.empty()) apps::write_tum_poses(out / "poses_vo.txt", result.vo_poses);
}

}  // namespace undergrowth::cli
