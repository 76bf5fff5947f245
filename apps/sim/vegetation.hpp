// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Vegetation as geometry that occludes: standing stalks (slightly leaning vertical cylinders),
/// lying straw (thin cylinders on the ground) and tussocks (solid half-ellipsoid lobes), placed
/// on the true ground and indexed in a 2-D cell grid for ray casting. World frame, metres.

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/grid_walk.hpp"
#include "sim/terrain.hpp"

namespace undergrowth::sim {

/// What a ray hit.
enum class SurfaceKind : std::uint8_t { kGround = 0, kStalk = 1, kStraw = 2, kTussock = 3 };

/// A layer of standing stalks (stubble, grass tillers or grass clumps). Placement is a Poisson
/// process: in crop rows with clustered tillers, or uniformly in clusters; thinned by a smooth
/// density field and, optionally, restricted to patches.
struct StalkLayer {
  double density = 0.0;           ///< Mean stalks per m^2 where present (0: layer off).
  bool in_rows = false;           ///< Plants on the crop rows (CropRows) or uniformly placed.
  double stalks_per_plant = 1.0;  ///< Mean stalks per plant cluster (tillers), >= 1.
  double row_jitter = 0.015;      ///< Plant offset across the row, standard deviation [m].
  double cluster_spread = 0.008;  ///< Stalk offset from its plant centre, standard deviation [m].
  double height = 0.25;           ///< Mean stalk height above its base [m].
  double height_sd = 0.025;       ///< Per-stalk height standard deviation [m].
  double height_field_sd = 0.03;  ///< Smooth spatial variation of the mean height, sd [m].
  double height_field_length = 4.0;  ///< Correlation length of that variation [m].
  double height_min = 0.03;          ///< Heights are clamped to [min, max] [m].
  double height_max = 0.40;
  double broken_fraction = 0.0;  ///< Stalks broken off: height uniform in [height_min, height].
  double diameter_min = 0.003;   ///< Stalk diameter, uniform in [min, max] [m].
  double diameter_max = 0.005;
  double lean_sd = 0.10;           ///< Lean per axis as a slope (offset/height), sd [-].
  double lean_bias = 0.0;          ///< Mean lean slope along the +row direction [-].
  double density_variation = 0.0;  ///< Smooth relative density modulation (+-), in [0, 1).
  double density_length = 3.0;     ///< Its correlation length [m].
  double patch_fraction = 1.0;     ///< < 1: stalks only in patches covering this area fraction.
  double patch_length = 3.0;       ///< Patch size scale [m].
  /// Probability that a stalk on a rut bottom was crushed flat by the traffic (it becomes lying
  /// straw along the track); scaled by how deep in the rut it stands.
  double track_flatten = 0.0;
};

/// Lying straw / chaff residue: thin horizontal cylinders resting on the ground.
struct StrawParams {
  double pieces_per_m2 = 0.0;  ///< Mean pieces per m^2 (0: none).
  double length_min = 0.05;    ///< Length uniform in [min, max] [m].
  double length_max = 0.30;
  double diameter_min = 0.003;  ///< [m]
  double diameter_max = 0.005;
  double along_rows = 0.5;  ///< Fraction laid roughly along the rows (harvest direction).
};

/// Tussocks: clumps made of 1-3 solid half-ellipsoid lobes.
struct TussockParams {
  double per_m2 = 0.0;       ///< Mean tussocks per m^2 (0: none).
  double radius_min = 0.15;  ///< Horizontal radius of the main lobe [m].
  double radius_max = 0.35;
  double height_min = 0.25;  ///< Height above the ground [m].
  double height_max = 0.60;
};

struct VegetationParams {
  std::vector<StalkLayer> layers;  ///< Standing stalks, one entry per layer.
  StrawParams straw;
  TussockParams tussocks;
  double tile_size = 1.0;  ///< Generation tile [m]: each tile draws from its own random key.

  /// Whether the field has any vegetation (a stalk layer that is on, straw or tussocks).
  [[nodiscard]] bool any() const noexcept {
    for (const StalkLayer& l : layers) {
      if (l.density > 0.0) return true;
    }
    return straw.pieces_per_m2 > 0.0 || tussocks.per_m2 > 0.0;
  }

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// Counts by kind, for reports.
struct VegetationCounts {
  std::size_t stalks = 0;
  std::size_t straws = 0;
  std::size_t lobes = 0;
  std::size_t crushed = 0;  ///< Stalks turned into straw in wheel tracks.
};

/// The vegetation of a field. Immutable after construction; queries are const and thread-safe.
class Vegetation {
 public:
  /// Generates every primitive whose base lies in `index` (a grid over the field) on `terrain`.
  /// Deterministic in (params, rows, seed) and independent of the index extent for the
  /// primitives inside it. O(primitives) time and memory (about 40 bytes each).
  /// @throws std::invalid_argument for invalid params.
  Vegetation(const VegetationParams& params,
             const CropRows& rows,
             const Terrain& terrain,
             std::uint64_t seed,
             const detail::WalkGrid& index);

  /// First hit of the ray o + t d (|d| = 1) with any primitive for t in [t0, t1].
  struct Hit {
    double t = std::numeric_limits<double>::infinity();  ///< inf: no hit.
    SurfaceKind kind = SurfaceKind::kStalk;
  };
  [[nodiscard]] Hit intersect(const Eigen::Vector3d& o,
                              const Eigen::Vector3d& d,
                              double t0,
                              double t1) const;

  /// The same query by testing every primitive, without the index: the oracle for tests. O(n).
  [[nodiscard]] Hit intersect_brute_force(const Eigen::Vector3d& o,
                                          const Eigen::Vector3d& d,
                                          double t0,
                                          double t1) const;

  [[nodiscard]] bool empty() const noexcept {
    return stalks_.empty() && straws_.empty() && lobes_.empty();
  }
  [[nodiscard]] VegetationCounts counts() const noexcept { return counts_; }
  [[nodiscard]] const detail::WalkGrid& index_grid() const noexcept { return grid_; }
  /// Highest primitive point over index cell (ix, iy) [m]; -inf where the cell is empty.
  [[nodiscard]] float cell_top(int ix, int iy) const noexcept {
    return cell_top_[static_cast<std::size_t>(iy) * grid_.nx + ix];
  }

  /// Adds a single stalk (for tests and custom scenes) and rebuilds the index.
  void add_stalk(const Eigen::Vector2d& base, double z_bottom, double z_top, double radius);

 private:
  // A stalk: a vertical cylinder sheared by `lean` (horizontal offset per metre of height).
  // Its horizontal sections are circles of radius r (a tilted cylinder's are ellipses r/cos;
  // under 2 % difference for leans below 11 deg).
  struct Stalk {
    float x, y, z0, z1, lx, ly, r;
  };
  // A straw: finite cylinder from a along unit axis u for length len, radius r (caps ignored).
  struct Straw {
    float ax, ay, az, ux, uy, uz, len, r;
  };
  // A tussock lobe: ellipsoid with centre c, horizontal semi-axis a, vertical semi-axis b.
  struct Lobe {
    float cx, cy, cz, a, b;
  };

  void generate(const Terrain& terrain, std::uint64_t seed);
  // Entry time of the ray into primitive `id` (kind in the top bits) within [t0, t1], or inf.
  [[nodiscard]] double intersect_primitive(std::uint32_t id,
                                           const Eigen::Vector3d& o,
                                           const Eigen::Vector3d& d,
                                           double t0,
                                           double t1) const;
  // Entry time into one primitive within [t0, t1], or inf (the per-kind tests).
  [[nodiscard]] static double hit_stalk(
      const Stalk& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1);
  [[nodiscard]] static double hit_straw(
      const Straw& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1);
  [[nodiscard]] static double hit_lobe(
      const Lobe& l, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1);
  void build_index();

  VegetationParams params_;
  CropRows rows_;
  detail::WalkGrid grid_;
  std::vector<Stalk> stalks_;
  std::vector<Straw> straws_;
  std::vector<Lobe> lobes_;
  // CSR index: the entries of cell k are [cell_start_[k], cell_start_[k+1]), sorted by
  // decreasing top, so a ray that passes a cell above height z stops at the first entry whose
  // top is below z.
  struct Entry {
    std::uint32_t id;  // kind in the top 2 bits, index below
    float top;         // highest point of the primitive [m]
  };
  std::vector<std::uint32_t> cell_start_;
  std::vector<Entry> entries_;
  std::vector<float> cell_top_;
  VegetationCounts counts_;
};

}  // namespace undergrowth::sim
