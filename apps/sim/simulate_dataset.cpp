// SPDX-License-Identifier: BSD-3-Clause
// simulate_dataset(): the simulator's output path, through apps::DatasetWriter.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "dataset/dataset.hpp"
#include "dataset/image_file.hpp"
#include "sim/field_simulator.hpp"
#include "sim/random.hpp"
#include "sim/stereo_renderer.hpp"

namespace undergrowth::sim {

RouteFrames route_frames(const ScenarioParams& params, const std::string& route) {
  RouteFrames frames;
  if (route == "survey") {
    frames.poses = survey_path(params).sample_time(params.camera.frame_rate, &frames.times);
  } else if (route == "traverse") {
    frames.poses = traverse_path(params).sample_time(params.camera.frame_rate, &frames.times);
  } else {
    throw std::invalid_argument("unknown route '" + route + "' (known: survey, traverse)");
  }
  return frames;
}

GridGeometry ground_truth_geometry(const ScenarioParams& params,
                                   const std::string& route,
                                   const std::vector<Eigen::Vector3d>& poses) {
  const double res = params.survey.resolution;
  GridGeometry g;
  g.resolution = res;
  if (route == "survey") {
    g.origin = params.survey.region_origin;
    g.cols = static_cast<int>(std::lround(params.survey.region_size / res));
    g.rows = g.cols;
    return g;
  }
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector3d& p : poses) box.extend(p.head<2>());
  if (box.isEmpty()) throw std::invalid_argument("ground_truth_geometry: no poses");
  const double margin = 4.0;
  const double x0 = std::floor((box.min().x() - margin) / res) * res;
  const double y0 = std::floor((box.min().y() - margin) / res) * res;
  g.origin = Position2(x0, y0);
  g.cols = static_cast<int>(std::ceil((box.max().x() + margin - x0) / res));
  g.rows = static_cast<int>(std::ceil((box.max().y() + margin - y0) / res));
  return g;
}

std::vector<Eigen::Isometry3d> written_poses(const Field& field,
                                             const std::vector<Eigen::Vector3d>& poses,
                                             std::uint64_t seed) {
  const PoseNoiseParams& noise = field.params().pose_noise;
  std::vector<Eigen::Isometry3d> out;
  out.reserve(poses.size());
  Stream rng(hash_key(seed, 8));
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
  double yaw_drift = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector3d& p = poses[k];
    Eigen::Isometry3d t = field.settle_vehicle(p.x(), p.y(), p.z());
    if (noise.enabled()) {
      const double ds = k == 0 ? 0.0 : (p.head<2>() - poses[k - 1].head<2>()).norm();
      const double sq = std::sqrt(ds);
      drift.x() += noise.translation_drift * sq * rng.normal();
      drift.y() += noise.translation_drift * sq * rng.normal();
      drift.z() += noise.height_drift * sq * rng.normal();
      yaw_drift += noise.yaw_drift * sq * rng.normal();
      const double roll = noise.attitude_jitter * rng.normal();
      const double pitch = noise.attitude_jitter * rng.normal();
      // Heading error about the vehicle's own position; attitude jitter in the body frame.
      const Eigen::Matrix3d r = Eigen::AngleAxisd(yaw_drift, Eigen::Vector3d::UnitZ()) *
                                t.linear() * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY());
      t.linear() = r;
      t.translation() += drift;
    }
    out.push_back(t);
  }
  return out;
}

namespace {

// The image path of simulate_dataset: frames [first, last) of the route rendered as stereo
// pairs from the true sensor poses, written with the (noisy) written poses; the evaluation
// extras disparity_true/NNNNNN.tif and poses_true.txt beside them.
void write_rendered_frames(apps::DatasetWriter& writer,
                           const Field& field,
                           const RouteFrames& route,
                           const std::vector<Eigen::Isometry3d>& written,
                           long first,
                           long last,
                           std::uint64_t seed,
                           const SimulationOptions& options,
                           SimulationSummary& summary) {
  StereoRenderParams render_params;
  render_params.downscale = options.images.downscale;
  render_params.supersample = options.images.supersample;
  render_params.colour = options.images.colour;
  render_params.threads = options.threads;
  const StereoRenderer renderer(field, render_params);
  const std::filesystem::path truth_dir = writer.root() / "disparity_true";
  if (options.images.disparity_truth) {
    std::error_code ec;
    std::filesystem::create_directory(truth_dir, ec);
    if (ec) throw std::runtime_error(truth_dir.string() + ": cannot create (" + ec.message() + ")");
  }
  const auto count = static_cast<std::size_t>(last - first);
  std::size_t with_truth = 0, pixels = 0;
  std::vector<apps::TimedPose> true_poses;
  for (long k = first; k < last; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const Eigen::Vector3d& p = route.poses[i];
    const Eigen::Isometry3d t_world_base = field.settle_vehicle(p.x(), p.y(), p.z());
    const Eigen::Isometry3d t_world_sensor = t_world_base * field.T_base_sensor();
    const RenderedStereo pair = renderer.render(t_world_sensor, hash_key(seed, 9, k));
    cv::Mat not_nan;
    cv::compare(pair.disparity, pair.disparity, not_nan, cv::CMP_EQ);  // NaN != NaN
    const int n = cv::countNonZero(not_nan);
    with_truth += static_cast<std::size_t>(n);
    pixels += pair.disparity.total();
    if (options.images.disparity_truth) {
      char name[32];
      std::snprintf(name, sizeof name, "%06zu.tif", writer.num_frames());
      apps::write_image_atomically(truth_dir / name, pair.disparity, ".tif");
    }
    apps::TimedPose pose;
    pose.timestamp = route.times[i];
    pose.T_world_base = written[i];
    writer.add_stereo_frame(pose, pair.left, pair.right);
    pose.T_world_base = t_world_base;
    true_poses.push_back(pose);
    ++summary.frames;
    if (options.progress) options.progress(summary.frames, count);
  }
  // The exact poses the images were rendered from (poses.txt may carry pose noise).
  if (options.images.disparity_truth) {
    apps::write_tum_poses(writer.root() / "poses_true.txt", true_poses);
  }
  summary.camera = renderer.camera();
  summary.truth_density = static_cast<double>(with_truth) / static_cast<double>(pixels);
}

}  // namespace

SimulationSummary simulate_dataset(const std::filesystem::path& out,
                                   const ScenarioParams& params,
                                   std::uint64_t seed,
                                   const SimulationOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  params.validate();
  if (options.start_frame < 0) throw std::invalid_argument("simulate_dataset: start_frame < 0");
  if (options.threads < 1) throw std::invalid_argument("simulate_dataset: threads must be >= 1");
  const RouteFrames route = route_frames(params, options.route);
  const auto total = static_cast<long>(route.poses.size());
  const long first = std::min(options.start_frame, total);
  const long last = options.max_frames < 0 ? total : std::min(total, first + options.max_frames);
  if (last <= first) {
    throw std::runtime_error("simulate_dataset: no frames selected (route '" + options.route +
                             "' has " + std::to_string(total) + " frames, start " +
                             std::to_string(options.start_frame) + ")");
  }
  const std::vector<Eigen::Vector3d> selected(route.poses.begin() + first,
                                              route.poses.begin() + last);
  // The writer first: a bad output folder fails before the field is built.
  apps::DatasetDescription description;
  description.vehicle = params.vehicle;
  description.sensor.type = "points";
  description.sensor.T_base_sensor = params.camera.T_base_sensor();
  if (options.images.enabled) {
    if (options.images.supersample != 1 && options.images.supersample != 2) {
      throw std::invalid_argument("simulate_dataset: image supersample must be 1 or 2");
    }
    description.sensor.type = "stereo";
    description.sensor.stereo = rendered_camera(params.camera, options.images.downscale);
  }
  const GridGeometry gt_geometry = ground_truth_geometry(params, options.route, route.poses);
  apps::GroundTruthDescription gt;
  gt.origin = gt_geometry.origin;
  gt.resolution = gt_geometry.resolution;
  description.ground_truth = gt;
  apps::DatasetWriter writer(out, description);

  ScenarioParams sim_params = params;
  if (sim_params.extent.isEmpty()) sim_params.extent = route_extent(params, selected);
  const Field field(sim_params, seed);
  // VO error is a walk over the whole route from frame 0, so compute it for all frames.
  const std::vector<Eigen::Isometry3d> truth_and_written = written_poses(field, route.poses, seed);

  SimulationSummary summary;
  if (options.images.enabled) {
    write_rendered_frames(writer, field, route, truth_and_written, first, last, seed, options,
                          summary);
  }
  const std::size_t count = options.images.enabled ? 0 : static_cast<std::size_t>(last - first);
  const int threads = options.threads;
  const std::size_t chunk = 4 * static_cast<std::size_t>(threads);
  std::vector<std::vector<Eigen::Vector3f>> clouds(chunk);
  for (std::size_t c0 = 0; c0 < count; c0 += chunk) {
    const std::size_t c1 = std::min(count, c0 + chunk);
    // Frames of the chunk over the workers; each frame is a pure function of (field, k).
    std::vector<std::exception_ptr> errors(static_cast<std::size_t>(threads));
    auto work = [&](int w) {
      try {
        for (std::size_t i = c0 + static_cast<std::size_t>(w); i < c1;
             i += static_cast<std::size_t>(threads)) {
          const long k = first + static_cast<long>(i);
          const Eigen::Vector3d& p = route.poses[static_cast<std::size_t>(k)];
          const Eigen::Isometry3d t_world_sensor =
              field.settle_vehicle(p.x(), p.y(), p.z()) * field.T_base_sensor();
          clouds[i - c0] = field.sense(t_world_sensor, hash_key(seed, 7, k));
        }
      } catch (...) {
        errors[static_cast<std::size_t>(w)] = std::current_exception();
      }
    };
    std::vector<std::thread> pool;
    for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
    work(0);
    for (std::thread& t : pool) t.join();
    for (const std::exception_ptr& e : errors) {
      if (e) std::rethrow_exception(e);
    }
    for (std::size_t i = c0; i < c1; ++i) {
      const auto k = static_cast<std::size_t>(first) + i;
      apps::TimedPose pose;
      pose.timestamp = route.times[k];
      pose.T_world_base = truth_and_written[k];
      writer.add_cloud_frame(pose, clouds[i - c0]);
      summary.points += clouds[i - c0].size();
      ++summary.frames;
      if (options.progress) options.progress(summary.frames, count);
    }
  }
  writer.set_ground_truth(field.ground_truth(gt_geometry));
  writer.finish();
  summary.ground_truth = gt_geometry;
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return summary;
}

}  // namespace undergrowth::sim
