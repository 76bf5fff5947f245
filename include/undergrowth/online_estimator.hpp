// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// OnlineGroundEstimator: what a robot stack calls once per frame. It composes the height model
/// (HeightModel, paper 3.1), its wheel-contact builder (WheelContactModelBuilder, 3.1) and the
/// sampled ground grid (GroundGrid, 3.2). Per update, in this order:
///   1. track the frame's points for the model builder,              } model construction
///   2. learn from the wheel contacts since the last update, the     }
///      previous update's map giving the relief under each patch,    }
///   3. recentre the grid window ahead of the vehicle,               (other)
///   4. add the frame to the cells' histograms,                      histograms
///   5. initialise new cells by brute force,                         initialisation
///   6. resample (Metropolis-within-Gibbs).                          resampling
/// UpdateTiming reports the stages as the paper's Table 2 does.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/traits/strided.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_checked_error.hpp"
#include "undergrowth/wheel_contact_model_builder.hpp"
#include "undergrowth/wheel_track_correction.hpp"

namespace undergrowth {

/// A point source that applies a rigid transform to another point source on the fly, without
/// copying it: point(i) = T * traits::point(source, i), weights passed through. Non-owning: the
/// source must outlive the view. Non-finite points stay non-finite (consumers skip them).
template <typename Source>
struct TransformedPointView {
  const Source* source = nullptr;
  Pose3 T = Pose3::Identity();  ///< T_<to>_<from>: maps the source's frame into the view's.
};

/// Makes a TransformedPointView of `source` (frame `from`) seen in frame `to`: T = T_to_from.
template <typename Source>
TransformedPointView<Source> transformed(const Source& source, const Pose3& T_to_from) {
  traits::require_point_source<Source>();
  return {&source, T_to_from};
}

namespace traits {
template <typename Source>
struct PointSource<TransformedPointView<Source>> {
  static std::size_t size(const TransformedPointView<Source>& v) { return traits::size(*v.source); }
  static Eigen::Vector3d point(const TransformedPointView<Source>& v, std::size_t i) {
    const Eigen::Vector3d p = traits::point(*v.source, i);
    return v.T * p;
  }
  static double weight(const TransformedPointView<Source>& v, std::size_t i) {
    return traits::weight(*v.source, i);
  }
};
}  // namespace traits

/// Parameters of OnlineGroundEstimator. Lengths [m].
struct EstimatorParams {
  HeightModelParams model;     ///< Used when no warm-start model is given.
  ModelBuilderParams builder;  ///< Wheel-contact learning (paper 3.1).
  GroundGridParams grid;       ///< Grid and sampler (paper 3.2); grid.bin_size == model.bin_size.
  /// The window is centred this far ahead of the base origin (moved onto the wheels' contact
  /// plane, VehicleGeometry::contact_pose) along its heading (projected onto the horizontal),
  /// "placed where the sensor sees well" (paper 3.2). Default: the 10 m window spans from 4 m
  /// behind the base to 6 m ahead (4.1 m ahead of the example vehicle's front axle).
  double window_ahead = 1.0;
  /// The window scrolls when its wanted centre is at least this far from where it was last
  /// centred; 0 scrolls on every update. Scrolling copies nothing (rolling window), so this only
  /// trades how many cells enter at once against how far the window lags.
  double recenter_distance = 0.5;
  /// Learn the model from wheel contacts. false: the model stays as given (prior or warm start)
  /// and no points are tracked.
  bool learn_model = true;
  /// World x, y of the grid lattice's anchor: cell edges lie at anchor + k * resolution. Set it
  /// to a ground-truth raster's origin to align the maps with it.
  Position2 grid_anchor = Position2::Zero();
  /// A warm-start model enters with at most this sample weight (HeightModel::cap_sample_weight:
  /// its counts are scaled down, its shape kept), so a new field's own wheel contacts outweigh
  /// it after a few metres. Default: what 1-4 m of driving teaches the example vehicle (measured
  /// 2,300 contact samples per metre with the simulated stereo rig at its default density, 560
  /// at data/tiny_stubble's quarter density), twice the 1000 samples `run` wants before it calls
  /// a model learned. +infinity: the loaded weight as saved. > 0.
  double warm_start_weight = 2000.0;
  /// height_std() is at least the map error the wheels measured at the cell's depth
  /// (WheelCheckedError: the median return above the estimate), which matters where the ground
  /// is hidden. false: the sampler's std alone (the paper).
  bool std_from_wheels = true;
  /// The survey map (GlobalGroundMap, as `run` and `evaluate` write it) is corrected by the
  /// wheels' tracks (wheel_track_correction()) with this kernel std [m]; 0: off (the default).
  /// The online estimator itself does not use it.
  double track_sigma = 0.0;
  /// TrackCorrectionParams::shrinkage of that correction [contacts], >= 0.
  double track_shrinkage = 20.0;

  /// The paper's estimator (sections 3.1, 3.2): its data term for every cell
  /// (GroundGridParams::use_paper_data_term()), its model samples, taken against the contact
  /// plane alone (builder.relief_cap = 0), the sampler's std (std_from_wheels = false) and no
  /// track correction (track_sigma = 0). The rest of the configuration is kept.
  void use_paper_form() noexcept {
    grid.use_paper_data_term();
    builder.relief_cap = 0.0;
    std_from_wheels = false;
    track_sigma = 0.0;
  }

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    model.validate();
    builder.validate();
    grid.validate();
    if (std::abs(grid.bin_size - model.bin_size) > 1e-12 * model.bin_size) {
      throw std::invalid_argument("EstimatorParams: grid.bin_size must equal model.bin_size");
    }
    if (!(std::abs(window_ahead) <= 1000.0)) {
      throw std::invalid_argument("EstimatorParams.window_ahead must be in [-1000, 1000]");
    }
    if (!(recenter_distance >= 0.0 && recenter_distance <= 1000.0)) {
      throw std::invalid_argument("EstimatorParams.recenter_distance must be in [0, 1000]");
    }
    if (!(std::abs(grid_anchor.x()) <= 1e8 && std::abs(grid_anchor.y()) <= 1e8)) {
      throw std::invalid_argument(
          "EstimatorParams.grid_anchor must be in [-1e8, 1e8] (each of x, y)");
    }
    if (!(track_sigma >= 0.0 && track_sigma <= TrackCorrectionParams::kMaxSigma)) {
      throw std::invalid_argument("EstimatorParams.track_sigma must be in [0, 100]");
    }
    if (!(track_shrinkage >= 0.0 && track_shrinkage <= TrackCorrectionParams::kMaxShrinkage)) {
      throw std::invalid_argument("EstimatorParams.track_shrinkage must be in [0, 1e9]");
    }
    if (!(warm_start_weight > 0.0)) {
      throw std::invalid_argument(
          "EstimatorParams.warm_start_weight must be > 0 (+inf: no cap), got " +
          std::to_string(warm_start_weight));
    }
  }
};

/// Where the estimator wants its window centre for base pose T_world_base: `ahead` metres ahead
/// of the base origin along its heading projected onto the horizontal (the base origin itself
/// when the base x axis is vertical). World x, y [m].
inline Position2 window_centre(const Pose3& T_world_base, double ahead) {
  const Eigen::Vector3d ex = T_world_base.linear().col(0);
  Position2 heading(ex.x(), ex.y());
  const double norm = heading.norm();
  heading = norm > 1e-6 ? Position2(heading / norm) : Position2::Zero();
  const Position2 base = T_world_base.translation().head<2>();
  return base + ahead * heading;
}

/// Wall-clock time of one update's stages [ms] (paper Table 2). other_ms is the rest (pose checks,
/// the non-finite count, recentring); total_ms is the whole update. histogram_ms is
/// GroundGrid::add_frame: binning, counting sort, expiry of the oldest frame, the histogram
/// update and the refresh of bounds and cell states (robust low bins included).
struct UpdateTiming {
  double model_construction_ms = 0.0;  ///< Tracking points + learning from wheel contacts.
  double histogram_ms = 0.0;           ///< Adding the frame to the cell histograms.
  double initialisation_ms = 0.0;      ///< Brute-force initialisation of new cells.
  double resampling_ms = 0.0;          ///< Metropolis-within-Gibbs sweeps.
  double other_ms = 0.0;
  double total_ms = 0.0;
  /// Process CPU time (std::clock: all threads) of the same stages [ms]; with threads == 1 it is
  /// the stage's work, less disturbed than wall time by other processes on the cores.
  double model_construction_cpu_ms = 0.0;
  double histogram_cpu_ms = 0.0;
  double initialisation_cpu_ms = 0.0;
  double resampling_cpu_ms = 0.0;
  double total_cpu_ms = 0.0;
};

/// What one update did with its points. points == used + non_finite + outside_window.
struct UpdateStats {
  std::size_t points = 0;      ///< Points in the frame.
  std::size_t used = 0;        ///< Binned into the window's cells.
  std::size_t non_finite = 0;  ///< Skipped: a non-finite coordinate or weight.
  /// Skipped although finite: outside the window, beyond its height range, or of weight <= 0.
  std::size_t outside_window = 0;
  std::size_t contact_samples = 0;  ///< Wheel-contact samples the model learned in this update.
};

/// The result of an update: its stage timings (it converts to UpdateTiming, so callers that
/// only want those keep compiling) and what it did with the points.
struct UpdateResult : UpdateTiming {
  UpdateStats stats;
};

namespace detail {
/// Checks a point source's layout before an update reads it (overloads per source type; most
/// sources cannot be malformed). `what` names the argument in the message.
template <typename Source>
void check_point_source(const Source& /*source*/, const char* /*what*/) {}

inline void check_point_source(const StridedPointView& view, const char* what) {
  try {
    view.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("OnlineGroundEstimator::update: ") + what + ": " +
                                e.what());
  }
}

template <typename Source>
void check_point_source(const TransformedPointView<Source>& view, const char* what) {
  if (view.source == nullptr) {
    throw std::invalid_argument(std::string("OnlineGroundEstimator::update: ") + what +
                                ": TransformedPointView has no source");
  }
  check_point_source(*view.source, what);
}

/// Throws std::invalid_argument unless `T` is finite and rigid: |R^T R - I| <= 1e-6 (largest
/// element), det R > 0 and last row 0 0 0 1. `name` names the argument.
inline void check_rigid_pose(const Pose3& T, const char* name) {
  const std::string where = std::string("OnlineGroundEstimator::update: ") + name;
  if (!T.matrix().allFinite()) throw std::invalid_argument(where + " is not finite");
  const Eigen::Matrix3d R = T.linear();
  const double orthonormality =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orthonormality <= 1e-6)) {
    throw std::invalid_argument(where + ": the rotation is not orthonormal (|R^T R - I| = " +
                                std::to_string(orthonormality) + " > 1e-6)");
  }
  if (!(R.determinant() > 0.0)) {
    throw std::invalid_argument(where + ": the rotation is a reflection (det R < 0)");
  }
  if (T.matrix().row(3) != Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)) {
    throw std::invalid_argument(where + ": the last row is not 0 0 0 1");
  }
}
}  // namespace detail

/// The online pipeline. Not thread-safe (the grid may use its own worker threads inside an
/// update); const queries may run concurrently with each other. Movable, not copyable.
template <typename Model = HeightModel<double>>
class OnlineGroundEstimator {
 public:
  /// Starts from the prior model params.model.
  /// @throws std::invalid_argument for an invalid vehicle or params.
  OnlineGroundEstimator(const VehicleGeometry& vehicle, const EstimatorParams& params)
      : OnlineGroundEstimator(vehicle, params, Model((params.validate(), params.model))) {}

  /// Starts from a given model (e.g. io::load_height_model() of an earlier run), its sample
  /// weight capped at params.warm_start_weight (Model::cap_sample_weight); params.model is then
  /// ignored, but the model's bin size must equal params.grid.bin_size.
  /// @throws std::invalid_argument for an invalid vehicle or params, or mismatched bin sizes.
  OnlineGroundEstimator(const VehicleGeometry& vehicle,
                        const EstimatorParams& params,
                        Model warm_start_model)
      : params_(checked(params, warm_start_model)),
        model_(std::move(warm_start_model)),
        builder_(vehicle, params_.builder),
        grid_(params_.grid, params_.grid_anchor) {
    model_.cap_sample_weight(params_.warm_start_weight);
  }

  /// One frame of points in the SENSOR frame, with T_world_sensor (= T_world_base *
  /// T_base_sensor, the caller's) and the base pose at the same time [s]. The points are
  /// transformed on the fly (no copy); non-finite points are skipped and counted.
  /// @throws std::invalid_argument naming the argument (nothing changes then): a pose that is
  /// not finite or not rigid (see update_world), a base pose that is not upright, a time that is
  /// not finite or earlier than the previous update's, or a malformed point source (a
  /// StridedPointView with stride 0, fields past the stride, or null data and nonzero count).
  template <typename Source>
  UpdateResult update(const Source& points_sensor,
                      const Pose3& T_world_sensor,
                      const Pose3& T_world_base,
                      double time);

  /// One frame of points already in the WORLD frame.
  /// @throws std::invalid_argument naming the argument (nothing changes then):
  ///   - T_world_base not finite, or not rigid (|R^T R - I| > 1e-6, det R < 0, or a last row
  ///     other than 0 0 0 1);
  ///   - T_world_base not upright: its z axis more than kMaxBaseTilt (60 deg) from world up --
  ///     the base frame has z up on the ground, so this catches a sensor pose (a camera's z
  ///     looks forward) passed as the base pose, and a y-up or z-down world frame;
  ///   - the window centre (window_ahead ahead of T_world_base) more than 1e8 m from grid_anchor
  ///     in x or y (RollingWindow::kMaxOffset);
  ///   - time not finite, or earlier than the previous update's (equal is fine);
  ///   - a malformed point source (see update()).
  template <typename Source>
  UpdateResult update_world(const Source& points_world, const Pose3& T_world_base, double time);

  /// The largest angle [rad] between T_world_base's z axis and world up that update() accepts.
  static constexpr double kMaxBaseTilt = 60.0 * 3.14159265358979323846 / 180.0;

  [[nodiscard]] const EstimatorParams& params() const noexcept { return params_; }
  /// The height model as learned so far (save it with io::save_height_model() for a warm start).
  [[nodiscard]] const Model& model() const noexcept { return model_; }
  [[nodiscard]] const GroundGrid<Model>& grid() const noexcept { return grid_; }
  [[nodiscard]] const WheelContactModelBuilder<Model>& builder() const noexcept { return builder_; }
  /// Updates since construction.
  [[nodiscard]] std::size_t frames() const noexcept { return frames_; }
  /// Bytes held by the grid and the model builder (capacities included).
  [[nodiscard]] std::size_t memory_bytes() const noexcept {
    return grid_.memory_bytes() + builder_.memory_bytes();
  }

  /// Ground height [m] on the current window (grid().geometry()); NaN where unknown.
  [[nodiscard]] Grid<float> height() const { return grid_.height(); }
  /// Per-cell uncertainty [m]: the std of the averaged samples (GroundGrid::height_std()), and
  /// with params.std_from_wheels, where the cell has data, at least the map error the wheels
  /// measured at the cell's depth (WheelCheckedError::error_std() of
  /// GroundGrid::return_depth()); NaN where unknown.
  [[nodiscard]] Grid<float> height_std() const {
    Grid<float> out = grid_.height_std();
    const WheelCheckedError& checks = builder_.map_error();
    if (!params_.std_from_wheels || !checks.has_floor()) return out;
    const Grid<float> depth = grid_.return_depth();
    for (std::size_t i = 0; i < out.data.size(); ++i) {
      if (!std::isfinite(out.data[i])) continue;
      out.data[i] = std::max(out.data[i], static_cast<float>(checks.error_std(depth.data[i])));
    }
    return out;
  }
  /// Sum of point weights per cell on the current window.
  [[nodiscard]] Grid<float> observation_count() const { return grid_.observation_count(); }
  /// Per-cell GroundState (ground_state.hpp) on the current window, the geometry of height():
  /// 0 (unknown) exactly where height() is NaN; 1 (measured) where the cell has observations
  /// of its own (after an update: exactly where observation_count() > 0); 2 (bridged) where it
  /// has none but lies between data (GroundGridParams::bridge_between_data) within
  /// bridge_radius (Chebyshev, cells); 3 (frozen) where its
  /// data (a bridged cell's: its neighbours') expired (horizon_frames) or scrolled out of
  /// the window, its last estimate kept.
  [[nodiscard]] Grid<std::uint8_t> cell_states() const { return grid_.cell_states(); }

 private:
  static const EstimatorParams& checked(const EstimatorParams& params, const Model& model) {
    params.validate();
    if (std::abs(model.bin_size() - params.grid.bin_size) > 1e-12 * params.grid.bin_size) {
      throw std::invalid_argument(
          "OnlineGroundEstimator: the model's bin size must equal params.grid.bin_size");
    }
    return params;
  }

  static void check_base_pose(const Pose3& T_world_base) {
    detail::check_rigid_pose(T_world_base, "T_world_base");
    const double up = T_world_base.linear()(2, 2);  // z axis . world up
    if (!(up >= std::cos(kMaxBaseTilt))) {
      const double deg =
          std::acos(std::max(-1.0, std::min(1.0, up))) * 180.0 / 3.14159265358979323846;
      throw std::invalid_argument(
          "OnlineGroundEstimator::update: T_world_base: the base's z axis is " +
          std::to_string(static_cast<int>(std::lround(deg))) +
          " deg from world up (more than 60); is it the sensor pose, or a world frame whose z "
          "is not up?");
    }
  }

  /// The window can only be placed within RollingWindow::kMaxOffset (1e8 m) of grid_anchor.
  void check_window_centre(const Pose3& T_world_base) const {
    const Position2 d = window_centre(T_world_base, params_.window_ahead) - params_.grid_anchor;
    if (!(std::abs(d.x()) <= RollingWindow::kMaxOffset &&
          std::abs(d.y()) <= RollingWindow::kMaxOffset)) {
      throw std::invalid_argument(
          "OnlineGroundEstimator::update: T_world_base: the window centre is more than 1e8 m "
          "from grid_anchor (x or y)");
    }
  }

  /// Centres the window window_ahead metres ahead of the contact frame (the base moved onto the
  /// contact plane) along its horizontal heading, when that point has moved recenter_distance
  /// from the last centre (always the first time).
  void recenter(const Pose3& T_world_base) {
    const Position2 wanted =
        window_centre(builder_.vehicle().contact_pose(T_world_base), params_.window_ahead);
    if (!centred_ || (wanted - centre_).norm() >= params_.recenter_distance) {
      grid_.center_on(wanted);
      centre_ = wanted;
      centred_ = true;
    }
  }

  EstimatorParams params_;
  Model model_;
  WheelContactModelBuilder<Model> builder_;
  GroundGrid<Model> grid_;
  Position2 centre_ = Position2::Zero();
  bool centred_ = false;
  std::size_t frames_ = 0;
  double last_time_ = -std::numeric_limits<double>::infinity();  ///< Of the last update [s].
};

// Defined outside the class (so not inline): the explicit instantiation declarations at the end
// of this header then keep them out of a user's translation unit.
template <typename Model>
template <typename Source>
UpdateResult OnlineGroundEstimator<Model>::update(const Source& points_sensor,
                                                  const Pose3& T_world_sensor,
                                                  const Pose3& T_world_base,
                                                  double time) {
  traits::require_point_source<Source>();
  detail::check_point_source(points_sensor, "points_sensor");
  detail::check_rigid_pose(T_world_sensor, "T_world_sensor");
  return update_world(transformed(points_sensor, T_world_sensor), T_world_base, time);
}

template <typename Model>
template <typename Source>
UpdateResult OnlineGroundEstimator<Model>::update_world(const Source& points_world,
                                                        const Pose3& T_world_base,
                                                        double time) {
  traits::require_point_source<Source>();
  using Clock = std::chrono::steady_clock;
  const auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  const Clock::time_point t0 = Clock::now();
  const std::clock_t c0 = std::clock();
  detail::check_point_source(points_world, "points_world");
  check_base_pose(T_world_base);
  check_window_centre(T_world_base);
  if (!std::isfinite(time)) {
    throw std::invalid_argument("OnlineGroundEstimator::update: time is not finite");
  }
  if (frames_ > 0 && time < last_time_) {
    throw std::invalid_argument("OnlineGroundEstimator::update: time went backwards (" +
                                std::to_string(time) + " s after " + std::to_string(last_time_) +
                                " s)");
  }
  UpdateResult result;
  UpdateStats& stats = result.stats;
  stats.points = traits::size(points_world);
  for (std::size_t i = 0; i < stats.points; ++i) {
    if (!traits::point(points_world, i).allFinite() ||
        !std::isfinite(traits::weight(points_world, i))) {
      ++stats.non_finite;
    }
  }
  const Clock::time_point t1 = Clock::now();
  const std::clock_t c1 = std::clock();
  if (params_.learn_model) {
    builder_.track(points_world, T_world_base);
    // The map as of the previous update gives the relief within each wheel's patch, and the
    // wheels check it (height_std()).
    typename WheelContactModelBuilder<Model>::MapHeight map;
    if (params_.builder.relief_cap > 0.0 || params_.std_from_wheels) {
      map = [this](const Position2& p) {
        return grid_.height_at(p);
      };
    }
    stats.contact_samples = builder_.update(T_world_base, time, model_, map);
  }
  const Clock::time_point t2 = Clock::now();
  const std::clock_t c2 = std::clock();
  recenter(T_world_base);
  const Clock::time_point t3 = Clock::now();
  const std::clock_t c3 = std::clock();
  stats.used = grid_.add_frame(points_world);
  stats.outside_window = stats.points - stats.used - stats.non_finite;
  const Clock::time_point t4 = Clock::now();
  const std::clock_t c4 = std::clock();
  grid_.initialise_new_cells(model_);
  const Clock::time_point t5 = Clock::now();
  const std::clock_t c5 = std::clock();
  grid_.resample(model_);
  const Clock::time_point t6 = Clock::now();
  const std::clock_t c6 = std::clock();
  result.model_construction_ms = ms(t1, t2);
  result.histogram_ms = ms(t3, t4);
  result.initialisation_ms = ms(t4, t5);
  result.resampling_ms = ms(t5, t6);
  result.total_ms = ms(t0, t6);
  result.other_ms = ms(t0, t1) + ms(t2, t3);
  const auto cpu_ms = [](std::clock_t a, std::clock_t b) {
    return 1000.0 * static_cast<double>(b - a) / CLOCKS_PER_SEC;
  };
  result.model_construction_cpu_ms = cpu_ms(c1, c2);
  result.histogram_cpu_ms = cpu_ms(c3, c4);
  result.initialisation_cpu_ms = cpu_ms(c4, c5);
  result.resampling_cpu_ms = cpu_ms(c5, c6);
  result.total_cpu_ms = cpu_ms(c0, c6);
  ++frames_;
  last_time_ = time;
  return result;
}

}  // namespace undergrowth

// The default estimator, update() for the shipped point sources (StridedPointView, std::vector of
// Eigen 3-vectors, Eigen::Matrix3Xd) and update_world() for std::vector of Eigen 3-vectors are
// compiled into the undergrowth library (src/core): link undergrowth::undergrowth, or define
// UNDERGROWTH_HEADER_ONLY to instantiate them from this header instead. Any other Model or Source
// is always instantiated from this header.
#ifndef UNDERGROWTH_HEADER_ONLY
#include "undergrowth/traits/eigen.hpp"
namespace undergrowth {
extern template class OnlineGroundEstimator<HeightModel<double>>;
extern template UpdateResult OnlineGroundEstimator<>::update(const StridedPointView&,
                                                             const Pose3&,
                                                             const Pose3&,
                                                             double);
extern template UpdateResult OnlineGroundEstimator<>::update(const std::vector<Eigen::Vector3d>&,
                                                             const Pose3&,
                                                             const Pose3&,
                                                             double);
extern template UpdateResult OnlineGroundEstimator<>::update(const std::vector<Eigen::Vector3f>&,
                                                             const Pose3&,
                                                             const Pose3&,
                                                             double);
extern template UpdateResult OnlineGroundEstimator<>::update(const Eigen::Matrix3Xd&,
                                                             const Pose3&,
                                                             const Pose3&,
                                                             double);
extern template UpdateResult OnlineGroundEstimator<>::update_world(
    const std::vector<Eigen::Vector3d>&, const Pose3&, double);
extern template UpdateResult OnlineGroundEstimator<>::update_world(
    const std::vector<Eigen::Vector3f>&, const Pose3&, double);
}  // namespace undergrowth
#endif
