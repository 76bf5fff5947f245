// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The field simulator: a paddock (true ground + vegetation geometry), a Gator-like vehicle that
/// settles on the true ground, and the paper's stereo rig, ray-cast with a stereo error model.
/// It is our field: the ground truth is exact, and the point clouds have the character of the
/// paper's (Ross et al. 2015, Figure 3 histogram, Figure 5 artefacts).
///
/// Frames: world z up; base x forward, y left, z up, origin midway between the rear wheels on the
/// ground; sensor = the LEFT camera of the rig, OpenCV (x right, y down, z forward).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dataset/dataset.hpp"
#include "sim/routes.hpp"
#include "sim/terrain.hpp"
#include "sim/vegetation.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::sim {

/// The paper's stereo rig (section 4): Point Grey Grasshopper pair, 0.75 m baseline, 10 Hz,
/// 1.55 m above the ground, pitched 15 degrees down; rectified pinhole intrinsics.
struct CameraParams {
  int width = 960;    ///< [px]
  int height = 600;   ///< [px]
  double fx = 600.0;  ///< [px]
  double fy = 600.0;
  double cx = 480.0;
  double cy = 300.0;
  double baseline = 0.75;  ///< [m]
  /// Left-camera position in the base frame [m]: over the front axle, on the left of a rig
  /// centred on the vehicle axis, at the paper's 1.55 m.
  double mount_x = 1.9;
  double mount_y = 0.375;
  double mount_height = 1.55;
  double mount_pitch = 0.2617993877991494;  ///< Downward pitch [rad] (15 degrees).
  /// One ray per `ray_step` pixels in u and v: 4 casts 36,000 rays and returns ~20,000 points
  /// per frame of stubble (after dropouts), nearly all within 12 m.
  int ray_step = 4;
  double max_range = 15.0;   ///< Points farther than this (Euclidean, after noise) dropped [m].
  double frame_rate = 10.0;  ///< [Hz]

  /// T_base_sensor from the mount fields.
  [[nodiscard]] Eigen::Isometry3d T_base_sensor() const;
  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Stereo error model applied to the ray-cast points. Disparity d = fx B / z; a point's depth
/// z' = fx B / d' moves it along its pixel ray, so depth sigma = z^2 sigma_d / (fx B).
struct StereoNoiseParams {
  bool enabled = true;  ///< false: exact first-hit geometry (range cut only).
  /// Sub-pixel disparity noise [px] (semi-global / ELAS-like matchers on textured ground:
  /// ~0.1-0.3 px). At 5 m the depth sigma is 1.4 cm, at 10 m 5.6 cm.
  double disparity_sigma = 0.25;
  /// Gross mismatches come in short horizontal streaks (runs along the epipolar lines where the
  /// matcher locked onto a wrong, repeating patch of stubble). Area fraction of the image.
  double mismatch_fraction = 0.03;
  double streak_length_min = 15.0;  ///< [px] along image rows
  double streak_length_max = 80.0;
  double streak_height_min = 2.0;  ///< [px] rows
  double streak_height_max = 6.0;
  double mismatch_disparity_min = 3.0;  ///< |disparity error| in a streak [px]
  double mismatch_disparity_max = 15.0;
  /// Probability that a streak's disparity is too small (point too far: under the ground, the
  /// paper's deep stripes) rather than too large.
  double mismatch_far = 0.8;
  /// Persistent mismatches: world-fixed patches of repetitive texture (stubble rows, straw)
  /// where the matcher locks onto the wrong repetition whenever it sees them from beyond
  /// ambiguous_min_range. A patch's disparity error is fixed (magnitude in the mismatch range,
  /// sign as mismatch_far), so the same ground yields wrong depths frame after frame; as the
  /// vehicle closes in, the displaced points sweep along the view ray, leaving deep stripes
  /// along each pass's heading in a mean map (paper Figure 5, 45 degrees on diagonal passes).
  double ambiguous_fraction = 0.05;    ///< Area fraction of the ground in such patches.
  double ambiguous_length = 0.5;       ///< Patch size [m].
  double ambiguous_probability = 0.8;  ///< Per pixel and frame, inside a patch.
  double ambiguous_min_range = 3.0;    ///< Closer than this the texture is resolved [m].
  double dropout = 0.02;               ///< Random invalid pixels (left-right check failures) [-].
  double far_dropout = 0.25;  ///< Extra dropout at max_range, growing as (range/max_range)^2.
  /// Low-texture patches of bare soil (smooth crust, shadow): a world-fixed field marks this
  /// fraction of the ground, where ground pixels drop out with probability low_texture_dropout.
  double low_texture_fraction = 0.10;
  double low_texture_dropout = 0.7;
  double low_texture_length = 1.2;  ///< Patch size [m].
  double min_disparity = 1.0;       ///< No match below this disparity [px].

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Which sensor model turns the ray-cast hits into points (ScenarioParams::sensor).
enum class SensorModel {
  kStereo,  ///< The paper's stereo rig with StereoNoiseParams (default).
  kLidar,   ///< A lidar-like sensor with LidarNoiseParams.
};

/// A lidar-like sensor on the same mount, one beam per ray of the camera's ray grid (a
/// solid-state lidar with the camera's field of view). Returns are independent per beam: range
/// noise along the beam, random dropouts, no window fattening, no mismatch streaks. A beam's
/// footprint (about 3 mrad: 1.5 cm at 5 m) is wider than a stalk (3-14 mm), so at a stalk part
/// of the pulse goes on and the return may come from a stalk behind it or from the ground:
/// returns from inside the canopy. Lying straw and tussocks are opaque.
struct LidarNoiseParams {
  double range_sigma = 0.015;  ///< Range noise, standard deviation [m] (1-3 cm class sensors).
  double dropout = 0.03;       ///< Probability that a beam returns nothing [-].
  /// Probability that a beam goes on past a stalk it hit (tested again at each stalk, at most 3
  /// times) [-].
  double canopy_penetration = 0.35;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Visual-odometry error on the WRITTEN poses (the sensor always sees from the true pose).
/// Random walks in the distance travelled, plus per-frame attitude jitter. All zero here; the
/// named scenarios set attitude_jitter to 0.1 deg (rig vibration and VO attitude error).
struct PoseNoiseParams {
  double translation_drift = 0.0;  ///< Horizontal position random walk [m per sqrt(m)].
  double height_drift = 0.0;       ///< Vertical random walk [m per sqrt(m)].
  double yaw_drift = 0.0;          ///< Heading random walk [rad per sqrt(m)].
  double attitude_jitter = 0.0;    ///< Independent roll/pitch error per frame, sd [rad].

  [[nodiscard]] bool enabled() const noexcept {
    return translation_drift > 0.0 || height_drift > 0.0 || yaw_drift > 0.0 ||
           attitude_jitter > 0.0;
  }
  void validate() const;
};

/// A straight pass of the survey: the base origin drives from `start` to `end`.
struct SurveyPass {
  Eigen::Vector2d start{0.0, 0.0};
  Eigen::Vector2d end{1.0, 0.0};
};

/// The survey of paper 4.1: several passes over a square region; consecutive passes joined by
/// shortest arc-line-arc turns.
struct SurveyParams {
  Eigen::Vector2d region_origin{0.0, 0.0};  ///< Lower-left corner of the survey region [m].
  double region_size = 10.0;                ///< Side [m]; ground truth covers it at 0.1 m.
  double resolution = 0.1;                  ///< Ground-truth cell size [m].
  std::vector<SurveyPass> passes;           ///< Empty: default_passes() of the region.
  double pass_speed = 2.5;                  ///< [m/s] (9 km/h, a steady survey speed)
  double turn_speed = 3.0;                  ///< [m/s]
  double turn_radius = 3.5;                 ///< [m] (a Gator turns in ~3.5-4 m)
  /// false (default): the turns between passes, all outside the region, are driven but not
  /// recorded, so the poses jump and the timestamps have gaps between passes (as the paper's
  /// survey was split into passes). This halves the frames; true records them too.
  bool record_turns = false;

  /// Six passes: three along the rows (+x, -x, +x at 1/4, 3/4, 1/2 of the region) and three
  /// diagonal ones; each starts 4 m before the region and ends 2 m past it.
  [[nodiscard]] std::vector<SurveyPass> default_passes() const;
};

/// The speed-control traverse of paper 4.2: along the rows, at an angle to them, across them,
/// and over the washout. A polyline with rounded corners.
struct TraverseParams {
  std::vector<Eigen::Vector2d> waypoints{
      {-6.0, 5.0}, {12.0, 5.0}, {17.0, 10.0}, {17.0, 16.0}, {34.0, 16.0}};
  double corner_radius = 3.0;  ///< [m]
  double speed = 2.0;          ///< Nominal speed for the recorded frames [m/s].
};

/// Everything that defines a simulated field and its survey. Plain aggregate with defaults.
struct ScenarioParams {
  std::string name = "stubble";
  CropRows rows;
  TerrainParams terrain;
  VegetationParams vegetation;
  /// The vehicle (a John Deere TE Gator-like vehicle, paper section 4: ~2.6 m x 1.5 m). The
  /// simulator settles it on the ground by its wheels, so it needs at least 3 wheels, not
  /// collinear, and contact_height 0 (the base origin on the ground).
  VehicleGeometry vehicle = example_vehicle();
  CameraParams camera;
  StereoNoiseParams stereo;
  SensorModel sensor = SensorModel::kStereo;  ///< kLidar: `lidar` instead of `stereo`.
  LidarNoiseParams lidar;
  PoseNoiseParams pose_noise;
  SurveyParams survey;
  TraverseParams traverse;
  /// World box tabulated for ray casting (terrain lattice and vegetation) [m]. Empty (the
  /// default): the box seen from the survey and traverse routes (see route_extent()).
  Eigen::AlignedBox2d extent;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// The named scenarios: "stubble" (default, paper-like wheat stubble), "bare", "grass",
/// "tussock", and for `undergrowth evaluate` "pasture" (dense 0.3 m sward), "mixed" (patches of
/// stubble, grass and bare soil), "slope" (stubble on an 11.7 % grade) and "rough" (stubble on
/// deep ruts, a pothole and a step), and "lawn" (mown 5 cm turf, outside evaluate's standard
/// matrix); the reasoning of each is commented where it is built.
/// @throws std::invalid_argument for an unknown name, listing the known ones.
[[nodiscard]] ScenarioParams scenario(const std::string& name);
/// Names accepted by scenario().
[[nodiscard]] std::vector<std::string> scenario_names();
/// scenario_names() as text, "stubble, bare, ...", for help and error messages.
[[nodiscard]] std::string scenario_list();

/// The survey route as a path (base origin), and its poses (x, y, yaw) at the camera rate.
[[nodiscard]] Path survey_path(const ScenarioParams& params);
[[nodiscard]] std::vector<Eigen::Vector3d> survey_route(const ScenarioParams& params);
/// The traverse route as a path, and its poses at the camera rate at traverse.speed.
[[nodiscard]] Path traverse_path(const ScenarioParams& params);
[[nodiscard]] std::vector<Eigen::Vector3d> traverse_route(const ScenarioParams& params);

/// World box the camera can see from the given poses (camera footprint out to max_range plus
/// 1 m), for ScenarioParams::extent.
[[nodiscard]] Eigen::AlignedBox2d route_extent(const ScenarioParams& params,
                                               const std::vector<Eigen::Vector3d>& poses);

/// A stretch of the traverse where a wheel path crosses a terrain feature.
struct Hazard {
  std::string kind;  ///< "rut", "cross_track" or "ditch".
  double s = 0.0;    ///< Arc length along the traverse path of the base origin [m].
  Eigen::Vector2d position{0.0, 0.0};  ///< Where the first wheel path enters it [m].
  double depth = 0.0;                  ///< Deepest point crossed by a wheel path [m].
};

/// What one ray of the sensor hit: exact geometry, before any stereo error.
struct RayHit {
  Eigen::Vector3d point{0.0, 0.0, 0.0};  ///< World frame [m].
  double range = 0.0;                    ///< Distance from the ray origin [m].
  SurfaceKind kind = SurfaceKind::kGround;
};

/// One returned stereo point with its provenance (for tests and reports).
struct SensedPoint {
  Eigen::Vector3d sensor{0.0, 0.0, 0.0};  ///< Measured point, SENSOR frame [m].
  Eigen::Vector3d truth{0.0, 0.0, 0.0};   ///< The exact surface point it came from, SENSOR frame.
  SurfaceKind kind = SurfaceKind::kGround;
  bool mismatched = false;  ///< In a gross-mismatch streak.
  int u = 0;                ///< Pixel column [px]
  int v = 0;                ///< Pixel row [px]
};

/// Terrain + vegetation + vehicle + sensor of one scenario and seed. Immutable after
/// construction (except add_stalk); all const queries are thread-safe.
class Field {
 public:
  /// Builds the terrain lattice and vegetation over params.extent (or, if empty, the survey
  /// and traverse routes' extent). Deterministic in (params, seed).
  /// @throws std::invalid_argument for invalid params.
  Field(const ScenarioParams& params, std::uint64_t seed);

  /// Exact true ground height at world (x, y) [m] (Terrain::height).
  [[nodiscard]] double ground_height(double x, double y) const { return terrain_.height(x, y); }

  /// Height [m] at which a wheel's contact patch rests: the patch (wheel_width x contact_length,
  /// centred at world (x, y), long axis along `yaw`) lies in a plane of the given slopes (dz per
  /// metre along and across the heading) at the mean height of the ground under the patch
  /// (sampled 5 across x 3 along): a compliant tyre that envelops clods rather than a rigid plate
  /// on the highest one. On a plane ground with the plane's slopes this is the ground height at
  /// (x, y); over a rut edge the tyre sinks part way.
  [[nodiscard]] double contact_height(
      double x, double y, double yaw, double slope_along = 0.0, double slope_across = 0.0) const;

  /// T_world_base of the vehicle standing at base origin (x, y) with heading yaw: z, roll and
  /// pitch of the least-squares plane through the wheels' contact heights (a suspension shares
  /// the residual between the corners; each patch is tilted with the plane, 4 fixed-point
  /// iterations). The base origin lies on that plane at (x, y); on a planar ground every wheel
  /// contact point lies exactly on the ground.
  [[nodiscard]] Eigen::Isometry3d settle_vehicle(double x, double y, double yaw) const;

  /// First surface hit by the ray from `origin` along `direction` (normalised here) within
  /// `max_range`, or nullopt (nothing, or the ray leaves the tabulated extent).
  [[nodiscard]] std::optional<RayHit> cast_ray(const Eigen::Vector3d& origin,
                                               const Eigen::Vector3d& direction,
                                               double max_range) const;

  /// One stereo frame seen from T_world_sensor: one ray per ray_step pixels, first hit, then the
  /// stereo error model (unless disabled), points in the SENSOR frame, those beyond max_range
  /// dropped. `frame_seed` keys all of the frame's randomness. O(rays).
  [[nodiscard]] std::vector<SensedPoint> sense_detailed(const Eigen::Isometry3d& T_world_sensor,
                                                        std::uint64_t frame_seed) const;
  /// sense_detailed() reduced to the measured points (float, SENSOR frame).
  [[nodiscard]] std::vector<Eigen::Vector3f> sense(const Eigen::Isometry3d& T_world_sensor,
                                                   std::uint64_t frame_seed) const;

  /// The exact ground height at each cell centre of `geometry`.
  /// @throws std::invalid_argument for an invalid geometry.
  [[nodiscard]] Grid<float> ground_truth(const GridGeometry& geometry) const;

  /// Hazards the wheel paths cross along `path` (rut, cross_track, ditch).
  [[nodiscard]] std::vector<Hazard> hazards_along(const Path& path) const;

  /// The vehicle (ScenarioParams::vehicle), as the dataset format describes it.
  [[nodiscard]] const VehicleGeometry& vehicle() const noexcept { return params_.vehicle; }
  [[nodiscard]] const Eigen::Isometry3d& T_base_sensor() const noexcept { return T_base_sensor_; }
  [[nodiscard]] const ScenarioParams& params() const noexcept { return params_; }
  [[nodiscard]] const Terrain& terrain() const noexcept { return terrain_; }
  [[nodiscard]] const Vegetation& vegetation() const noexcept { return vegetation_; }
  [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }

  /// Adds one vertical stalk (tests, custom scenes): base (x, y), from below the ground to
  /// z_top, radius [m].
  void add_stalk(const Eigen::Vector2d& base, double z_top, double radius);

 private:
  static Eigen::AlignedBox2d resolve_extent(const ScenarioParams& params);
  // sense_detailed() for SensorModel::kLidar.
  [[nodiscard]] std::vector<SensedPoint> sense_lidar(const Eigen::Isometry3d& T_world_sensor,
                                                     std::uint64_t frame_seed) const;
  void update_clearance();

  ScenarioParams params_;
  std::uint64_t seed_;
  Terrain terrain_;
  Vegetation vegetation_;
  Eigen::Isometry3d T_base_sensor_;
  double clearance_ = 0.0;  // vegetation tops above the terrain block maxima [m]
};

/// Rendered stereo images instead of point clouds (`undergrowth simulate --images`): a dataset of
/// sensor type stereo, rendered by StereoRenderer (sim/stereo_renderer.hpp) from the true poses.
struct ImageOptions {
  bool enabled = false;  ///< false: point clouds (the default).
  /// Render at 1/downscale of CameraParams' resolution (1, 2 or 4); the stereo block says so.
  int downscale = 1;
  int supersample = 2;  ///< Rays per pixel side (1 or 2); 2 anti-aliases thin stalks.
  bool colour = true;   ///< BGR PNGs; false: grey.
  /// Also write the evaluation extras (docs/dataset-format.md): disparity_true/NNNNNN.tif, the
  /// true disparity of each left image (float32 [px], NaN where no surface is within range), and
  /// poses_true.txt, the exact T_world_base each pair was rendered from (TUM).
  bool disparity_truth = true;
};

/// Options of simulate_dataset beyond the scenario.
struct SimulationOptions {
  std::string route = "survey";  ///< "survey" or "traverse".
  long start_frame = 0;          ///< First frame of the route to write.
  long max_frames = -1;          ///< < 0: all frames from start_frame.
  int threads = 2;               ///< Worker threads; the output does not depend on it.
  ImageOptions images;           ///< Rendered stereo pairs instead of clouds when enabled.
  /// Called after each frame written: (frames done, frames total). May be empty.
  std::function<void(std::size_t, std::size_t)> progress;
};

/// What simulate_dataset wrote.
struct SimulationSummary {
  std::size_t frames = 0;
  std::size_t points = 0;  ///< Points written (0 for images).
  /// Rendered images: their rectified camera (width 0 for point clouds), and the share of left
  /// pixels with a true disparity (a surface within range), over all frames.
  apps::StereoCalibration camera;
  double truth_density = 0.0;
  GridGeometry ground_truth;
  double seconds = 0.0;  ///< Wall time [s].
};

/// The frames (x, y, yaw) and their timestamps [s] of a named route ("survey" or "traverse").
/// @throws std::invalid_argument for another name.
struct RouteFrames {
  std::vector<Eigen::Vector3d> poses;
  std::vector<double> times;
};
[[nodiscard]] RouteFrames route_frames(const ScenarioParams& params, const std::string& route);

/// Ground-truth geometry written with a route: the survey region at survey.resolution for
/// "survey"; for "traverse", the box of the base positions grown by 4 m, at the same resolution.
[[nodiscard]] GridGeometry ground_truth_geometry(const ScenarioParams& params,
                                                 const std::string& route,
                                                 const std::vector<Eigen::Vector3d>& poses);

/// The poses written to poses.txt: the true T_world_base of each frame of `poses` with the
/// visual-odometry error of params.pose_noise (a random walk over the distance driven from frame
/// 0, so a frame's error does not depend on which frames are written). Deterministic in seed.
[[nodiscard]] std::vector<Eigen::Isometry3d> written_poses(
    const Field& field, const std::vector<Eigen::Vector3d>& poses, std::uint64_t seed);

/// Simulates `params` with `seed` along options.route and writes a dataset folder (format v1,
/// type points, clouds in the sensor frame, poses.txt, ground_truth.tif) to `out`, which must
/// be absent or empty. With options.images enabled the dataset is of type stereo instead:
/// left/ + right/ PNGs rendered from the true sensor poses, the renderer's camera in the stereo
/// block and disparity_true/ beside them; poses.txt and ground_truth.tif are those of the points
/// dataset of the same (params, seed, route, frames). Frame k's randomness is keyed by (seed, k),
/// so the same inputs give byte-identical files, whatever options.threads.
/// @throws std::invalid_argument for bad params/options; std::runtime_error for I/O problems
/// (from DatasetWriter, naming the file) or when the selection has no frames.
SimulationSummary simulate_dataset(const std::filesystem::path& out,
                                   const ScenarioParams& params,
                                   std::uint64_t seed,
                                   const SimulationOptions& options = {});

}  // namespace undergrowth::sim
