// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The simulated field's true ground: a heightfield built from a slow gradient, broad swales,
/// seed furrows, deep wheel tracks along the crop rows, lighter cross tracks, a narrow washout
/// and small-scale roughness. World frame, z up, metres.
///
/// The exact truth is `Terrain::height(x, y)`: the bilinear interpolation of the analytic
/// construction sampled on a global lattice of spacing `resolution` (nodes at integer multiples of
/// it). The ray caster intersects exactly that piecewise-bilinear surface, so every ground point
/// the sensor returns lies on the truth up to rounding. The lattice is global, so the surface
/// does not depend on the extent that is tabulated (the extent is only a cache).

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/grid_walk.hpp"
#include "sim/random.hpp"

namespace undergrowth::sim {

/// Crop-row layout shared by the terrain (seed furrows, tracks along rows) and the vegetation.
struct CropRows {
  double direction = 0.0;  ///< World heading of the rows [rad]; 0: rows run along world +x.
  /// Row spacing [m]. Australian broad-acre wheat is sown at 22-38 cm; 25-30 cm is common in
  /// the northern grain region (GRDC Wheat GrowNotes, Northern region, "Planting").
  double spacing = 0.27;
  double offset = 0.05;  ///< Across-row coordinate of row 0 [m] (rows at offset + k*spacing).

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// One family of parallel wheel-track pairs (two ruts `gauge` apart per pair).
struct TrackFamily {
  double angle = 0.0;               ///< Heading of the tracks relative to the crop rows [rad].
  Eigen::Vector2d point{0.0, 0.0};  ///< A world point on the centre line of pair 0 [m].
  double period = 0.0;      ///< Centre-to-centre spacing of successive pairs [m]; <= 0: one pair.
  double gauge = 1.9;       ///< Centre-to-centre spacing of the two ruts of a pair [m].
  double depth_min = 0.10;  ///< Rut depth, drawn per pair uniformly in [min, max] [m].
  double depth_max = 0.20;
  double depth_variation = 0.2;   ///< Relative along-track depth variation (+-) [-].
  double variation_length = 4.0;  ///< Correlation length of that variation [m].
  double bottom_width = 0.24;     ///< Flat rut bottom (about a tyre width) [m].
  double wall_width = 0.10;    ///< Width of each raised-cosine wall [m]; total width bottom+2*wall.
  double berm_height = 0.02;   ///< Soil pushed up beside each rut [m].
  double berm_width = 0.15;    ///< [m]
  double wander = 0.05;        ///< Lateral wander of the centre line (+-) [m].
  double wander_length = 8.0;  ///< Correlation length of the wander [m].
  double half_length = 0.0;    ///< > 0: tracks exist only within this distance of `point` [m].
};

/// A pothole: a round bowl below the surface (raised-cosine profile), e.g. where water ponded and
/// traffic pumped the soil out of a soft spot.
struct Pothole {
  Eigen::Vector2d centre{0.0, 0.0};  ///< World x, y [m].
  double radius = 0.4;               ///< Rim radius [m]. > 0.
  double depth = 0.15;               ///< Depth at the centre [m]. >= 0.
};

/// A step: the ground on the left of a straight line (seen along `direction`) lies `height`
/// higher, with a raised-cosine ramp `width` wide centred on the line (a contour bank's lip, a
/// terrace or headland edge, a slab of soil sheared by a tillage pass).
struct TerrainStep {
  Eigen::Vector2d point{0.0, 0.0};  ///< A world point on the line [m].
  double direction = 0.0;           ///< World heading of the line [rad].
  double height = 0.0;              ///< Rise of the left side [m] (negative: a drop).
  double width = 0.15;              ///< Ramp width [m]. > 0.
};

/// The ground's construction. Defaults: a paper-like stubble paddock at Emerald, Qld (Ross et
/// al. 2015, 4.1): gentle slope, deep harvest-traffic ruts along the rows, lighter cross tracks,
/// a washout on the traverse.
struct TerrainParams {
  /// Lattice spacing of the truth surface [m]: 3 cm resolves the 0.1 m rut walls (3 samples)
  /// and the ~0.35 m roughness (12 samples) while keeping a 60 m x 50 m field at ~13 MB.
  double resolution = 0.03;

  /// Slow gradient [m/m]: broad-acre paddocks on the Central Highlands are typically graded
  /// below 1-2 % for surface drainage; 0.6 % along x and -0.3 % along y.
  double slope_x = 0.006;
  double slope_y = -0.003;
  /// Broad swales: smooth random undulation, standard deviation [m] and length scale [m].
  double swale_amplitude = 0.04;
  double swale_length = 25.0;
  /// Seed furrows: the planter's tines leave shallow furrows along the rows, the crop in their
  /// bottoms; peak-to-trough [m] (1-2 cm after a season of settling).
  double furrow_depth = 0.012;

  /// Deep wheel tracks from harvest traffic along the rows (tramlines of a harvester / chaser
  /// bin on a ~1.9 m gauge, 0.10-0.20 m deep on soft vertosol: the paper's "deep wheel tracks").
  TrackFamily tracks = default_tracks();
  /// Lighter cross tracks at 35 degrees to the rows (e.g. a ute crossing the paddock).
  TrackFamily cross_tracks = default_cross_tracks();
  bool cross_tracks_enabled = true;

  /// Narrow washout (erosion channel) across the traverse route, outside the survey region.
  bool ditch_enabled = true;
  Eigen::Vector2d ditch_point{25.0, 0.0};  ///< A world point on its centre line [m].
  double ditch_direction = 1.658;          ///< World heading of its centre line [rad] (95 deg).
  double ditch_width = 0.7;                ///< Top width, raised-cosine profile [m].
  double ditch_depth = 0.28;               ///< Depth at the centre [m] (+-20 % along it).
  double ditch_meander = 0.5;              ///< Lateral meander (+-) [m].
  double ditch_meander_length = 10.0;      ///< [m]

  /// Small-scale roughness (clods, wheel-slip scars): two octaves of smooth value noise,
  /// standard deviation [m] and correlation length [m].
  double roughness = 0.015;
  double roughness_length = 0.35;
  double fine_roughness = 0.004;
  double fine_roughness_length = 0.10;

  /// Discrete features of rough ground (the `rough` scenario); none and off by default, and then
  /// the surface is exactly the one above.
  std::vector<Pothole> potholes;
  bool step_enabled = false;
  TerrainStep step;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;

  static TrackFamily default_tracks() {
    TrackFamily t;
    t.point = Eigen::Vector2d(0.0, 2.6);  // pair 0 centred at y = 2.6: ruts at y ~ 1.65, 3.55
    t.period = 4.8;                       // pairs at y = 2.6, 7.4, 12.2, ... (two in the survey)
    return t;
  }
  static TrackFamily default_cross_tracks() {
    TrackFamily t;
    t.angle = 0.6109;  // 35 degrees
    t.point = Eigen::Vector2d(5.0, 5.0);
    t.period = 0.0;
    t.gauge = 1.8;
    t.depth_min = 0.04;
    t.depth_max = 0.06;
    t.bottom_width = 0.22;
    t.wall_width = 0.10;
    t.berm_height = 0.01;
    t.wander = 0.08;
    return t;
  }
};

/// The true ground. Immutable after construction; all queries are const and thread-safe.
/// Class invariant: nodes_ holds analytic_height() at every lattice node of the table extent.
class Terrain {
 public:
  /// Tabulates the lattice over `extent` (world x, y box [m], grown to lattice nodes).
  /// O(extent area / resolution^2) time and 4 bytes per node.
  /// @throws std::invalid_argument for invalid params or an empty extent.
  Terrain(const TerrainParams& params,
          const CropRows& rows,
          std::uint64_t seed,
          const Eigen::AlignedBox2d& extent);

  /// Exact true ground height at world (x, y) [m]; defined everywhere (outside the table the
  /// four lattice nodes are evaluated on the fly).
  [[nodiscard]] double height(double x, double y) const;

  /// The smooth construction that the lattice samples [m]. Not the truth between nodes.
  [[nodiscard]] double analytic_height(double x, double y) const;

  /// How far (x, y) is inside a wheel-track rut: 1 on a rut bottom, 0 outside any rut (cross
  /// tracks included, the ditch not). The vegetation uses it to flatten stubble in the tracks.
  [[nodiscard]] double track_fraction(double x, double y) const;

  /// Depth below the undisturbed surface contributed by each feature at (x, y) [m] (0 outside).
  struct FeatureDepths {
    double track = 0.0;        ///< Main wheel tracks.
    double cross_track = 0.0;  ///< Cross tracks.
    double ditch = 0.0;        ///< The washout.
  };
  [[nodiscard]] FeatureDepths feature_depths(double x, double y) const;

  /// First intersection of the ray o + t d (|d| = 1) with the surface for t in [t0, t1].
  struct RayResult {
    double t_hit = std::numeric_limits<double>::infinity();  ///< inf: no hit in range / table.
    /// Smallest t at which the ray may be within `clearance` above the ground (conservative,
    /// from block maxima); inf when nothing in range comes that close.
    double t_band = std::numeric_limits<double>::infinity();
  };
  [[nodiscard]] RayResult intersect(const Eigen::Vector3d& o,
                                    const Eigen::Vector3d& d,
                                    double t0,
                                    double t1,
                                    double clearance) const;

  /// The tabulated extent (lattice-aligned) [m]; rays are cast only inside it.
  [[nodiscard]] const Eigen::AlignedBox2d& extent() const noexcept { return extent_; }
  /// Extremes of the tabulated nodes [m].
  [[nodiscard]] double min_height() const noexcept { return min_height_; }
  [[nodiscard]] double max_height() const noexcept { return max_height_; }
  [[nodiscard]] const TerrainParams& params() const noexcept { return params_; }
  /// The grid of height blocks (each kBlockCells x kBlockCells lattice cells) and the highest
  /// lattice node of block (bx, by) [m]: bounds the surface over the block.
  [[nodiscard]] const detail::WalkGrid& block_grid() const noexcept { return blocks_; }
  [[nodiscard]] double block_max(int bx, int by) const noexcept {
    return static_cast<double>(block_max_[static_cast<std::size_t>(by) * blocks_.nx + bx]);
  }
  static constexpr int kBlockCells = 8;

 private:
  static constexpr int kBlock = kBlockCells;
  static constexpr int kSuper = 8;  // blocks per super-block side

  struct TrackEval {
    double depression = 0.0;  // deepest rut depth below the undisturbed surface here [m]
    double berm = 0.0;        // berm height here [m]
    double fraction = 0.0;    // max profile value over the ruts
  };
  void eval_family(int family, double x, double y, TrackEval& e) const;
  [[nodiscard]] double ditch_depression(double x, double y) const;
  [[nodiscard]] double discrete_features(double x, double y) const;  // potholes and the step
  [[nodiscard]] double node(std::int64_t i, std::int64_t j) const;
  [[nodiscard]] bool intersect_cell(int ci,
                                    int cj,
                                    const Eigen::Vector3d& o,
                                    const Eigen::Vector3d& d,
                                    double ta,
                                    double tb,
                                    double& t_hit) const;

  TerrainParams params_;
  CropRows rows_;
  std::uint64_t seed_;
  ValueNoise swale_;
  ValueNoise rough_;
  ValueNoise fine_;
  double noise_norm_ = 1.0;  // 1 / std of a ValueNoise field
  double rows_cos_ = 1.0;    // cos/sin of the row direction, the two track families' headings
  double rows_sin_ = 0.0;    // and the ditch's
  double family_cos_[2] = {1.0, 1.0};
  double family_sin_[2] = {0.0, 0.0};
  double ditch_cos_ = 1.0;
  double ditch_sin_ = 0.0;

  std::int64_t i0_ = 0;  // lattice index of table column 0 (node x = i * resolution)
  std::int64_t j0_ = 0;
  int ni_ = 0;  // nodes per table row (x)
  int nj_ = 0;
  std::vector<float> nodes_;  // row-major: nodes_[j * ni_ + i]
  Eigen::AlignedBox2d extent_;
  detail::WalkGrid cells_;   // lattice cells of the table
  detail::WalkGrid blocks_;  // kBlock x kBlock cell blocks
  std::vector<float> block_max_;
  detail::WalkGrid supers_;  // kSuper x kSuper block super-blocks
  std::vector<float> super_max_;
  double min_height_ = 0.0;
  double max_height_ = 0.0;
};

}  // namespace undergrowth::sim
