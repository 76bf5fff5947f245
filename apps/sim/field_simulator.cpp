// SPDX-License-Identifier: BSD-3-Clause
#include "sim/field_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "sim/random.hpp"

namespace undergrowth::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

Eigen::Vector3d pass_start_pose(const SurveyPass& pass) {
  const Eigen::Vector2d d = pass.end - pass.start;
  return {pass.start.x(), pass.start.y(), std::atan2(d.y(), d.x())};
}

// Wheat stubble after harvest, the paper's field (Emerald, Central Queensland).
StalkLayer stubble_layer() {
  StalkLayer l;
  // ~300 stalks/m^2: ~110 established plants/m^2 (GRDC Northern region targets roughly
  // 100-150 plants/m^2 for wheat) x ~2.7 fertile tillers each, clustered at the plant.
  l.density = 300.0;
  l.in_rows = true;
  l.stalks_per_plant = 2.7;
  l.row_jitter = 0.015;      // tyne/disc seeders place seed within ~1-2 cm of the row line
  l.cluster_spread = 0.008;  // tillers of one plant emerge within ~1 cm of its crown
  // Header cut height: typical Australian wheat stubble is cut at 0.2-0.3 m (higher with
  // stripper fronts), here 0.25 m; field-scale variation as the header rides the terrain.
  l.height = 0.25;
  l.height_sd = 0.05;  // uneven cut over clods, crowns and lodged patches
  l.height_field_sd = 0.03;
  l.height_field_length = 4.0;
  l.height_min = 0.03;
  l.height_max = 0.38;
  l.broken_fraction = 0.35;  // stalks snapped or trampled by the header, chaser bin, stock
  l.diameter_min = 0.003;    // wheat straw internode outer diameter ~3-5 mm
  l.diameter_max = 0.005;
  l.lean_sd = 0.12;           // ~7 deg each way
  l.lean_bias = 0.08;         // pushed over a little in the harvest direction by the header
  l.density_variation = 0.6;  // patchy establishment: sparse and dense patches of a few metres
  l.density_length = 4.0;
  l.track_flatten = 0.8;  // harvest traffic crushes most stubble in its ruts
  return l;
}

// The low layer under the cut stubble: late (non-productive) tillers that were below the cutter
// bar, volunteer seedlings and broad-leaf weeds; short, thin and more lodged.
StalkLayer understorey_layer() {
  StalkLayer l;
  l.density = 100.0;
  l.in_rows = true;
  l.stalks_per_plant = 1.5;
  l.row_jitter = 0.03;
  l.cluster_spread = 0.01;
  l.height = 0.10;
  l.height_sd = 0.05;
  l.height_field_sd = 0.02;
  l.height_min = 0.02;
  l.height_max = 0.24;
  l.diameter_min = 0.002;
  l.diameter_max = 0.0035;
  l.lean_sd = 0.25;
  l.density_variation = 0.5;
  l.density_length = 2.0;
  l.track_flatten = 0.8;
  return l;
}

// Tall dense grass of a pasture margin (0.2-0.5 m) in patches over ~45 % of the area, hiding the
// ground entirely there: clumps of leaves, each seen as a ~1 cm wide stem.
StalkLayer tall_grass_layer() {
  StalkLayer l;
  l.density = 700.0;
  l.stalks_per_plant = 4.0;
  l.cluster_spread = 0.02;
  l.height = 0.35;
  l.height_sd = 0.06;
  l.height_field_sd = 0.07;
  l.height_field_length = 3.0;
  l.height_min = 0.10;
  l.height_max = 0.55;
  l.diameter_min = 0.006;
  l.diameter_max = 0.014;
  l.lean_sd = 0.25;
  l.patch_fraction = 0.45;
  l.patch_length = 2.5;
  l.track_flatten = 0.3;
  return l;
}

// The paper's crop (stubble, slope and rough): cut stubble over its understorey, with chopped
// straw and chaff spread by the header, ~60 visible pieces/m^2 of 5-30 cm.
void set_stubble_crop(VegetationParams& v) {
  v.layers = {stubble_layer(), understorey_layer()};
  v.straw.pieces_per_m2 = 60.0;
}

}  // namespace

// ---- validation -------------------------------------------------------------------------

namespace {

// The vehicle as the simulator needs it: valid, and able to rest on a plane through its wheels.
void validate_simulated_vehicle(const VehicleGeometry& vehicle) {
  vehicle.validate();
  require(vehicle.wheels.size() >= 3, "ScenarioParams.vehicle: at least 3 wheels are needed");
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (const Position2& w : vehicle.wheels) {
    const Eigen::Vector3d row(1.0, w.x(), w.y());
    a += row * row.transpose();
  }
  require(std::abs(a.determinant()) > 1e-9,
          "ScenarioParams.vehicle: the wheels must not be collinear");
  require(vehicle.contact_height == 0.0,
          "ScenarioParams.vehicle: contact_height must be 0 (the simulated base origin is on the "
          "ground)");
}

}  // namespace

Eigen::Isometry3d CameraParams::T_base_sensor() const {
  // Camera axes in the base frame: z (forward) pitched down, x right (= -y base), y down.
  const double c = std::cos(mount_pitch);
  const double s = std::sin(mount_pitch);
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  r.col(1) = Eigen::Vector3d(-s, 0.0, -c);
  r.col(2) = Eigen::Vector3d(c, 0.0, -s);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = Eigen::Vector3d(mount_x, mount_y, mount_height);
  return t;
}

void CameraParams::validate() const {
  require(width > 0 && height > 0, "CameraParams: width and height must be > 0");
  require(fx > 0.0 && fy > 0.0, "CameraParams: fx and fy must be > 0");
  require(std::isfinite(cx) && std::isfinite(cy), "CameraParams: cx, cy must be finite");
  require(baseline > 0.0, "CameraParams: baseline must be > 0");
  require(mount_height > 0.0 && std::abs(mount_pitch) < 1.5,
          "CameraParams: mount_height > 0 and |mount_pitch| < 1.5 rad");
  require(ray_step >= 1 && ray_step <= 64, "CameraParams: ray_step must be in [1, 64]");
  require(max_range > 0.0 && max_range <= 200.0, "CameraParams: max_range must be in (0, 200] m");
  require(frame_rate > 0.0 && frame_rate <= 1000.0,
          "CameraParams: frame_rate must be in (0, 1000] Hz");
}

void StereoNoiseParams::validate() const {
  require(disparity_sigma >= 0.0, "StereoNoiseParams: disparity_sigma must be >= 0");
  require(mismatch_fraction >= 0.0 && mismatch_fraction < 0.5,
          "StereoNoiseParams: mismatch_fraction must be in [0, 0.5)");
  require(streak_length_min >= 1.0 && streak_length_max >= streak_length_min,
          "StereoNoiseParams: streak lengths must satisfy 1 <= min <= max");
  require(streak_height_min >= 1.0 && streak_height_max >= streak_height_min,
          "StereoNoiseParams: streak heights must satisfy 1 <= min <= max");
  require(mismatch_disparity_min >= 0.0 && mismatch_disparity_max >= mismatch_disparity_min,
          "StereoNoiseParams: mismatch disparities must satisfy 0 <= min <= max");
  require(mismatch_far >= 0.0 && mismatch_far <= 1.0, "StereoNoiseParams: mismatch_far in [0, 1]");
  require(dropout >= 0.0 && dropout < 1.0 && far_dropout >= 0.0 && far_dropout <= 1.0,
          "StereoNoiseParams: dropout in [0, 1) and far_dropout in [0, 1]");
  require(low_texture_fraction >= 0.0 && low_texture_fraction < 1.0 && low_texture_dropout >= 0.0 &&
              low_texture_dropout <= 1.0 && low_texture_length > 0.0,
          "StereoNoiseParams: low-texture fraction in [0, 1), dropout in [0, 1], length > 0");
  require(min_disparity > 0.0, "StereoNoiseParams: min_disparity must be > 0");
  require(ambiguous_fraction >= 0.0 && ambiguous_fraction < 0.5 && ambiguous_length > 0.0 &&
              ambiguous_probability >= 0.0 && ambiguous_probability <= 1.0 &&
              ambiguous_min_range >= 0.0,
          "StereoNoiseParams: ambiguous fraction in [0, 0.5), length > 0, probability in [0, 1], "
          "min range >= 0");
}

void LidarNoiseParams::validate() const {
  require(range_sigma >= 0.0 && std::isfinite(range_sigma) && dropout >= 0.0 && dropout < 1.0 &&
              canopy_penetration >= 0.0 && canopy_penetration < 1.0,
          "LidarNoiseParams: range_sigma >= 0, dropout and canopy_penetration in [0, 1)");
}

void PoseNoiseParams::validate() const {
  require(
      translation_drift >= 0.0 && height_drift >= 0.0 && yaw_drift >= 0.0 && attitude_jitter >= 0.0,
      "PoseNoiseParams: drifts and jitter must be >= 0");
}

void ScenarioParams::validate() const {
  rows.validate();
  terrain.validate();
  vegetation.validate();
  validate_simulated_vehicle(vehicle);
  camera.validate();
  stereo.validate();
  lidar.validate();
  pose_noise.validate();
  require(survey.region_size > 0.0 && survey.resolution > 0.0 &&
              survey.region_size / survey.resolution <= 10000.0,
          "SurveyParams: region_size and resolution must be > 0 (at most 10000 cells a side)");
  require(survey.pass_speed > 0.0 && survey.turn_speed > 0.0 && survey.turn_radius > 0.0,
          "SurveyParams: speeds and turn_radius must be > 0");
  require(traverse.waypoints.size() >= 2, "TraverseParams: at least 2 waypoints");
  require(traverse.speed > 0.0 && traverse.corner_radius > 0.0,
          "TraverseParams: speed and corner_radius must be > 0");
  if (!extent.isEmpty()) {
    require(extent.min().allFinite() && extent.max().allFinite(),
            "ScenarioParams: extent must be finite");
    require(extent.volume() <= 1.0e6, "ScenarioParams: extent larger than 1 km^2");
  }
}

// ---- scenarios --------------------------------------------------------------------------

std::vector<std::string> scenario_names() {
  return {"stubble", "bare", "grass", "tussock", "pasture", "mixed", "slope", "rough", "lawn"};
}

std::string scenario_list() {
  std::string names;
  for (const std::string& n : scenario_names()) names += (names.empty() ? "" : ", ") + n;
  return names;
}

ScenarioParams scenario(const std::string& name) {
  ScenarioParams p;
  p.name = name;
  // Rig vibration on the Gator and VO attitude error: 0.1 deg per frame, which spreads ground
  // points at 10 m by ~1.7 cm in height (the width of the paper's Figure 3 ground peak).
  p.pose_noise.attitude_jitter = 0.0017;
  if (name == "stubble") {
    set_stubble_crop(p.vegetation);
  } else if (name == "bare") {
    // The same paddock after the stubble was removed (the paper's ground-truth survey).
  } else if (name == "grass") {
    // A pasture margin: tall dense grass (0.2-0.5 m) in patches over ~45 % of the area, hiding
    // the ground entirely there, and short sparse grass between.
    const StalkLayer dense = tall_grass_layer();
    StalkLayer sparse;
    sparse.density = 150.0;
    sparse.stalks_per_plant = 2.0;
    sparse.cluster_spread = 0.01;
    sparse.height = 0.12;
    sparse.height_sd = 0.04;
    sparse.height_field_sd = 0.02;
    sparse.height_min = 0.03;
    sparse.height_max = 0.25;
    sparse.diameter_min = 0.002;
    sparse.diameter_max = 0.004;
    sparse.lean_sd = 0.2;
    sparse.track_flatten = 0.3;
    p.vegetation.layers = {dense, sparse};
    p.vegetation.straw.pieces_per_m2 = 20.0;  // dead leaves and thatch
    p.vegetation.straw.along_rows = 0.0;
  } else if (name == "tussock") {
    // Native tussock grassland: solid clumps 0.3-0.7 m across and 0.25-0.6 m tall at ~0.35/m^2,
    // short sparse grass between.
    p.vegetation.tussocks.per_m2 = 0.35;
    StalkLayer sparse;
    sparse.density = 120.0;
    sparse.stalks_per_plant = 2.0;
    sparse.cluster_spread = 0.01;
    sparse.height = 0.08;
    sparse.height_sd = 0.03;
    sparse.height_field_sd = 0.02;
    sparse.height_min = 0.02;
    sparse.height_max = 0.2;
    sparse.diameter_min = 0.002;
    sparse.diameter_max = 0.004;
    sparse.lean_sd = 0.2;
    p.vegetation.layers = {sparse};
  } else if (name == "pasture") {
    // A dense improved pasture (ryegrass / clover sward) before grazing, 0.3 m tall: thousands of
    // tillers per m^2 whose leaf blades (each seen as a ~1 cm wide stem) close the canopy, so a
    // camera 1.55 m up sees the soil almost nowhere beyond the first metres. A sward has no
    // harvest ruts and no sown rows left: only shallow stock and vehicle tracks, and a litter of
    // dead leaves (thatch) at the base.
    StalkLayer sward;
    sward.density = 900.0;
    sward.stalks_per_plant = 5.0;
    sward.cluster_spread = 0.02;
    sward.height = 0.30;
    sward.height_sd = 0.05;
    sward.height_field_sd = 0.04;  // uneven growth with soil moisture and dung patches
    sward.height_field_length = 3.0;
    sward.height_min = 0.10;
    sward.height_max = 0.45;
    sward.diameter_min = 0.006;
    sward.diameter_max = 0.012;
    sward.lean_sd = 0.25;  // leaves arch over
    sward.density_variation = 0.3;
    sward.density_length = 2.0;
    sward.track_flatten = 0.3;  // the farm bike's tracks lay some of it down
    StalkLayer clover;          // the low layer: clover and young tillers
    clover.density = 250.0;
    clover.stalks_per_plant = 2.0;
    clover.cluster_spread = 0.01;
    clover.height = 0.08;
    clover.height_sd = 0.03;
    clover.height_field_sd = 0.02;
    clover.height_min = 0.02;
    clover.height_max = 0.16;
    clover.diameter_min = 0.004;
    clover.diameter_max = 0.008;
    clover.lean_sd = 0.3;
    p.vegetation.layers = {sward, clover};
    p.vegetation.straw.pieces_per_m2 = 40.0;
    p.vegetation.straw.along_rows = 0.0;
    p.terrain.furrow_depth = 0.0;
    p.terrain.tracks.depth_min = 0.03;
    p.terrain.tracks.depth_max = 0.06;
    p.terrain.cross_tracks_enabled = false;
  } else if (name == "lawn") {
    // Mown turf (a sports field, a park, a robot mower's lawn) at 5 cm: ~20,000 shoots per m^2
    // whose 3-5 mm leaf blades close the sward, cut to an even top. Its spread is that of short
    // grass, so a cell's points look like ground: the ground lies 2-5 cm below a surface as
    // even as soil, and only the wheels, which press the turf down, show by how much. A lawn is
    // levelled and rolled: no rows, no harvest ruts, a smoother soil, shallow wheel marks.
    StalkLayer turf;
    turf.density = 4000.0;
    turf.stalks_per_plant = 5.0;
    turf.cluster_spread = 0.01;
    turf.height = 0.05;
    turf.height_sd = 0.01;
    turf.height_field_sd = 0.005;
    turf.height_min = 0.02;
    turf.height_max = 0.08;
    turf.diameter_min = 0.003;
    turf.diameter_max = 0.005;
    turf.lean_sd = 0.3;
    turf.track_flatten = 0.5;
    p.vegetation.layers = {turf};
    p.vegetation.straw.pieces_per_m2 = 0.0;
    p.terrain.furrow_depth = 0.0;
    p.terrain.roughness = 0.008;
    p.terrain.tracks.depth_min = 0.01;
    p.terrain.tracks.depth_max = 0.02;
    p.terrain.cross_tracks_enabled = false;
  } else if (name == "mixed") {
    // One survey over a field edge where the crop failed in places: patches of wheat stubble
    // (about 40 % of the area, on the rows), patches of tall dense weedy grass (about 25 %,
    // drawn independently, so some overlap the stubble), a few tussocks, and bare soil between
    // (about 45 %). One global height model cannot fit all of these at once.
    StalkLayer stubble = stubble_layer();
    stubble.patch_fraction = 0.4;
    stubble.patch_length = 3.0;
    StalkLayer grass = tall_grass_layer();  // weedier and thinner than a pasture margin's
    grass.density = 600.0;
    grass.height_field_sd = 0.06;
    grass.patch_fraction = 0.25;
    grass.patch_length = 2.0;
    p.vegetation.layers = {stubble, grass};
    p.vegetation.tussocks.per_m2 = 0.08;
    p.vegetation.straw.pieces_per_m2 = 25.0;  // straw blown off the stubble patches
  } else if (name == "slope") {
    // The paper-like stubble on a hillside paddock: a 11.7 % grade (4 % along the rows, which
    // run roughly on the contour, 11 % across them), within the 8-15 % that is still cropped
    // with contour banks. The stalks stand vertical (they grow against gravity), so on the slope
    // the canopy's height above the ground is unchanged but a camera pitched to the ground
    // sees it at a different angle going up and down the slope, and the vehicle rolls and
    // pitches by up to 6.7 degrees.
    set_stubble_crop(p.vegetation);
    p.terrain.slope_x = 0.04;
    p.terrain.slope_y = 0.11;
  } else if (name == "rough") {
    // Stubble on ground damaged by harvest in the wet: deeper ruts (0.15-0.25 m on a soft
    // vertosol), deeper cross tracks, cloddier soil, a pothole 0.9 m across and 0.15 m deep where
    // water ponded in a rut, and a 0.1 m step (the lip of a contour bank) across the region. The
    // smoothing prior must not round these off, nor the canopy model fill them.
    set_stubble_crop(p.vegetation);
    p.terrain.tracks.depth_min = 0.15;
    p.terrain.tracks.depth_max = 0.25;
    p.terrain.cross_tracks.depth_min = 0.06;
    p.terrain.cross_tracks.depth_max = 0.10;
    p.terrain.roughness = 0.025;
    p.terrain.potholes = {Pothole{Eigen::Vector2d(6.2, 5.6), 0.45, 0.15}};
    p.terrain.step_enabled = true;
    p.terrain.step.point = Eigen::Vector2d(7.2, 5.0);
    p.terrain.step.direction = 1.745;  // 100 degrees: across the along-row passes
    p.terrain.step.height = 0.10;
    p.terrain.step.width = 0.15;
  } else {
    throw std::invalid_argument("unknown scenario '" + name + "' (known: " + scenario_list() + ")");
  }
  return p;
}

// ---- routes -----------------------------------------------------------------------------

std::vector<SurveyPass> SurveyParams::default_passes() const {
  const Eigen::Vector2d o = region_origin;
  const double s = region_size;
  const double lead_in = 4.0;
  const double lead_out = 2.0;
  const double di = lead_in / std::sqrt(2.0);
  const double dout = lead_out / std::sqrt(2.0);
  return {
      {{o.x() - lead_in, o.y() + 0.25 * s}, {o.x() + s + lead_out, o.y() + 0.25 * s}},
      {{o.x() + s + lead_in, o.y() + 0.75 * s}, {o.x() - lead_out, o.y() + 0.75 * s}},
      {{o.x() - lead_in, o.y() + 0.5 * s}, {o.x() + s + lead_out, o.y() + 0.5 * s}},
      {{o.x() + s + di, o.y() + s + di}, {o.x() - dout, o.y() - dout}},
      {{o.x() + s + di, o.y() - di}, {o.x() - dout, o.y() + s + dout}},
      {{o.x() - di, o.y() - di}, {o.x() + s + dout, o.y() + s + dout}},
  };
}

Path survey_path(const ScenarioParams& params) {
  const SurveyParams& sp = params.survey;
  const std::vector<SurveyPass> passes = sp.passes.empty() ? sp.default_passes() : sp.passes;
  if (passes.empty()) throw std::invalid_argument("SurveyParams: no passes");
  Path path(pass_start_pose(passes.front()));
  for (std::size_t i = 0; i < passes.size(); ++i) {
    const double len = (passes[i].end - passes[i].start).norm();
    if (!(len > 0.0)) throw std::invalid_argument("SurveyParams: a pass has zero length");
    if (i > 0)
      path.connect(pass_start_pose(passes[i]), sp.turn_radius, sp.turn_speed, sp.record_turns);
    path.line(len, sp.pass_speed);
  }
  return path;
}

std::vector<Eigen::Vector3d> survey_route(const ScenarioParams& params) {
  return survey_path(params).sample_time(params.camera.frame_rate);
}

Path traverse_path(const ScenarioParams& params) {
  const TraverseParams& tp = params.traverse;
  const std::vector<Eigen::Vector2d>& w = tp.waypoints;
  if (w.size() < 2) throw std::invalid_argument("TraverseParams: at least 2 waypoints");
  auto heading = [&](std::size_t i) {
    const Eigen::Vector2d d = w[i + 1] - w[i];
    return std::atan2(d.y(), d.x());
  };
  Path path(Eigen::Vector3d(w[0].x(), w[0].y(), heading(0)));
  double used = 0.0;  // length of the current leg already taken by the previous corner
  for (std::size_t i = 1; i + 1 < w.size(); ++i) {
    const double turn = wrap_angle(heading(i) - heading(i - 1));
    const double tangent = tp.corner_radius * std::tan(0.5 * std::abs(turn));
    const double leg = (w[i] - w[i - 1]).norm();
    if (tangent + used > leg + 1e-9 || tangent > (w[i + 1] - w[i]).norm() + 1e-9) {
      throw std::invalid_argument("TraverseParams: corner_radius too large for the waypoints");
    }
    path.line(leg - used - tangent, tp.speed);
    if (std::abs(turn) > 1e-9) path.arc(tp.corner_radius, turn, tp.speed);
    used = tangent;
  }
  path.line((w.back() - w[w.size() - 2]).norm() - used, tp.speed);
  return path;
}

std::vector<Eigen::Vector3d> traverse_route(const ScenarioParams& params) {
  return traverse_path(params).sample_time(params.camera.frame_rate);
}

Eigen::AlignedBox2d route_extent(const ScenarioParams& params,
                                 const std::vector<Eigen::Vector3d>& poses) {
  const CameraParams& cam = params.camera;
  const Eigen::Isometry3d t_bs = cam.T_base_sensor();
  // Widest horizontal half-angle of the image corners' rays (in the level base frame).
  double half_angle = 0.0;
  for (const double u : {0.0, static_cast<double>(cam.width)}) {
    for (const double v : {0.0, static_cast<double>(cam.height)}) {
      const Eigen::Vector3d d =
          t_bs.linear() * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      half_angle = std::max(half_angle, std::abs(std::atan2(d.y(), std::max(d.x(), 1e-9))));
    }
  }
  half_angle = std::min(half_angle, 0.5 * kPi);
  const double reach = cam.max_range + 1.0;
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector3d& p : poses) {
    const double c = std::cos(p.z());
    const double s = std::sin(p.z());
    const Eigen::Vector2d cam_xy(p.x() + c * cam.mount_x - s * cam.mount_y,
                                 p.y() + s * cam.mount_x + c * cam.mount_y);
    box.extend(cam_xy);
    for (int k = 0; k <= 8; ++k) {
      const double a = p.z() - half_angle + 2.0 * half_angle * k / 8.0;
      box.extend(cam_xy + reach * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
  }
  if (!box.isEmpty()) {
    box.min().array() -= 1.0;
    box.max().array() += 1.0;
  }
  return box;
}

// ---- Field ------------------------------------------------------------------------------

Eigen::AlignedBox2d Field::resolve_extent(const ScenarioParams& params) {
  params.validate();
  if (!params.extent.isEmpty()) return params.extent;
  Eigen::AlignedBox2d box = route_extent(params, survey_route(params));
  box.extend(route_extent(params, traverse_route(params)));
  return box;
}

namespace {
constexpr int kVegetationCellsPerBlock = 4;
detail::WalkGrid vegetation_grid(const Terrain& terrain) {
  // Index cells are a quarter of a height block (6 cm by default: a ray then tests only the
  // stalks within a few cm of it), aligned with the blocks (see update_clearance).
  const detail::WalkGrid& b = terrain.block_grid();
  return {b.x0, b.y0, b.size / kVegetationCellsPerBlock, kVegetationCellsPerBlock * b.nx,
          kVegetationCellsPerBlock * b.ny};
}
}  // namespace

Field::Field(const ScenarioParams& params, std::uint64_t seed)
    : params_(params),
      seed_(seed),
      terrain_(params.terrain, params.rows, hash_key(seed, 1), resolve_extent(params)),
      vegetation_(
          params.vegetation, params.rows, terrain_, hash_key(seed, 2), vegetation_grid(terrain_)),
      T_base_sensor_(params.camera.T_base_sensor()) {
  update_clearance();
}

void Field::update_clearance() {
  // The terrain's block walk reports where a ray first comes within clearance_ of a block's
  // highest node; every vegetation index cell lies in one block, so clearance_ = the largest
  // (cell top - its block's max) makes that report a safe start for the vegetation walk.
  const detail::WalkGrid& g = vegetation_.index_grid();
  clearance_ = 0.0;
  for (int iy = 0; iy < g.ny; ++iy) {
    for (int ix = 0; ix < g.nx; ++ix) {
      const double top = static_cast<double>(vegetation_.cell_top(ix, iy));
      if (!std::isfinite(top)) continue;
      clearance_ = std::max(clearance_, top - terrain_.block_max(ix / kVegetationCellsPerBlock,
                                                                 iy / kVegetationCellsPerBlock));
    }
  }
  clearance_ += 1e-6;
}

void Field::add_stalk(const Eigen::Vector2d& base, double z_top, double radius) {
  vegetation_.add_stalk(base, ground_height(base.x(), base.y()) - 0.02, z_top, radius);
  update_clearance();
}

double Field::contact_height(
    double x, double y, double yaw, double slope_along, double slope_across) const {
  const VehicleGeometry& v = params_.vehicle;
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  // A pneumatic tyre at field pressure deflects by centimetres and envelops the clods under it:
  // the load spreads over the whole patch, the high points are pressed into the carcass and the
  // loose soil, and the low ones are not bridged as under a rigid plate. The patch's plane
  // therefore rests at the mean height of the surface under it, which on a plane ground is the
  // ground itself (a rigid plate would rest on the highest clod, about two roughness stds up).
  double sum = 0.0;
  for (int i = -1; i <= 1; ++i) {
    const double along = 0.5 * v.contact_length * i;
    for (int j = -2; j <= 2; ++j) {
      const double across = 0.25 * v.wheel_width * j;
      const double ground = ground_height(x + c * along - s * across, y + s * along + c * across);
      sum += ground - slope_along * along - slope_across * across;
    }
  }
  return sum / 15.0;
}

Eigen::Isometry3d Field::settle_vehicle(double x, double y, double yaw) const {
  const std::vector<Eigen::Vector2d>& wheels = params_.vehicle.wheels;
  const Eigen::Matrix2d r_yaw = Eigen::Rotation2Dd(yaw).toRotationMatrix();
  // Horizontal offsets of the wheels from the base origin in the yaw frame; start level.
  std::vector<Eigen::Vector2d> offsets(wheels);
  Eigen::Vector3d sol = Eigen::Vector3d::Zero();  // plane h = z0 + a xi + b eta (yaw frame)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int iteration = 0; iteration < 4; ++iteration) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (const Eigen::Vector2d& off : offsets) {
      const Eigen::Vector2d p = Eigen::Vector2d(x, y) + r_yaw * off;
      const double h = contact_height(p.x(), p.y(), yaw, sol.y(), sol.z());
      const Eigen::Vector3d row(1.0, off.x(), off.y());
      ata += row * row.transpose();
      atb += row * h;
    }
    sol = ata.ldlt().solve(atb);
    // Base axes in the yaw frame: x along the plane's slope in xi, z its normal.
    const Eigen::Vector3d xb = Eigen::Vector3d(1.0, 0.0, sol.y()).normalized();
    const Eigen::Vector3d zb = Eigen::Vector3d(-sol.y(), -sol.z(), 1.0).normalized();
    const Eigen::Vector3d yb = zb.cross(xb);
    Eigen::Matrix3d r_local;
    r_local << xb, yb, zb;
    Eigen::Matrix3d r_world = Eigen::Matrix3d::Identity();
    r_world.topLeftCorner<2, 2>() = r_yaw;
    pose.linear() = r_world * r_local;
    pose.translation() = Eigen::Vector3d(x, y, sol.x());
    for (std::size_t i = 0; i < wheels.size(); ++i) {
      offsets[i] = (r_local * Eigen::Vector3d(wheels[i].x(), wheels[i].y(), 0.0)).head<2>();
    }
  }
  return pose;
}

std::optional<RayHit> Field::cast_ray(const Eigen::Vector3d& origin,
                                      const Eigen::Vector3d& direction,
                                      double max_range) const {
  const double n = direction.norm();
  if (!(n > 0.0) || !origin.allFinite() || !(max_range > 0.0)) return std::nullopt;
  const Eigen::Vector3d d = direction / n;
  const double top = terrain_.max_height() + clearance_;
  double t0 = 0.0;
  if (origin.z() > top) {
    if (d.z() >= 0.0) return std::nullopt;
    t0 = (origin.z() - top) / -d.z();
    if (t0 > max_range) return std::nullopt;
  }
  const Terrain::RayResult ground = terrain_.intersect(origin, d, t0, max_range, clearance_);
  double best = ground.t_hit;
  SurfaceKind kind = SurfaceKind::kGround;
  if (!vegetation_.empty() && std::isfinite(ground.t_band)) {
    const Vegetation::Hit v =
        vegetation_.intersect(origin, d, ground.t_band, std::min(best, max_range));
    if (v.t < best) {
      best = v.t;
      kind = v.kind;
    }
  }
  if (!(best <= max_range)) return std::nullopt;
  RayHit hit;
  hit.point = origin + best * d;
  hit.range = best;
  hit.kind = kind;
  return hit;
}

std::vector<SensedPoint> Field::sense_detailed(const Eigen::Isometry3d& T_world_sensor,
                                               std::uint64_t frame_seed) const {
  if (params_.sensor == SensorModel::kLidar) return sense_lidar(T_world_sensor, frame_seed);
  const CameraParams& cam = params_.camera;
  const StereoNoiseParams& noise = params_.stereo;
  const bool noisy = noise.enabled;
  const int step = cam.ray_step;
  const int off = step / 2;
  const int nu = (cam.width - off + step - 1) / step;
  const int nv = (cam.height - off + step - 1) / step;
  const Eigen::Matrix3d r_ws = T_world_sensor.linear();
  const Eigen::Vector3d o = T_world_sensor.translation();
  const double fb = cam.fx * cam.baseline;

  // Gross-mismatch streaks: rectangles in full-resolution pixels, rasterised on the ray grid.
  std::vector<float> streak;
  if (noisy && noise.mismatch_fraction > 0.0) {
    streak.assign(static_cast<std::size_t>(nu) * nv, 0.0F);
    const double mean_area = 0.25 * (noise.streak_length_min + noise.streak_length_max) *
                             (noise.streak_height_min + noise.streak_height_max);
    Stream rng(hash_key(frame_seed, 1));
    const int count = rng.poisson(noise.mismatch_fraction * cam.width * cam.height / mean_area);
    for (int k = 0; k < count; ++k) {
      const double len = rng.uniform(noise.streak_length_min, noise.streak_length_max);
      const double hgt = rng.uniform(noise.streak_height_min, noise.streak_height_max);
      const double u0 = rng.uniform(-len, static_cast<double>(cam.width));
      const double v0 = rng.uniform(-hgt, static_cast<double>(cam.height));
      const double mag = rng.uniform(noise.mismatch_disparity_min, noise.mismatch_disparity_max);
      const float delta = static_cast<float>(rng.bernoulli(noise.mismatch_far) ? -mag : mag);
      const int ku0 = std::max(0, static_cast<int>(std::ceil((u0 - off) / step)));
      const int ku1 = std::min(nu - 1, static_cast<int>(std::floor((u0 + len - off) / step)));
      const int kv0 = std::max(0, static_cast<int>(std::ceil((v0 - off) / step)));
      const int kv1 = std::min(nv - 1, static_cast<int>(std::floor((v0 + hgt - off) / step)));
      for (int kv = kv0; kv <= kv1; ++kv) {
        for (int ku = ku0; ku <= ku1; ++ku) {
          float& cell = streak[static_cast<std::size_t>(kv) * nu + ku];
          if (cell == 0.0F) cell = delta;
        }
      }
    }
  }
  const ValueNoise texture(hash_key(seed_, 501), noise.low_texture_length);
  const double texture_threshold =
      ValueNoise::standard_deviation() * upper_normal_quantile(1.0 - noise.low_texture_fraction);
  const double cast_range = cam.max_range + (noisy ? 1.0 : 0.0);
  // Persistent-mismatch patches: membership, error magnitude and sign from world-fixed fields.
  const ValueNoise ambiguous(hash_key(seed_, 502), noise.ambiguous_length);
  const ValueNoise ambiguous_size(hash_key(seed_, 503), 2.0 * noise.ambiguous_length);
  const ValueNoise ambiguous_sign(hash_key(seed_, 504), 2.0 * noise.ambiguous_length);
  const double noise_sd = ValueNoise::standard_deviation();
  const double ambiguous_threshold = noise_sd * upper_normal_quantile(noise.ambiguous_fraction);
  const double sign_threshold = noise_sd * upper_normal_quantile(noise.mismatch_far);

  std::vector<SensedPoint> out;
  out.reserve(static_cast<std::size_t>(nu) * nv / 2);
  for (int kv = 0; kv < nv; ++kv) {
    const int v = off + kv * step;
    for (int ku = 0; ku < nu; ++ku) {
      const int u = off + ku * step;
      const Eigen::Vector3d ray_c((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Eigen::Vector3d ray_w = r_ws * ray_c;
      const std::optional<RayHit> hit = cast_ray(o, ray_w, cast_range);
      if (!hit) continue;
      SensedPoint sp;
      sp.truth = r_ws.transpose() * (hit->point - o);
      sp.kind = hit->kind;
      sp.u = u;
      sp.v = v;
      if (!noisy) {
        if (sp.truth.norm() > cam.max_range) continue;
        sp.sensor = sp.truth;
        out.push_back(sp);
        continue;
      }
      const std::size_t index = static_cast<std::size_t>(kv) * nu + ku;
      Stream rng(hash_key(frame_seed, 2, static_cast<std::int64_t>(index)));
      const double range = sp.truth.norm();
      if (rng.bernoulli(noise.dropout)) continue;
      const double rr = range / cam.max_range;
      if (rng.bernoulli(noise.far_dropout * rr * rr)) continue;
      if (sp.kind == SurfaceKind::kGround && noise.low_texture_fraction > 0.0 &&
          texture(hit->point.x(), hit->point.y()) < texture_threshold &&
          rng.bernoulli(noise.low_texture_dropout)) {
        continue;
      }
      const double disparity = fb / sp.truth.z();
      double measured = disparity + noise.disparity_sigma * rng.normal();
      if (!streak.empty() && streak[index] != 0.0F) {
        measured += static_cast<double>(streak[index]);
        sp.mismatched = true;
      } else if (noise.ambiguous_fraction > 0.0 && range >= noise.ambiguous_min_range &&
                 ambiguous(hit->point.x(), hit->point.y()) > ambiguous_threshold &&
                 rng.bernoulli(noise.ambiguous_probability)) {
        // Magnitude: the size field's value mapped onto [min, max] through its ~normal CDF.
        const double q = 0.5 * std::erfc(-ambiguous_size(hit->point.x(), hit->point.y()) /
                                         (noise_sd * std::sqrt(2.0)));
        const double mag = noise.mismatch_disparity_min +
                           q * (noise.mismatch_disparity_max - noise.mismatch_disparity_min);
        const bool far = ambiguous_sign(hit->point.x(), hit->point.y()) > sign_threshold;
        measured += far ? -mag : mag;
        sp.mismatched = true;
      }
      if (!(measured >= noise.min_disparity)) continue;
      sp.sensor = sp.truth * (disparity / measured);
      if (sp.sensor.norm() > cam.max_range) continue;
      out.push_back(sp);
    }
  }
  return out;
}

std::vector<SensedPoint> Field::sense_lidar(const Eigen::Isometry3d& T_world_sensor,
                                            std::uint64_t frame_seed) const {
  const CameraParams& cam = params_.camera;
  const LidarNoiseParams& lidar = params_.lidar;
  const int step = cam.ray_step;
  const int off = step / 2;
  const Eigen::Matrix3d r_ws = T_world_sensor.linear();
  const Eigen::Vector3d o = T_world_sensor.translation();
  const double cast_range = cam.max_range + 1.0;
  constexpr double kPastStalk = 0.002;  // restart this far past a stalk's surface [m]
  std::vector<SensedPoint> out;
  for (int v = off; v < cam.height; v += step) {
    for (int u = off; u < cam.width; u += step) {
      const Eigen::Vector3d ray_w =
          (r_ws * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0)).normalized();
      Stream rng(hash_key(frame_seed, 7, static_cast<std::int64_t>(v) * cam.width + u));
      if (rng.bernoulli(lidar.dropout)) continue;
      double travelled = 0.0;
      std::optional<RayHit> hit = cast_ray(o, ray_w, cast_range);
      for (int pass = 0; hit && hit->kind == SurfaceKind::kStalk && pass < 3; ++pass) {
        if (!rng.bernoulli(lidar.canopy_penetration)) break;
        travelled = hit->range + kPastStalk;  // hit->range is from the sensor
        std::optional<RayHit> behind =
            cast_ray(o + travelled * ray_w, ray_w, cast_range - travelled);
        if (!behind) break;  // nothing behind in range: the stalk's return stands
        behind->range += travelled;
        hit = behind;
      }
      if (!hit) continue;
      SensedPoint sp;
      sp.truth = r_ws.transpose() * (hit->point - o);
      sp.kind = hit->kind;
      sp.u = u;
      sp.v = v;
      const double range = hit->range + lidar.range_sigma * rng.normal();
      if (!(range > 0.0) || range > cam.max_range) continue;
      sp.sensor = sp.truth * (range / sp.truth.norm());
      out.push_back(sp);
    }
  }
  return out;
}

std::vector<Eigen::Vector3f> Field::sense(const Eigen::Isometry3d& T_world_sensor,
                                          std::uint64_t frame_seed) const {
  const std::vector<SensedPoint> detailed = sense_detailed(T_world_sensor, frame_seed);
  std::vector<Eigen::Vector3f> points;
  points.reserve(detailed.size());
  for (const SensedPoint& p : detailed) points.push_back(p.sensor.cast<float>());
  return points;
}

Grid<float> Field::ground_truth(const GridGeometry& geometry) const {
  Grid<float> grid(geometry);
  for (int r = 0; r < geometry.rows; ++r) {
    for (int c = 0; c < geometry.cols; ++c) {
      const Position2 p = geometry.cell_center({c, r});
      grid(r, c) = static_cast<float>(ground_height(p.x(), p.y()));
    }
  }
  return grid;
}

std::vector<Hazard> Field::hazards_along(const Path& path) const {
  struct Kind {
    const char* name;
    double threshold;  // a wheel path is "in" the feature where it is deeper than this [m]
  };
  const Kind kinds[3] = {{"rut", 0.03}, {"cross_track", 0.02}, {"ditch", 0.05}};
  std::vector<Hazard> hazards;
  bool inside[3] = {false, false, false};
  const double step = 0.05;
  const auto n = static_cast<long>(std::ceil(path.length() / step));
  for (long i = 0; i <= n; ++i) {
    const double s = std::min(path.length(), static_cast<double>(i) * step);
    const Eigen::Vector3d pose = path.pose_at(s);
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(pose.z()).toRotationMatrix();
    double depth[3] = {0.0, 0.0, 0.0};
    Eigen::Vector2d where[3];
    for (const Eigen::Vector2d& w : params_.vehicle.wheels) {
      const Eigen::Vector2d p = pose.head<2>() + r * w;
      const Terrain::FeatureDepths f = terrain_.feature_depths(p.x(), p.y());
      const double values[3] = {f.track, f.cross_track, f.ditch};
      for (int k = 0; k < 3; ++k) {
        if (values[k] > depth[k]) {
          depth[k] = values[k];
          where[k] = p;
        }
      }
    }
    for (int k = 0; k < 3; ++k) {
      const bool in = depth[k] > kinds[k].threshold;
      if (in && !inside[k]) {
        Hazard h;
        h.kind = kinds[k].name;
        h.s = s;
        h.position = where[k];
        h.depth = depth[k];
        hazards.push_back(h);
      } else if (in) {
        for (auto it = hazards.rbegin(); it != hazards.rend(); ++it) {
          if (it->kind == kinds[k].name) {
            it->depth = std::max(it->depth, depth[k]);
            break;
          }
        }
      }
      inside[k] = in;
    }
  }
  return hazards;
}

}  // namespace undergrowth::sim
