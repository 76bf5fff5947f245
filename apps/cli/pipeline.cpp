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
#include "dataset/atomic_file.hpp"
#include "dataset/image_file.hpp"
#include "dataset/json_writer.hpp"
#include "dataset/raster.hpp"
#include "memory_estimate.hpp"
#include "render/render.hpp"
#include "run_summary.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/io/height_model_file.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// The run's local frame: local = world - origin, a translation applied in double to every pose
/// before anything is cast to float (see pipeline.hpp).
struct LocalFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();

  [[nodiscard]] Eigen::Isometry3d to_local(const Eigen::Isometry3d& T_world_x) const {
    Eigen::Isometry3d T = T_world_x;
    T.translation() -= origin;
    return T;
  }
  /// A local-frame grid in the world: origin shifted back; with `heights`, values too (in
  /// double, then float, which holds a world height to ~1e-4 m below 1000 m).
  [[nodiscard]] Grid<float> to_world(Grid<float> grid, bool heights) const {
    grid.geometry.origin += origin.head<2>();
    if (heights) {
      for (float& v : grid.data) {
        if (std::isfinite(v)) v = static_cast<float>(static_cast<double>(v) + origin.z());
      }
    }
    return grid;
  }
};

/// Output geometry without ground truth: the union of every window the estimator can use (its
/// wanted centres, widened by the recentring hysteresis and a cell), snapped to the local
/// frame's lattice (cell edges at k * resolution), in the local frame.
GridGeometry windows_union(const std::vector<apps::TimedPose>& poses,
                           const EstimatorParams& p,
                           const VehicleGeometry& vehicle,
                           const LocalFrame& frame) {
  const double res = p.grid.resolution;
  const double margin = p.recenter_distance + res;
  const double half_x = 0.5 * p.grid.cols * res + margin;
  const double half_y = 0.5 * p.grid.rows * res + margin;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const apps::TimedPose& pose : poses) {
    const Eigen::Vector2d centre =
        window_centre(vehicle.contact_pose(frame.to_local(pose.T_world_base)), p.window_ahead);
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

/// What the first pass over a world-frame dataset's clouds found.
struct Survey {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;  ///< Box of the finite points, world x, y [m].
  std::size_t finite = 0;    ///< Finite points.
  double median_z = 0.0;     ///< Median of their world z, to z_bin [m].
  double z_bin = 0.01;       ///< Resolution of median_z [m]: 1 cm, coarser for huge z ranges.
  std::map<std::size_t, std::string> unreadable;  ///< Frame -> error (--skip-bad-frames).
};

/// Reads every cloud once (one in memory at a time): the box of the finite points and the median
/// of their z, from a sparse histogram of 1 cm bins, merged pairwise (bins twice as wide)
/// whenever it holds more than kMaxZBins bins, so its memory stays bounded whatever the data.
template <typename ReadCloud>
Survey survey_clouds(const apps::Dataset& dataset, const ReadCloud& read_cloud, bool skip_bad) {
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

/// The estimator's window for a world-frame run: cells of `resolution` covering a raster of
/// `width` x `height` [m] (cols, rows). `what` names the raster in the message.
/// @throws std::runtime_error beyond GroundGridParams' cell-count bound.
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

/// The output maps and, per cell, the observation weight behind the value painted there and the
/// GroundState of the estimator's cell that painted it (0, unknown, where never painted).
struct PaintedMaps {
  Grid<float> height;
  Grid<float> std;
  Grid<float> support;
  Grid<std::uint8_t> state;
};

/// Copies the window's estimate onto the output grid (by cell centre) wherever the window has at
/// least as much data behind it as the value already there. A cell keeps the estimate of the
/// window visit that saw it best: a later pass that glimpses it at the window's edge, with little
/// data and few sweeps, does not overwrite it.
void paint(const OnlineGroundEstimator<HeightModel<double>>& estimator, PaintedMaps& out) {
  const Grid<float> height = estimator.height();
  const Grid<float> std = estimator.height_std();
  const Grid<float> count = estimator.observation_count();
  const Grid<std::uint8_t> state = estimator.cell_states();
  for (int r = 0; r < height.rows(); ++r) {
    for (int c = 0; c < height.cols(); ++c) {
      const float v = height(r, c);
      if (!std::isfinite(v)) continue;
      const auto cell = out.height.geometry.cell_of(height.geometry.cell_center({c, r}));
      if (!cell || count(r, c) < out.support.at(*cell)) continue;
      out.height.at(*cell) = v;
      out.std.at(*cell) = std(r, c);
      out.support.at(*cell) = count(r, c);
      out.state.at(*cell) = state(r, c);
    }
  }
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

std::string percent(double fraction) {
  return fmt::format("{:.1f} %", 100.0 * fraction);
}

/// The run's warnings (thresholds in pipeline.hpp).
void add_warnings(PipelineResult& r, const EstimatorParams& params, double contact_height) {
  if (r.world_frame) {
    r.warnings.push_back(world_frame_warning(r.warm_start_weight > 0.0 ? "warm-start" : "prior"));
  }
  if (r.frames_skipped > 0) {
    r.warnings.push_back(
        fmt::format("{} of {} frames were skipped (unreadable)", r.frames_skipped, r.frames_total));
  }
  if (r.truth && r.truth_cells > 0) {
    const double coverage =
        static_cast<double>(r.truth_cells_estimated) / static_cast<double>(r.truth_cells);
    if (coverage < kWarnTruthCoverage) {
      r.warnings.push_back(fmt::format(
          "only {} of the ground truth's {} cells got an estimate (below {}): the metrics "
          "describe a small part of the truth; does the drive cover the truth raster?",
          percent(coverage), r.truth_cells, percent(kWarnTruthCoverage)));
    }
  }
  const double learned = static_cast<double>(r.contact_samples) + r.warm_start_weight;
  if (r.world_frame) {
    // No wheel contact by construction (said above); no base frame whose height could be off.
  } else if (learned < kWarnContactSamples) {
    r.warnings.push_back(fmt::format(
        "the height model learned from {} wheel-contact samples{} (fewer than {:.0f}), so the "
        "map rests on the {} model; {}",
        r.contact_samples,
        r.warm_start_weight > 0.0
            ? fmt::format(" and a warm start of weight {:.0f}", r.warm_start_weight)
            : std::string(),
        kWarnContactSamples, r.warm_start_weight > 0.0 ? "warm-start" : "prior",
        params.learn_model ? "did the wheels drive over ground the sensor had seen?"
                           : "learning is off (learn_model: false)"));
  } else if (std::abs(r.model_mode) > kWarnModelMode) {
    r.warnings.push_back(fmt::format(
        "the learned height model's mode sits {:+.0f} mm from the wheels' contact plane (more "
        "than {:.0f} mm): is the base frame's origin {} the ground? Set vehicle.contact_height "
        "in dataset.yaml (now {} m) to the base-frame z of the ground under the wheels "
        "(docs/dataset-format.md)",
        1000.0 * r.model_mode, 1000.0 * kWarnModelMode, r.model_mode < 0.0 ? "above" : "below",
        contact_height));
  }
  if (r.points_read > 0) {
    const auto read = static_cast<double>(r.points_read);
    const double outside = static_cast<double>(r.points_outside_window) / read;
    if (outside > kWarnOutsideWindow) {
      r.warnings.push_back(fmt::format(
          "{} of the {} points fell outside the estimator's window (more than {}) and were not "
          "used: {}",
          percent(outside), r.points_read, percent(kWarnOutsideWindow),
          r.world_frame ? "the clouds reach far beyond the ground truth's raster (the window)"
                        : "check T_base_sensor and the poses, or the window size"));
    }
    const double non_finite = static_cast<double>(r.points_non_finite) / read;
    if (non_finite > kWarnNonFinite) {
      r.warnings.push_back(
          fmt::format("{} of the {} points were non-finite (more than {}) and "
                      "were dropped",
                      percent(non_finite), r.points_read, percent(kWarnNonFinite)));
    }
  }
}

/// "x [a, b], y [c, d] m" of a box, or "nowhere" for an empty one.
std::string describe_box(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  if (!(lo.x() <= hi.x() && lo.y() <= hi.y())) return "nowhere";
  return fmt::format("x [{:.3f}, {:.3f}], y [{:.3f}, {:.3f}] m", lo.x(), hi.x(), lo.y(), hi.y());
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
  result.started = started;
  result.warm_start_loaded_weight = warm ? warm->sample_weight() : 0.0;
  if (warm) warm->cap_sample_weight(params.warm_start_weight);  // as the estimator will
  result.warm_start_weight = warm ? warm->sample_weight() : 0.0;
  result.truth = dataset.load_ground_truth();
  // The local frame (pipeline.hpp): x, y at the truth's origin, else at the first pose (so a
  // shifted copy of a dataset is the same run), z at the first pose's contact plane (the ground
  // under the wheels) on the bin lattice.
  // World-frame clouds: x, y at the truth's origin, else at the points' box's corner on the
  // resolution lattice; z at the points' median z on the bin lattice.
  LocalFrame frame;
  Survey survey;
  if (world_frame) {
    survey = survey_clouds(dataset, read_cloud, options.skip_bad_frames);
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
    frame.origin.head<2>() = result.truth ? result.truth->geometry.origin
                                          : Eigen::Vector2d(std::floor(survey.lo.x() / res) * res,
                                                            std::floor(survey.lo.y() / res) * res);
    const double bin = params.model.bin_size;
    frame.origin.z() = bin * std::round(survey.median_z / bin);
  } else if (result.truth) {
    frame.origin.head<2>() = result.truth->geometry.origin;
  } else if (!dataset.poses().empty()) {
    frame.origin.head<2>() = dataset.poses().front().T_world_base.translation().head<2>();
  }
  if (!world_frame && !dataset.poses().empty()) {
    const double z = vehicle.contact_pose(dataset.poses().front().T_world_base).translation().z();
    const double bin = params.model.bin_size;
    frame.origin.z() = bin * std::round(z / bin);
  }
  if (!frame.origin.allFinite()) frame.origin.setZero();  // the estimator names the bad pose
  result.origin = frame.origin;
  GridGeometry out_local;  // the output raster in the local frame
  if (result.truth) {
    out_local = result.truth->geometry;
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
    out_local = windows_union(dataset.poses(), params, vehicle, frame);
  } else {
    // Visual odometry without ground truth: poses are unknown until the run, so the output is
    // a fixed kVoRegion x kVoRegion square centred on the start (where VO places frame 0).
    constexpr double kVoRegion = 100.0;  // [m]
    out_local.resolution = params.grid.resolution;
    out_local.cols = out_local.rows =
        static_cast<int>(std::ceil(kVoRegion / params.grid.resolution));
    out_local.origin = Eigen::Vector2d::Constant(-0.5 * kVoRegion);
  }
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
    T_world_survey.translation() =
        frame.origin + Eigen::Vector3d(out_local.origin.x() + res * (cols / 2 + 0.5),
                                       out_local.origin.y() + res * (rows / 2 + 0.5),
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

  PaintedMaps painted{make_unknown_grid<float>(out_local), make_unknown_grid<float>(out_local),
                      Grid<float>(out_local, 0.0F),
                      Grid<std::uint8_t>(out_local, static_cast<std::uint8_t>(0))};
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
    paint(estimator, painted);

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
  for (std::size_t i = 0; i < painted.height.data.size(); ++i) {
    if (!std::isfinite(painted.height.data[i])) continue;
    ++result.cells_estimated;
    ++result.cells_by_state[state_name(static_cast<GroundState>(painted.state.data[i]))];
  }
  result.ground = frame.to_world(std::move(painted.height), true);
  result.ground_state = std::move(painted.state);
  result.ground_state.geometry = result.ground.geometry;
  result.ground_std = frame.to_world(std::move(painted.std), false);
  result.baselines = baselines.maps();
  result.baselines.mean = frame.to_world(std::move(result.baselines.mean), true);
  result.baselines.median = frame.to_world(std::move(result.baselines.median), true);
  result.baselines.minimum = frame.to_world(std::move(result.baselines.minimum), true);
  result.baselines.count = frame.to_world(std::move(result.baselines.count), false);
  result.model = estimator.model();
  result.model_mode = model_mode(result.model);

  if (result.truth) {
    const Grid<float>& truth = *result.truth;
    std::vector<bool> mask(truth.data.size(), false);
    const std::vector<const Grid<float>*> methods{&result.baselines.mean, &result.baselines.median,
                                                  &result.baselines.minimum, &result.ground};
    for (std::size_t i = 0; i < mask.size(); ++i) {
      if (!std::isfinite(truth.data[i])) continue;
      ++result.truth_cells;
      if (std::isfinite(result.ground.data[i])) ++result.truth_cells_estimated;
      if (result.baselines.count.data[i] < 1.0F) continue;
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
  add_warnings(result, params, vehicle.contact_height);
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

std::string world_frame_warning(const std::string& model) {
  return "clouds in the world frame: no trajectory, the height model is the " + model +
         " model (no wheel contact)";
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

std::vector<std::string> write_run_outputs(const std::filesystem::path& out,
                                           const PipelineResult& result) {
  std::filesystem::create_directories(out);
  std::vector<std::string> written;
  const auto wrote = [&](const char* name) {
    written.emplace_back(name);
  };
  apps::write_raster_tif(out / "ground.tif", result.ground);
  wrote("ground.tif");
  apps::write_raster_tif(out / "ground_std.tif", result.ground_std);
  wrote("ground_std.tif");
  apps::write_raster_tif(out / "ground_state.tif", result.ground_state);
  wrote("ground_state.tif");
  apps::write_raster_tif(out / "baseline_mean.tif", result.baselines.mean);
  wrote("baseline_mean.tif");
  apps::write_raster_tif(out / "baseline_median.tif", result.baselines.median);
  wrote("baseline_median.tif");
  apps::write_raster_tif(out / "baseline_min.tif", result.baselines.minimum);
  wrote("baseline_min.tif");
  apps::write_grid_yaml(out / "ground.yaml", result.ground.geometry);
  wrote("ground.yaml");
  const render::ColorScale scale =
      render::robust_scale({&result.ground}, 1.0, 99.0, "ground height [m]");
  render::MapStyle style;
  style.title = "Estimated ground height (undergrowth)";
  // 6 px per cell, fewer for large maps: the longer side stays within 4800 px (one pixel per
  // cell beyond), so a large raster costs a bounded image, not gigabytes.
  style.pixels_per_cell =
      std::min(style.pixels_per_cell, render::fit_pixels_per_cell(result.ground.geometry, 4800));
  apps::write_png_atomically(out / "ground.png",
                             render::draw_height_map(result.ground, scale, style));
  wrote("ground.png");
  apps::write_text_atomically(out / "timing.json", timing_json(result.timings));
  wrote("timing.json");
  io::save_height_model(out / "height_model.txt", result.model);
  wrote("height_model.txt");
  if (result.truth) {
    apps::write_text_atomically(out / "metrics.json", metrics_json(result));
    wrote("metrics.json");
  }
  if (!result.vo_poses.empty()) {
    apps::write_tum_poses(out / "poses_vo.txt", result.vo_poses);
    wrote("poses_vo.txt");
  }
  write_run_summary(out, result, written);
  written.emplace_back(kSummaryFile);
  return written;
}

}  // namespace undergrowth::cli
