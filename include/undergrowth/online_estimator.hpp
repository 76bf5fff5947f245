// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// OnlineGroundEstimator: what a robot stack calls once per frame. It composes the height model
/// (HeightModel, paper 3.1), its wheel-contact builder (WheelContactModelBuilder, 3.1) and the
/// sampled ground grid (GroundGrid, 3.2). Per update, in this order:
///   1. track the frame's points for the model builder,           } model construction
///   2. learn from the wheel contacts since the last update,        }
///   3. recentre the grid window ahead of the vehicle,               (other)
///   4. add the frame to the cells' histograms,                      histograms
///   5. initialise new cells by brute force,                         initialisation
///   6. resample (Metropolis-within-Gibbs).                          resampling
/// UpdateTiming reports the stages as the paper's Table 2 does.

#include <chrono>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_contact_model_builder.hpp"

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
  /// The window is centred this far ahead of the base origin along its heading (projected onto
  /// the horizontal), "placed where the sensor sees well" (paper 3.2). Paper-sized default: the
  /// 10 m window then spans from 1 m behind the base to 9 m ahead.
  double window_ahead = 4.0;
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
/// recentring); total_ms is the whole update.
struct UpdateTiming {
  double model_construction_ms = 0.0;  ///< Tracking points + learning from wheel contacts.
  double histogram_ms = 0.0;           ///< Adding the frame to the cell histograms.
  double initialisation_ms = 0.0;      ///< Brute-force initialisation of new cells.
  double resampling_ms = 0.0;          ///< Metropolis-within-Gibbs sweeps.
  double other_ms = 0.0;
  double total_ms = 0.0;
};

/// The online pipeline. Not thread-safe (the grid may use its own worker threads inside an
/// update); const queries may run concurrently with each other. Movable, not copyable.
template <typename Model = HeightModel<double>>
class OnlineGroundEstimator {
 public:
  /// Starts from the prior model params.model.
  /// @throws std::invalid_argument for an invalid vehicle or params.
  OnlineGroundEstimator(const VehicleGeometry& vehicle, const EstimatorParams& params)
      : OnlineGroundEstimator(vehicle, params, Model((params.validate(), params.model))) {}

  /// Starts from a given model (e.g. HeightModel::load() of an earlier run); params.model is
  /// then ignored, but the model's bin size must equal params.grid.bin_size.
  /// @throws std::invalid_argument for an invalid vehicle or params, or mismatched bin sizes.
  OnlineGroundEstimator(const VehicleGeometry& vehicle,
                        const EstimatorParams& params,
                        Model warm_start_model)
      : params_(checked(params, warm_start_model)),
        model_(std::move(warm_start_model)),
        builder_(vehicle, params_.builder),
        grid_(params_.grid, params_.grid_anchor) {}

  /// One frame of points in the SENSOR frame, with T_world_sensor (= T_world_base *
  /// T_base_sensor, the caller's) and the base pose at the same time [s]. The points are
  /// transformed on the fly (no copy); non-finite points are skipped.
  /// @throws std::invalid_argument for a non-finite pose or time.
  template <typename Source>
  UpdateTiming update(const Source& points_sensor,
                      const Pose3& T_world_sensor,
                      const Pose3& T_world_base,
                      double time) {
    traits::require_point_source<Source>();
    if (!T_world_sensor.matrix().allFinite()) {
      throw std::invalid_argument("OnlineGroundEstimator::update: T_world_sensor is not finite");
    }
    return update_world(transformed(points_sensor, T_world_sensor), T_world_base, time);
  }

  /// One frame of points already in the WORLD frame.
  /// @throws std::invalid_argument for a non-finite pose or time.
  template <typename Source>
  UpdateTiming update_world(const Source& points_world, const Pose3& T_world_base, double time) {
    traits::require_point_source<Source>();
    using Clock = std::chrono::steady_clock;
    const auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    const Clock::time_point t0 = Clock::now();
    if (!T_world_base.matrix().allFinite()) {
      throw std::invalid_argument("OnlineGroundEstimator::update: T_world_base is not finite");
    }
    if (!std::isfinite(time)) {
      throw std::invalid_argument("OnlineGroundEstimator::update: time is not finite");
    }
    UpdateTiming timing;
    const Clock::time_point t1 = Clock::now();
    if (params_.learn_model) {
      builder_.track(points_world, T_world_base);
      builder_.update(T_world_base, time, model_);
    }
    const Clock::time_point t2 = Clock::now();
    recenter(T_world_base);
    const Clock::time_point t3 = Clock::now();
    grid_.add_frame(points_world);
    const Clock::time_point t4 = Clock::now();
    grid_.initialise_new_cells(model_);
    const Clock::time_point t5 = Clock::now();
    grid_.resample(model_);
    const Clock::time_point t6 = Clock::now();
    timing.model_construction_ms = ms(t1, t2);
    timing.histogram_ms = ms(t3, t4);
    timing.initialisation_ms = ms(t4, t5);
    timing.resampling_ms = ms(t5, t6);
    timing.total_ms = ms(t0, t6);
    timing.other_ms = ms(t0, t1) + ms(t2, t3);
    ++frames_;
    return timing;
  }

  [[nodiscard]] const EstimatorParams& params() const noexcept { return params_; }
  /// The height model as learned so far (save it with model().save(file) for a warm start).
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
  /// Per-cell uncertainty: std of the averaged samples [m]; NaN where unknown.
  [[nodiscard]] Grid<float> height_std() const { return grid_.height_std(); }
  /// Sum of point weights per cell on the current window.
  [[nodiscard]] Grid<float> observation_count() const { return grid_.observation_count(); }

 private:
  static const EstimatorParams& checked(const EstimatorParams& params, const Model& model) {
    params.validate();
    if (std::abs(model.bin_size() - params.grid.bin_size) > 1e-12 * params.grid.bin_size) {
      throw std::invalid_argument(
          "OnlineGroundEstimator: the model's bin size must equal params.grid.bin_size");
    }
    return params;
  }

  /// Centres the window window_ahead metres ahead of the base along its horizontal heading,
  /// when that point has moved recenter_distance from the last centre (always the first time).
  void recenter(const Pose3& T_world_base) {
    const Position2 wanted = window_centre(T_world_base, params_.window_ahead);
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
};

}  // namespace undergrowth
