// SPDX-License-Identifier: BSD-3-Clause
#include "ros_node/ground_mapper.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "cli/local_frame.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth::ros_node {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

EstimatorParams prepared(EstimatorParams params) {
  params.grid.bin_size = params.model.bin_size;  // as `run` does
  params.validate();
  return params;
}

}  // namespace

double yaw_of(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d ex = q.normalized() * Eigen::Vector3d::UnitX();
  return std::atan2(ex.y(), ex.x());
}

MapLayers MapSnapshot::world() const {
  MapLayers out;
  const cli::LocalFrame frame{origin};
  out.height = frame.to_world(local.height, true);
  out.height_std = frame.to_world(local.height_std, false);
  out.observation_count = frame.to_world(local.observation_count, false);
  out.state = local.state;
  out.state.geometry = out.height.geometry;
  return out;
}

SpeedLimitResult MapSnapshot::speed_limit(const CurvatureSpeedLimiter& limiter,
                                          const std::vector<PathPose>& path_world,
                                          double planner_speed) const {
  std::vector<PathPose> path = path_world;
  for (PathPose& p : path) p.position -= origin.head<2>();
  SpeedLimitResult r = limiter.limit(path, local.height, local.height_std, planner_speed);
  for (double& x : r.x) x += origin.x();
  for (double& y : r.y) y += origin.y();
  r.wheel_x.array() += origin.x();
  r.wheel_y.array() += origin.y();
  r.wheel_height.array() += origin.z();  // NaN stays NaN
  return r;
}

GroundMapper::GroundMapper(const VehicleGeometry& vehicle, const EstimatorParams& params)
    : vehicle_(vehicle), params_(prepared(params)) {
  vehicle_.validate();
}

const OnlineGroundEstimator<>& GroundMapper::estimator() const {
  if (!estimator_) throw std::logic_error("GroundMapper: no frame yet");
  return *estimator_;
}

FrameResult GroundMapper::add_frame(const StridedPointView& points_sensor,
                                    const Eigen::Isometry3d& T_world_base,
                                    const Eigen::Isometry3d& T_base_sensor,
                                    double time) {
  const Clock::time_point start = Clock::now();
  try {
    points_sensor.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("GroundMapper::add_frame: the cloud: ") + e.what());
  }
  const bool first = !estimator_;
  if (first) {
    // The local frame, as plan_run_frame() chooses it for a dataset with poses and no truth.
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    origin.head<2>() = T_world_base.translation().head<2>();
    origin.z() = cli::LocalFrame::contact_z(vehicle_, T_world_base, params_.model.bin_size);
    if (!origin.allFinite()) origin.setZero();  // the estimator names the bad pose
    EstimatorParams local = params_;
    local.grid_anchor = params_.grid_anchor - origin.head<2>();
    if (!(std::abs(local.grid_anchor.x()) <= 1e8 && std::abs(local.grid_anchor.y()) <= 1e8)) {
      local.grid_anchor = Position2::Zero();  // the estimator rejects such a pose itself
    }
    origin_ = origin;
    estimator_.emplace(vehicle_, local);
  }
  const Eigen::Isometry3d T_local_base = cli::LocalFrame{origin_}.to_local(T_world_base);
  const Eigen::Isometry3d T_local_sensor = T_local_base * T_base_sensor;

  FrameResult result;
  result.points_read = points_sensor.count;
  local_points_.clear();
  local_points_.reserve(points_sensor.count);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();  // run's cloud origin
  for (std::size_t i = 0; i < points_sensor.count; ++i) {
    const Eigen::Vector3d p = traits::PointSource<StridedPointView>::point(points_sensor, i);
    if (!p.allFinite()) continue;
    const Eigen::Vector3f pf = p.cast<float>();  // as in the message (run reads floats)
    local_points_.push_back((T_local_sensor * (zero + pf.cast<double>())).cast<float>());
  }
  const std::size_t dropped = points_sensor.count - local_points_.size();

  const Clock::time_point update_start = Clock::now();
  UpdateResult update;
  try {
    update = estimator_->update_world(local_points_, T_local_base, time);
  } catch (const std::invalid_argument&) {
    if (first) {  // the next frame chooses the local frame again
      estimator_.reset();
      origin_.setZero();
    }
    throw;
  }
  result.update_ms = ms_since(update_start);
  result.stats = update.stats;
  result.stats.points += dropped;
  result.stats.non_finite += dropped;
  result.frame = frames_;
  result.time = time;
  result.model_sample_weight = estimator_->model().sample_weight();
  ++frames_;
  last_time_ = time;
  last_base_ = T_world_base;
  result.total_ms = ms_since(start);
  return result;
}

MapSnapshot GroundMapper::snapshot() const {
  const OnlineGroundEstimator<>& e = estimator();
  MapSnapshot s;
  s.origin = origin_;
  s.frames = frames_;
  s.time = last_time_;
  s.T_world_base = last_base_;
  s.local.height = e.height();
  s.local.height_std = e.height_std();
  s.local.observation_count = e.observation_count();
  s.local.state = e.cell_states();
  return s;
}

}  // namespace undergrowth::ros_node
