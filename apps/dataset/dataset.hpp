// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Dataset folders, format version 1 (docs/dataset-format.md), read and written exactly:
///
///     <dataset>/dataset.yaml       required ("format: undergrowth-dataset/1")
///     <dataset>/poses.txt          TUM "t tx ty tz qx qy qz qw", T_world_base, one line per frame
///                                  (absent when sensor.frame is world)
///     <dataset>/clouds/*.ply ...   sensor-frame point clouds (.ply .pcd .bin .xyz) -- or, with
///                                  sensor.frame world, parts of a survey in the world frame -- or
///     <dataset>/left/*.png + right/*.png   rectified stereo pairs with the same names
///     <dataset>/ground_truth.tif   optional float32 DEM, declared by the yaml ground_truth block
///
/// Frames are the files of clouds/ (or left/) in lexicographic order; pose line k belongs to
/// frame k. Every error is a std::runtime_error whose message names the file and the problem.
/// This header does not include OpenCV (see dataset/image_file.hpp for the OpenCV helpers).

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dataset/atomic_file.hpp"
#include "dataset/raster.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/io/point_file.hpp"
#include "undergrowth/vehicle.hpp"

namespace cv {
class Mat;  // DatasetWriter::add_stereo_frame; callers that use it include OpenCV themselves
}  // namespace cv

namespace undergrowth::apps {

/// The value of dataset.yaml's `format` key this code reads and writes.
inline constexpr const char* kDatasetFormat = "undergrowth-dataset/1";

/// Pinhole intrinsics of the rectified pair, shared by both images; baseline between them.
struct StereoCalibration {
  int width = 0;          ///< [px] > 0
  int height = 0;         ///< [px] > 0
  double fx = 0.0;        ///< [px] > 0
  double fy = 0.0;        ///< [px] > 0
  double cx = 0.0;        ///< [px]
  double cy = 0.0;        ///< [px]
  double baseline = 0.0;  ///< [m] > 0
};

/// dataset.yaml's `sensor.frame` values.
inline constexpr const char* kSensorFrame = "sensor";  ///< Clouds in the sensor frame (default).
/// Clouds already in the world frame (a survey, a SLAM map): no poses.txt, no base frame.
inline constexpr const char* kWorldFrame = "world";

struct SensorDescription {
  std::string type = "points";  ///< "points" or "stereo".
  /// The clouds' frame: kSensorFrame (the default) or kWorldFrame. kWorldFrame takes type
  /// "points" only, T_base_sensor identity (or absent), and a dataset without poses.txt.
  std::string frame = kSensorFrame;
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();  ///< Sensor frame -> base frame.
  std::optional<StereoCalibration> stereo;                          ///< Required for type "stereo".
};

struct GroundTruthDescription {
  std::string file = "ground_truth.tif";  ///< Relative to the dataset folder.
  Eigen::Vector2d origin =
      Eigen::Vector2d::Zero();  ///< World x, y of cell (0, 0)'s outer corner [m].
  double resolution = 0.1;      ///< Cell size [m]; > 0.
};

struct DatasetDescription {
  /// dataset.yaml's `vehicle:` block (wheels, wheel_width, contact_length, optional
  /// contact_height). Required for sensor.frame "sensor". Optional for "world", where nothing
  /// uses it: then `wheels` is empty (so vehicle.validate() would fail; validate() below does not
  /// ask for it).
  VehicleGeometry vehicle;
  SensorDescription sensor;
  std::optional<GroundTruthDescription> ground_truth;
  /// dataset.yaml's `crs: EPSG:<code>` (optional): the projected CRS of the poses and clouds'
  /// world frame, written into run's GeoTIFF rasters.
  std::optional<int> crs_epsg;
};

/// One pose line: the vehicle base frame in the world frame at `timestamp` [s].
struct TimedPose {
  double timestamp = 0.0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
};

/// Reads and validates dataset.yaml (yaml-cpp). Unknown keys at the top level are ignored (room
/// for notes); unknown keys inside vehicle, sensor, stereo and ground_truth are errors (typos).
/// T_base_sensor is 16 numbers, row-major, last row 0 0 0 1, rotation orthonormal (1e-3).
/// sensor.frame is optional ("sensor" or "world"); with "world", the vehicle section is optional
/// (read and checked when present), T_base_sensor must be absent or the identity, and type must
/// be points.
/// @throws std::runtime_error "<file>: <key>: <expectation>", e.g.
/// "dataset.yaml: vehicle.wheels[2]: expected a list of 2 numbers, got a list of 3 items (line 7)".
DatasetDescription read_dataset_yaml(const std::filesystem::path& file);

/// Writes dataset.yaml (atomically, numbers at full precision) in the layout of
/// docs/dataset-format.md.
/// @throws std::invalid_argument for a description read_dataset_yaml() would reject.
void write_dataset_yaml(const std::filesystem::path& file, const DatasetDescription& description);

/// Throws std::invalid_argument naming the first field that read_dataset_yaml() would reject.
void validate(const DatasetDescription& description);

/// One line of a TUM trajectory as written: its numbers, the quaternion not yet normalised.
struct TumRecord {
  double timestamp = 0.0;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< Norm > 1e-6.
  /// The pose read_tum_poses() returns for this line (the quaternion normalised).
  [[nodiscard]] TimedPose pose() const;
};

/// Reads a TUM trajectory: "timestamp tx ty tz qx qy qz qw" per line, '#' comment lines and blank
/// lines skipped. Quaternions are normalised (a norm below 1e-6 is an error).
/// @throws std::runtime_error "<file>:<line>: <problem>" or "<file>: cannot open ...".
std::vector<TimedPose> read_tum_poses(const std::filesystem::path& file);

/// The same file's lines as written (read_tum_poses() is these records' pose()): for converters
/// that pass the quaternions on unchanged.
std::vector<TumRecord> read_tum_records(const std::filesystem::path& file);

/// A `vehicle:` block as in dataset.yaml (wheels, wheel_width, contact_length, optional
/// contact_height) read from YAML text whose root is a mapping holding it (other top-level keys
/// are ignored). `name` stands for the file in messages.
/// @throws std::runtime_error "<name>: vehicle...: <problem>", also when there is no vehicle key.
VehicleGeometry parse_vehicle_yaml(const std::string& text, const std::string& name);

/// The same from a file (`--vehicle FILE`). @throws std::runtime_error naming the file.
VehicleGeometry read_vehicle_yaml(const std::filesystem::path& file);

/// "vehicle:\n  wheels: ..." as dataset.yaml writes it; parse_vehicle_yaml() reads it back exactly.
std::string vehicle_yaml(const VehicleGeometry& vehicle);

/// Writes a TUM trajectory atomically, every number at full (round-trip) double precision.
void write_tum_poses(const std::filesystem::path& file, const std::vector<TimedPose>& poses);

struct DatasetOpenOptions {
  bool require_poses = true;  ///< false when the run computes visual odometry.
};

/// An opened, validated dataset folder (a copyable value); frames are read on demand.
class Dataset {
 public:
  /// Opens and validates `dir`: it exists; dataset.yaml is valid; frames come from clouds/
  /// (sensor type points: files with a point-file extension) or left/ + right/ (type stereo:
  /// image files, the same names in both); at least one frame; poses.txt (required unless
  /// `options.require_poses` is false) has one pose per frame -- with sensor.frame world,
  /// poses.txt must be absent (the clouds are already in the world frame); the ground-truth file
  /// exists iff
  /// the yaml declares it, and lies inside `dir` (after resolving symlinks; no absolute path, no
  /// `..` escape). Other files in the frame folders are ignored.
  /// @throws std::runtime_error naming the file and the problem.
  static Dataset open(const std::filesystem::path& dir, const DatasetOpenOptions& options = {});

  /// A dataset whose frames are not files (a ROS bag's clouds): `source` names it in messages
  /// (root()), `frame_names` one per pose. Its clouds are read by whoever made it (load_cloud()
  /// throws std::logic_error). Sensor type points, frame sensor, no ground truth.
  /// @throws std::invalid_argument for an invalid description, a name count that is not the pose
  /// count, or no frames.
  static Dataset from_frames(const std::filesystem::path& source,
                             const DatasetDescription& description,
                             std::vector<std::string> frame_names,
                             std::vector<TimedPose> poses);

  [[nodiscard]] const DatasetDescription& description() const noexcept { return description_; }
  [[nodiscard]] const std::filesystem::path& root() const noexcept { return root_; }
  [[nodiscard]] std::size_t num_frames() const noexcept { return frames_.size(); }
  [[nodiscard]] bool is_stereo() const noexcept { return description_.sensor.type == "stereo"; }
  /// sensor.frame is world: each cloud is a part of a survey in the world frame, no poses.
  [[nodiscard]] bool is_world_frame() const noexcept {
    return description_.sensor.frame == kWorldFrame;
  }
  /// One per frame; empty when poses were not required and poses.txt is absent.
  [[nodiscard]] const std::vector<TimedPose>& poses() const noexcept { return poses_; }
  /// File names of the frames (in clouds/, or in both left/ and right/), in frame order.
  [[nodiscard]] const std::vector<std::string>& frame_names() const noexcept { return frames_; }

  /// clouds/<name of frame k>. @throws std::out_of_range; std::logic_error for stereo datasets.
  [[nodiscard]] std::filesystem::path cloud_path(std::size_t k) const;
  /// left/<name of frame k>. @throws std::out_of_range; std::logic_error for point datasets.
  [[nodiscard]] std::filesystem::path left_path(std::size_t k) const;
  /// right/<name of frame k>. @throws std::out_of_range; std::logic_error for point datasets.
  [[nodiscard]] std::filesystem::path right_path(std::size_t k) const;

  /// Frame k's points in the sensor frame (the world frame for is_world_frame() datasets).
  /// @throws std::runtime_error naming the file.
  [[nodiscard]] io::PointCloudData load_cloud(std::size_t k) const;
  /// The ground-truth DEM with the yaml's origin/resolution and the tif's size; nullopt when the
  /// dataset declares none. @throws std::runtime_error naming the file.
  [[nodiscard]] std::optional<Grid<float>> load_ground_truth() const;

 private:
  Dataset() = default;
  void check_frame(std::size_t k, bool stereo) const;
  // root_ / ground_truth.file, after checking that it resolves (symlinks followed) inside root_.
  [[nodiscard]] std::filesystem::path ground_truth_path() const;

  std::filesystem::path root_;
  DatasetDescription description_;
  std::vector<std::string> frames_;
  std::vector<TimedPose> poses_;
  bool in_memory_ = false;  ///< from_frames(): no files behind the frames.
};

/// Writes a dataset folder frame by frame (the simulator's output path). Each file is written
/// atomically; dataset.yaml is written last, by finish(), so a folder whose writer did not
/// finish does not open as a dataset.
class DatasetWriter {
 public:
  /// Creates `dir` (absent, or an empty directory) and clouds/ (type points) or left/ + right/
  /// (type stereo). If `description.ground_truth` is set, set_ground_truth() must be called
  /// before finish().
  /// @throws std::invalid_argument for an invalid description; std::runtime_error when `dir` is
  /// not empty or cannot be created.
  DatasetWriter(const std::filesystem::path& dir, const DatasetDescription& description);

  /// Writes clouds/%06d.ply (binary PLY, sensor frame) and records `pose` (T_world_base).
  /// @throws std::logic_error for a stereo or world-frame dataset, or after finish().
  void add_cloud_frame(const TimedPose& pose, const std::vector<Eigen::Vector3f>& points_sensor);

  /// World-frame datasets (sensor.frame world): writes clouds/%06d.ply, a part of the survey in
  /// world coordinates (float: keep them small, or write the files yourself).
  /// @throws std::logic_error for another dataset or after finish().
  void add_world_cloud(const std::vector<Eigen::Vector3f>& points_world);

  /// Writes left/%06d.png and right/%06d.png and records `pose`. Both images must be non-empty
  /// and of the calibration's size. Defined in dataset_stereo.cpp (needs OpenCV; include
  /// <opencv2/core.hpp> to call it).
  /// @throws std::invalid_argument for bad images; std::logic_error for a points dataset.
  void add_stereo_frame(const TimedPose& pose, const cv::Mat& left, const cv::Mat& right);

  /// Writes ground_truth.tif and sets the yaml ground_truth block from the grid's origin and
  /// resolution.
  void set_ground_truth(const Grid<float>& dem);

  /// Writes poses.txt (not for world-frame datasets), then dataset.yaml.
  /// @throws std::logic_error with no frames, when
  /// ground truth was declared but not set, or when called twice.
  void finish();

  [[nodiscard]] std::size_t num_frames() const noexcept { return poses_.size() + world_clouds_; }
  [[nodiscard]] const std::filesystem::path& root() const noexcept { return root_; }

 private:
  std::string next_frame_stem() const;  // "%06d"
  void check_can_add(const char* type) const;

  std::filesystem::path root_;
  DatasetDescription description_;
  std::vector<TimedPose> poses_;
  std::size_t world_clouds_ = 0;  ///< Frames of a world-frame dataset (they have no pose).
  bool ground_truth_written_ = false;
  bool finished_ = false;
};

}  // namespace undergrowth::apps
