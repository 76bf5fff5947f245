// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// undergrowth_node: the ROS 1 node (docs/ros.md). The thin layer: parameters, subscriptions,
/// tf2 lookups and publishers. The estimator runs in GroundMapper (ground_mapper.hpp) on a
/// FrameWorker thread (frame_worker.hpp); callbacks only queue messages.

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <diagnostic_msgs/KeyValue.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float32.h>
#include <std_msgs/Float32MultiArray.h>
#include <std_msgs/String.h>
#include <tf2/exceptions.h>

#include "cli/config.hpp"
#include "dataset/dataset.hpp"
#include "ros/point_cloud2.hpp"
#include "ros_node/frame_worker.hpp"
#include "ros_node/ground_mapper.hpp"
#include "ros_node/ros_messages.hpp"
#include "ros_node/transform_source.hpp"

namespace undergrowth::ros_node {
namespace {

/// A private string parameter; present but not a string is an error (a YAML mapping given on the
/// command line becomes a dictionary: pass a file path or quote it).
std::string string_param(const ros::NodeHandle& nh,
                         const std::string& name,
                         const std::string& fallback) {
  if (!nh.hasParam(name)) return fallback;
  std::string value;
  if (!nh.getParam(name, value)) {
    throw std::runtime_error("~" + name + " must be a string (YAML text or a file path)");
  }
  return value;
}

struct CloudJob {
  sensor_msgs::PointCloud2ConstPtr cloud;
  ros::Time stamp;  // header.stamp, or the receive time when that is zero
};

diagnostic_msgs::KeyValue kv(const std::string& key, const std::string& value) {
  diagnostic_msgs::KeyValue k;
  k.key = key;
  k.value = value;
  return k;
}

class Node {
 public:
  Node()
      : pnh_("~"),
        paced_(pnh_.param("paced", false)),
        transforms_(nh_,
                    ros::Duration(pnh_.param("tf_cache_time", paced_ ? 3600.0 : 10.0)),
                    paced_ ? 100000 : 100) {
    cloud_topic_ = pnh_.param<std::string>("cloud_topic", "/points");
    world_frame_ = pnh_.param<std::string>("world_frame", "odom");
    base_frame_ = pnh_.param<std::string>("base_frame", "base_link");
    publish_images_ = pnh_.param("publish_images", false);
    tf_timeout_ = pnh_.param("tf_timeout", paced_ ? 10.0 : 0.2);
    path_lookahead_ = pnh_.param("path_lookahead", 0.0);
    const std::string config = text_or_file(string_param(pnh_, "config", ""), "~config");
    params_ = cli::read_run_config_text(config, "~config").estimator;
    EstimatorParams checked = params_;  // as GroundMapper will (fails here, not at the first cloud)
    checked.grid.bin_size = checked.model.bin_size;
    checked.validate();
    const std::string limiter =
        text_or_file(string_param(pnh_, "speed_limiter", ""), "~speed_limiter");
    limiter_params_ = cli::read_speed_limiter_text(limiter, "~speed_limiter");
    planner_speed_ = pnh_.param("planner_speed", limiter_params_.v_cap);
    if (!(planner_speed_ >= 0.0) || !std::isfinite(planner_speed_)) {
      throw std::runtime_error("~planner_speed must be finite and >= 0");
    }
    const std::string vehicle = text_or_file(string_param(pnh_, "vehicle", ""), "~vehicle");
    if (!vehicle.empty()) {
      set_vehicle(apps::parse_vehicle_yaml(vehicle, "~vehicle"));
    } else {
      vehicle_sub_ = nh_.subscribe(pnh_.param<std::string>("vehicle_topic", "/undergrowth/vehicle"),
                                   1, &Node::on_vehicle, this);
    }

    // Paced: every map goes out (a replay can stitch them as `run` does).
    map_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("map", paced_ ? 1000 : 1);
    if (publish_images_) {
      height_pub_ = pnh_.advertise<sensor_msgs::Image>("height", 1);
      std_pub_ = pnh_.advertise<sensor_msgs::Image>("height_std", 1);
      geometry_pub_ = pnh_.advertise<nav_msgs::MapMetaData>("image_geometry", 1, true);
    }
    speed_pub_ = pnh_.advertise<std_msgs::Float32>("speed_command", 1);
    profile_pub_ = pnh_.advertise<std_msgs::Float32MultiArray>("speed_profile", 1);
    diagnostics_pub_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);

    worker_ = std::make_unique<FrameWorker<CloudJob>>(
        paced_ ? FrameWorker<CloudJob>::Mode::kPaced : FrameWorker<CloudJob>::Mode::kLatest,
        [this](CloudJob& job) { process(job); });
    path_sub_ = pnh_.subscribe("path", 1, &Node::on_path, this);
    // Paced: a deep queue, so roscpp drops nothing either; the callback only queues.
    cloud_sub_ = nh_.subscribe(cloud_topic_, paced_ ? 100000 : 2, &Node::on_cloud, this,
                               ros::TransportHints().tcpNoDelay());
    diagnostics_timer_ = nh_.createWallTimer(
        ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { publish_diagnostics(); });
    ROS_INFO("undergrowth_node: clouds on %s, poses %s <- %s from tf2, %s mode",
             cloud_sub_.getTopic().c_str(), world_frame_.c_str(), base_frame_.c_str(),
             paced_ ? "paced (no frame dropped)" : "live (drops frames when behind)");
  }

  ~Node() {
    stopping_ = true;
    vehicle_cv_.notify_all();
    worker_->join();  // before the members its jobs use go (worker_ itself stays valid)
  }
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

 private:
  void set_vehicle(const VehicleGeometry& vehicle) {
    {
      const std::lock_guard<std::mutex> lock(vehicle_mutex_);
      if (vehicle_) return;  // the first description stays (the map is built with it)
      vehicle.validate();
      vehicle_ = vehicle;
    }
    vehicle_cv_.notify_all();
  }

  void on_vehicle(const std_msgs::String::ConstPtr& msg) {
    try {
      set_vehicle(apps::parse_vehicle_yaml(msg->data, vehicle_sub_.getTopic()));
      ROS_INFO("undergrowth_node: vehicle description from %s", vehicle_sub_.getTopic().c_str());
    } catch (const std::exception& e) {
      ROS_ERROR("undergrowth_node: %s", e.what());
    }
  }

  void on_cloud(const sensor_msgs::PointCloud2::ConstPtr& cloud) {
    received_.fetch_add(1);
    worker_->push(
        CloudJob{cloud, cloud->header.stamp.isZero() ? ros::Time::now() : cloud->header.stamp});
  }

  void on_path(const nav_msgs::Path::ConstPtr& path) {
    {
      const std::lock_guard<std::mutex> lock(state_mutex_);
      path_ = path;
    }
    publish_speed();
  }

  /// Waits for the vehicle description (false when the node stops first).
  bool wait_vehicle() {
    std::unique_lock<std::mutex> lock(vehicle_mutex_);
    bool warned = false;
    while (!vehicle_) {
      if (stopping_ || !ros::ok()) return false;
      if (!vehicle_cv_.wait_for(lock, std::chrono::seconds(2),
                                [this] { return vehicle_.has_value(); }) &&
          !warned) {
        ROS_WARN("undergrowth_node: waiting for the vehicle description on %s (or set ~vehicle)",
                 vehicle_sub_.getTopic().c_str());
        warned = true;
      }
    }
    return true;
  }

  // The worker thread: tf2 lookups, the update, the publishers.
  void process(CloudJob& job) {
    if (!wait_vehicle()) return;
    if (!mapper_) {
      VehicleGeometry vehicle;
      {
        const std::lock_guard<std::mutex> lock(vehicle_mutex_);
        vehicle = *vehicle_;
      }
      try {
        mapper_ = std::make_unique<GroundMapper>(vehicle, params_);
      } catch (const std::exception& e) {
        ROS_FATAL("undergrowth_node: %s", e.what());
        ros::shutdown();
        return;
      }
      try {
        auto limiter = std::make_shared<const CurvatureSpeedLimiter>(limiter_params_, vehicle);
        const std::lock_guard<std::mutex> lock(state_mutex_);
        limiter_ = std::move(limiter);
      } catch (const std::exception& e) {
        ROS_ERROR("undergrowth_node: no speed limits: ~speed_limiter with this vehicle: %s",
                  e.what());
      }
    }
    const sensor_msgs::PointCloud2& cloud = *job.cloud;
    Eigen::Isometry3d T_world_base;
    Eigen::Isometry3d T_base_sensor;
    try {
      const ros::Duration timeout(tf_timeout_);
      T_world_base = transforms_.lookup(world_frame_, base_frame_, job.stamp, timeout);
      T_base_sensor = transforms_.lookup(base_frame_, cloud.header.frame_id, job.stamp, timeout);
    } catch (const tf2::TransformException& e) {
      without_tf_.fetch_add(1);
      ROS_WARN_THROTTLE(1.0, "undergrowth_node: cloud at %.9f s skipped: %s", job.stamp.toSec(),
                        e.what());
      return;
    }
    FrameResult result;
    try {
      const StridedPointView view = ros1::view_of(cloud, "cloud on " + cloud_sub_.getTopic());
      // The estimator's time: seconds since the first frame's stamp, as `run` counts on a bag.
      if (!mapper_->started()) first_stamp_ = job.stamp;
      result =
          mapper_->add_frame(view, T_world_base, T_base_sensor, (job.stamp - first_stamp_).toSec());
    } catch (const std::exception& e) {
      failed_.fetch_add(1);
      ROS_WARN_THROTTLE(1.0, "undergrowth_node: cloud at %.9f s skipped: %s", job.stamp.toSec(),
                        e.what());
      return;
    }
    auto snapshot = std::make_shared<const MapSnapshot>(mapper_->snapshot());
    {
      const std::lock_guard<std::mutex> lock(state_mutex_);
      snapshot_ = snapshot;
      last_ = result;
    }
    std_msgs::Header header;
    header.stamp = job.stamp;
    header.frame_id = world_frame_;
    const MapLayers world = snapshot->world();
    map_pub_.publish(map_cloud(world, header));
    if (publish_images_) {
      const GridGeometry& g = world.height.geometry;
      if (!last_geometry_ || g.origin != last_geometry_->origin || g.cols != last_geometry_->cols ||
          g.rows != last_geometry_->rows) {
        geometry_pub_.publish(image_geometry(g, job.stamp));
        last_geometry_ = g;
      }
      height_pub_.publish(layer_image(world.height, header));
      std_pub_.publish(layer_image(world.height_std, header));
    }
    processed_.fetch_add(1);
    publish_diagnostics();
    publish_speed();
  }

  // The speed limit along the latest path over the latest map (after a path or a map update).
  void publish_speed() {
    nav_msgs::Path::ConstPtr path;
    std::shared_ptr<const MapSnapshot> snapshot;
    std::shared_ptr<const CurvatureSpeedLimiter> limiter;
    {
      const std::lock_guard<std::mutex> lock(state_mutex_);
      path = path_;
      snapshot = snapshot_;
      limiter = limiter_;
    }
    if (!path || !snapshot || !limiter || path->poses.empty()) return;
    const std::lock_guard<std::mutex> lock(speed_mutex_);
    try {
      Eigen::Isometry3d T_world_path = Eigen::Isometry3d::Identity();
      std::string frame = path->header.frame_id;
      if (!frame.empty() && frame.front() == '/') frame.erase(0, 1);  // tf2 takes no leading '/'
      if (!frame.empty() && frame != world_frame_) {
        T_world_path = transforms_.lookup(world_frame_, frame, ros::Time(0), ros::Duration(0));
      }
      std::vector<PathPose> poses = path_poses(*path, T_world_path);
      if (path_lookahead_ > 0.0) {
        poses = path_ahead(poses, snapshot->T_world_base.translation().head<2>(), path_lookahead_)
                    .poses;
      }
      const SpeedLimitResult r = snapshot->speed_limit(*limiter, poses, planner_speed_);
      std_msgs::Float32 command;
      command.data = static_cast<float>(r.command);
      speed_pub_.publish(command);
      profile_pub_.publish(speed_profile(r));
    } catch (const std::exception& e) {
      ROS_WARN_THROTTLE(1.0, "undergrowth_node: no speed limit for the path: %s", e.what());
    }
  }

  void publish_diagnostics() {
    std::optional<FrameResult> last;
    std::size_t cells = 0;
    {
      const std::lock_guard<std::mutex> lock(state_mutex_);
      last = last_;
      if (snapshot_) {
        for (const float v : snapshot_->local.height.data) cells += std::isfinite(v) ? 1 : 0;
      }
    }
    const std::size_t dropped = worker_ ? worker_->dropped() : 0;
    diagnostic_msgs::DiagnosticStatus status;
    status.name = ros::this_node::getName() + ": ground map";
    status.hardware_id = "undergrowth";
    const std::size_t skipped = without_tf_.load() + failed_.load();
    status.level = skipped > 0 ? diagnostic_msgs::DiagnosticStatus::WARN
                               : diagnostic_msgs::DiagnosticStatus::OK;
    status.message = !last         ? "no frame yet"
                     : skipped > 0 ? "frames skipped (no transform or a bad cloud)"
                     : dropped > 0 ? "running; dropping frames to keep up"
                                   : "running";
    const auto n = [](std::size_t v) {
      return std::to_string(v);
    };
    status.values.push_back(kv("frames_received", n(received_.load())));
    status.values.push_back(kv("frames_processed", n(processed_.load())));
    status.values.push_back(kv("frames_dropped", n(dropped)));
    status.values.push_back(kv("frames_without_tf", n(without_tf_.load())));
    status.values.push_back(kv("frames_failed", n(failed_.load())));
    status.values.push_back(kv("frames_waiting", n(worker_ ? worker_->waiting() : 0)));
    if (last) {
      status.values.push_back(kv("update_ms", std::to_string(last->update_ms)));
      status.values.push_back(kv("frame_ms", std::to_string(last->total_ms)));
      status.values.push_back(kv("points", n(last->points_read)));
      status.values.push_back(kv("points_used", n(last->stats.used)));
      status.values.push_back(kv("points_non_finite", n(last->stats.non_finite)));
      status.values.push_back(kv("points_outside_window", n(last->stats.outside_window)));
      status.values.push_back(kv("model_sample_weight", std::to_string(last->model_sample_weight)));
      status.values.push_back(kv("contact_samples", n(last->stats.contact_samples)));
      status.values.push_back(kv("map_cells", n(cells)));
      status.values.push_back(kv("time", std::to_string(last->time)));
    }
    diagnostic_msgs::DiagnosticArray array;
    array.header.stamp = ros::Time::now();
    array.status.push_back(status);
    diagnostics_pub_.publish(array);
  }

  ros::NodeHandle nh_;
  ros::NodeHandle pnh_;
  bool paced_ = false;
  TransformSource transforms_;
  std::string cloud_topic_, world_frame_, base_frame_;
  bool publish_images_ = false;
  double tf_timeout_ = 0.2;
  double path_lookahead_ = 0.0;
  double planner_speed_ = 0.0;
  EstimatorParams params_;
  SpeedLimiterParams limiter_params_;

  std::mutex vehicle_mutex_;
  std::condition_variable vehicle_cv_;
  std::optional<VehicleGeometry> vehicle_;
  std::atomic<bool> stopping_{false};

  std::unique_ptr<GroundMapper> mapper_;       // the worker thread's
  ros::Time first_stamp_;                      // the worker thread's: the first frame's stamp
  std::optional<GridGeometry> last_geometry_;  // the worker thread's

  std::mutex state_mutex_;  // guards what follows
  std::shared_ptr<const MapSnapshot> snapshot_;
  std::shared_ptr<const CurvatureSpeedLimiter> limiter_;
  nav_msgs::Path::ConstPtr path_;
  std::optional<FrameResult> last_;
  std::mutex speed_mutex_;

  std::atomic<std::size_t> received_{0}, processed_{0}, without_tf_{0}, failed_{0};

  ros::Publisher map_pub_, height_pub_, std_pub_, geometry_pub_, speed_pub_, profile_pub_,
      diagnostics_pub_;
  ros::Subscriber vehicle_sub_, path_sub_, cloud_sub_;
  ros::WallTimer diagnostics_timer_;
  std::unique_ptr<FrameWorker<CloudJob>> worker_;  // last: stops first
};

}  // namespace
}  // namespace undergrowth::ros_node

int main(int argc, char** argv) {
  ros::init(argc, argv, "undergrowth_node");
  try {
    undergrowth::ros_node::Node node;
    ros::spin();
  } catch (const std::exception& e) {
    // Not ROS_FATAL: the node's last NodeHandle is gone by now, and rosconsole with it.
    std::fprintf(stderr, "undergrowth_node: %s\n", e.what());
    return 1;
  }
  return 0;
}
