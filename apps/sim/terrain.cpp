// SPDX-License-Identifier: BSD-3-Clause
#include "sim/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

namespace undergrowth::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("TerrainParams: ") + what);
}

// Rut cross-section: 1 on the flat bottom (|u| <= b), a raised-cosine wall of width w, 0 beyond.
// C1-continuous, so vehicles and the curvature limiter see smooth walls.
double rut_profile(double au, double half_bottom, double wall) {
  if (au <= half_bottom) return 1.0;
  const double s = au - half_bottom;
  if (s >= wall) return 0.0;
  return 0.5 * (1.0 + std::cos(kPi * s / wall));
}

// Berm bump over s in [0, width]: sin^2, zero value and slope at both ends.
double berm_profile(double s, double width) {
  if (s <= 0.0 || s >= width) return 0.0;
  const double v = std::sin(kPi * s / width);
  return v * v;
}

}  // namespace

void CropRows::validate() const {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) {
    throw std::invalid_argument("CropRows: spacing must be finite and > 0");
  }
  if (!std::isfinite(direction) || !std::isfinite(offset)) {
    throw std::invalid_argument("CropRows: direction and offset must be finite");
  }
}

void TerrainParams::validate() const {
  require(resolution > 0.0 && resolution <= 0.5, "resolution must be in (0, 0.5] m");
  require(std::isfinite(slope_x) && std::isfinite(slope_y), "slopes must be finite");
  require(swale_amplitude >= 0.0 && swale_length > 0.0, "swale amplitude >= 0, length > 0");
  require(furrow_depth >= 0.0, "furrow_depth must be >= 0");
  for (const TrackFamily* f : {&tracks, &cross_tracks}) {
    require(f->depth_min >= 0.0 && f->depth_max >= f->depth_min,
            "track depths must satisfy 0 <= depth_min <= depth_max");
    require(f->bottom_width >= 0.0 && f->wall_width > 0.0, "track widths must be > 0");
    require(f->gauge > f->bottom_width + 2.0 * f->wall_width,
            "track gauge must exceed a rut's width");
    require(f->berm_height >= 0.0 && f->berm_width > 0.0, "berm height >= 0, width > 0");
    require(f->wander >= 0.0 && f->wander_length > 0.0 && f->variation_length > 0.0,
            "track wander >= 0 and lengths > 0");
    require(f->depth_variation >= 0.0 && f->depth_variation < 1.0,
            "track depth_variation must be in [0, 1)");
  }
  require(ditch_width > 0.0 && ditch_depth >= 0.0, "ditch width > 0 and depth >= 0");
  require(ditch_meander >= 0.0 && ditch_meander_length > 0.0, "ditch meander >= 0, length > 0");
  require(roughness >= 0.0 && roughness_length > 0.0, "roughness >= 0, length > 0");
  require(fine_roughness >= 0.0 && fine_roughness_length > 0.0, "fine_roughness >= 0, length > 0");
  for (const Pothole& hole : potholes) {
    require(hole.centre.allFinite() && hole.radius > 0.0 && hole.depth >= 0.0 &&
                std::isfinite(hole.radius) && std::isfinite(hole.depth),
            "potholes: finite centre, radius > 0 and depth >= 0");
  }
  if (step_enabled) {
    require(step.point.allFinite() && std::isfinite(step.direction) && std::isfinite(step.height) &&
                step.width > 0.0 && std::isfinite(step.width),
            "step: finite point, direction and height, width > 0");
  }
}

Terrain::Terrain(const TerrainParams& params,
                 const CropRows& rows,
                 std::uint64_t seed,
                 const Eigen::AlignedBox2d& extent)
    : params_(params),
      rows_(rows),
      seed_(seed),
      swale_(hash_key(seed, 101), params.swale_length),
      rough_(hash_key(seed, 102), params.roughness_length),
      fine_(hash_key(seed, 103), params.fine_roughness_length),
      noise_norm_(1.0 / ValueNoise::standard_deviation()) {
  params_.validate();
  rows_.validate();
  rows_cos_ = std::cos(rows_.direction);
  rows_sin_ = std::sin(rows_.direction);
  const TrackFamily* families[2] = {&params_.tracks, &params_.cross_tracks};
  for (int f = 0; f < 2; ++f) {
    family_cos_[f] = std::cos(rows_.direction + families[f]->angle);
    family_sin_[f] = std::sin(rows_.direction + families[f]->angle);
  }
  ditch_cos_ = std::cos(params_.ditch_direction);
  ditch_sin_ = std::sin(params_.ditch_direction);
  if (extent.isEmpty() || !extent.min().allFinite() || !extent.max().allFinite()) {
    throw std::invalid_argument("Terrain: the extent must be a finite, non-empty box");
  }
  const double res = params_.resolution;
  i0_ = static_cast<std::int64_t>(std::floor(extent.min().x() / res));
  j0_ = static_cast<std::int64_t>(std::floor(extent.min().y() / res));
  const auto i1 = static_cast<std::int64_t>(std::ceil(extent.max().x() / res));
  const auto j1 = static_cast<std::int64_t>(std::ceil(extent.max().y() / res));
  ni_ = static_cast<int>(std::max<std::int64_t>(i1 - i0_ + 1, 2));
  nj_ = static_cast<int>(std::max<std::int64_t>(j1 - j0_ + 1, 2));
  extent_ = Eigen::AlignedBox2d(
      Eigen::Vector2d(static_cast<double>(i0_) * res, static_cast<double>(j0_) * res),
      Eigen::Vector2d(static_cast<double>(i0_ + ni_ - 1) * res,
                      static_cast<double>(j0_ + nj_ - 1) * res));
  nodes_.resize(static_cast<std::size_t>(ni_) * static_cast<std::size_t>(nj_));
  // Two threads over interleaved rows; each node is a pure function, so the table does not
  // depend on the split.
  auto fill_rows = [this, res](int first) {
    for (int j = first; j < nj_; j += 2) {
      for (int i = 0; i < ni_; ++i) {
        nodes_[static_cast<std::size_t>(j) * ni_ + i] = static_cast<float>(analytic_height(
            static_cast<double>(i0_ + i) * res, static_cast<double>(j0_ + j) * res));
      }
    }
  };
  std::thread helper(fill_rows, 1);
  fill_rows(0);
  helper.join();
  const auto [lo, hi] = std::minmax_element(nodes_.begin(), nodes_.end());
  min_height_ = static_cast<double>(*lo);
  max_height_ = static_cast<double>(*hi);

  cells_ = {extent_.min().x(), extent_.min().y(), res, ni_ - 1, nj_ - 1};
  const int nbx = (ni_ - 1 + kBlock - 1) / kBlock;
  const int nby = (nj_ - 1 + kBlock - 1) / kBlock;
  blocks_ = {extent_.min().x(), extent_.min().y(), res * kBlock, nbx, nby};
  block_max_.assign(static_cast<std::size_t>(nbx) * nby, -std::numeric_limits<float>::infinity());
  for (int by = 0; by < nby; ++by) {
    for (int bx = 0; bx < nbx; ++bx) {
      float m = -std::numeric_limits<float>::infinity();
      for (int j = by * kBlock; j <= std::min((by + 1) * kBlock, nj_ - 1); ++j) {
        for (int i = bx * kBlock; i <= std::min((bx + 1) * kBlock, ni_ - 1); ++i) {
          m = std::max(m, nodes_[static_cast<std::size_t>(j) * ni_ + i]);
        }
      }
      block_max_[static_cast<std::size_t>(by) * nbx + bx] = m;
    }
  }
  const int nsx = (nbx + kSuper - 1) / kSuper;
  const int nsy = (nby + kSuper - 1) / kSuper;
  supers_ = {extent_.min().x(), extent_.min().y(), blocks_.size * kSuper, nsx, nsy};
  super_max_.assign(static_cast<std::size_t>(nsx) * nsy, -std::numeric_limits<float>::infinity());
  for (int by = 0; by < nby; ++by) {
    for (int bx = 0; bx < nbx; ++bx) {
      float& m = super_max_[static_cast<std::size_t>(by / kSuper) * nsx + bx / kSuper];
      m = std::max(m, block_max_[static_cast<std::size_t>(by) * nbx + bx]);
    }
  }
}

void Terrain::eval_family(int family, double x, double y, TrackEval& e) const {
  const TrackFamily& f = family == 0 ? params_.tracks : params_.cross_tracks;
  const std::uint64_t salt = 11U + static_cast<std::uint64_t>(family);
  const double ca = family_cos_[family];
  const double sa = family_sin_[family];
  const double rx = x - f.point.x();
  const double ry = y - f.point.y();
  const double s = rx * ca + ry * sa;   // along the tracks
  const double c = -rx * sa + ry * ca;  // across the tracks
  double taper = 1.0;                   // tracks that end fade out over 2 m
  if (f.half_length > 0.0) {
    const double over = std::abs(s) - f.half_length;
    if (over >= 2.0) return;
    if (over > 0.0) taper = 0.5 * (1.0 + std::cos(kPi * over / 2.0));
  }
  const double half_bottom = 0.5 * f.bottom_width;
  const double rut_half = half_bottom + f.wall_width;
  const double reach = 0.5 * f.gauge + rut_half + f.berm_width + f.wander;
  std::int64_t k_lo = 0;
  std::int64_t k_hi = 0;
  if (f.period > 0.0) {
    k_lo = static_cast<std::int64_t>(std::ceil((c - reach) / f.period));
    k_hi = static_cast<std::int64_t>(std::floor((c + reach) / f.period));
  } else if (std::abs(c) > reach) {
    return;
  }
  for (std::int64_t k = k_lo; k <= k_hi; ++k) {
    const double centre = (f.period > 0.0 ? static_cast<double>(k) * f.period : 0.0) +
                          f.wander * ValueNoise1d(hash_key(seed_, salt, k, 1), f.wander_length)(s);
    const double base_depth =
        f.depth_min + (f.depth_max - f.depth_min) * unit_interval(hash_key(seed_, salt, k, 2));
    for (int side = 0; side < 2; ++side) {
      const double u = c - centre + (side == 0 ? -0.5 : 0.5) * f.gauge;
      const double au = std::abs(u);
      if (au > rut_half + f.berm_width) continue;
      const double depth =
          base_depth * taper *
          (1.0 + f.depth_variation *
                     ValueNoise1d(hash_key(seed_, salt, 2 * k + side, 3), f.variation_length)(s));
      const double p = rut_profile(au, half_bottom, f.wall_width) * taper;
      e.depression = std::max(e.depression, depth * p);
      e.fraction = std::max(e.fraction, p);
      e.berm = std::max(e.berm, f.berm_height * taper * berm_profile(au - rut_half, f.berm_width));
    }
  }
}

double Terrain::analytic_height(double x, double y) const {
  const TerrainParams& p = params_;
  double h = p.slope_x * x + p.slope_y * y;
  h += p.swale_amplitude * noise_norm_ * swale_(x, y);
  // Seed furrows: rows sit in the furrow bottoms.
  const double across = -x * rows_sin_ + y * rows_cos_;
  h -= 0.5 * p.furrow_depth * std::cos(2.0 * kPi * (across - rows_.offset) / rows_.spacing);

  TrackEval e;
  eval_family(0, x, y, e);
  if (p.cross_tracks_enabled) eval_family(1, x, y, e);
  const double depression = std::max(e.depression, ditch_depression(x, y));
  h += e.berm * (1.0 - e.fraction) - depression;
  // Compacted rut bottoms are smoother than the surrounding soil.
  const double rough_scale = 1.0 - 0.5 * e.fraction;
  h += rough_scale * noise_norm_ * (p.roughness * rough_(x, y) + p.fine_roughness * fine_(x, y));
  if (!p.potholes.empty() || p.step_enabled) h += discrete_features(x, y);
  return h;
}

double Terrain::discrete_features(double x, double y) const {
  const TerrainParams& p = params_;
  double h = 0.0;
  for (const Pothole& hole : p.potholes) {
    const double r = std::hypot(x - hole.centre.x(), y - hole.centre.y());
    if (r < hole.radius) h -= hole.depth * 0.5 * (1.0 + std::cos(kPi * r / hole.radius));
  }
  if (p.step_enabled) {
    const TerrainStep& st = p.step;
    const double left =
        -(x - st.point.x()) * std::sin(st.direction) + (y - st.point.y()) * std::cos(st.direction);
    if (left >= 0.5 * st.width) {
      h += st.height;
    } else if (left > -0.5 * st.width) {
      h += st.height * 0.5 * (1.0 - std::cos(kPi * (left + 0.5 * st.width) / st.width));
    }
  }
  return h;
}

double Terrain::ditch_depression(double x, double y) const {
  const TerrainParams& p = params_;
  if (!p.ditch_enabled) return 0.0;
  const double ca = ditch_cos_;
  const double sa = ditch_sin_;
  const double rx = x - p.ditch_point.x();
  const double ry = y - p.ditch_point.y();
  const double across = -rx * sa + ry * ca;
  if (std::abs(across) >= p.ditch_meander + 0.5 * p.ditch_width) return 0.0;
  const double s = rx * ca + ry * sa;
  const double u =
      across - p.ditch_meander * ValueNoise1d(hash_key(seed_, 13, 1), p.ditch_meander_length)(s);
  if (std::abs(u) >= 0.5 * p.ditch_width) return 0.0;
  const double depth = p.ditch_depth * (1.0 + 0.2 * ValueNoise1d(hash_key(seed_, 13, 2), 6.0)(s));
  return depth * 0.5 * (1.0 + std::cos(2.0 * kPi * u / p.ditch_width));
}

Terrain::FeatureDepths Terrain::feature_depths(double x, double y) const {
  FeatureDepths out;
  TrackEval e;
  eval_family(0, x, y, e);
  out.track = e.depression;
  if (params_.cross_tracks_enabled) {
    TrackEval c;
    eval_family(1, x, y, c);
    out.cross_track = c.depression;
  }
  out.ditch = ditch_depression(x, y);
  return out;
}

double Terrain::track_fraction(double x, double y) const {
  TrackEval e;
  eval_family(0, x, y, e);
  if (params_.cross_tracks_enabled) eval_family(1, x, y, e);
  return e.fraction;
}

double Terrain::node(std::int64_t i, std::int64_t j) const {
  const std::int64_t ti = i - i0_;
  const std::int64_t tj = j - j0_;
  if (ti >= 0 && tj >= 0 && ti < ni_ && tj < nj_) {
    return static_cast<double>(nodes_[static_cast<std::size_t>(tj) * ni_ + ti]);
  }
  // Outside the table: the same value the table would hold (rounded to float likewise).
  const double res = params_.resolution;
  return static_cast<double>(static_cast<float>(
      analytic_height(static_cast<double>(i) * res, static_cast<double>(j) * res)));
}

double Terrain::height(double x, double y) const {
  const double res = params_.resolution;
  const double fx = x / res;
  const double fy = y / res;
  const double ffx = std::floor(fx);
  const double ffy = std::floor(fy);
  const double u = fx - ffx;
  const double v = fy - ffy;
  const auto i = static_cast<std::int64_t>(ffx);
  const auto j = static_cast<std::int64_t>(ffy);
  double h00 = 0.0;
  double h10 = 0.0;
  double h01 = 0.0;
  double h11 = 0.0;
  const std::int64_t ti = i - i0_;
  const std::int64_t tj = j - j0_;
  if (ti >= 0 && tj >= 0 && ti + 1 < ni_ && tj + 1 < nj_) {
    const float* row0 = &nodes_[static_cast<std::size_t>(tj) * ni_ + ti];
    const float* row1 = row0 + ni_;
    h00 = static_cast<double>(row0[0]);
    h10 = static_cast<double>(row0[1]);
    h01 = static_cast<double>(row1[0]);
    h11 = static_cast<double>(row1[1]);
  } else {
    h00 = node(i, j);
    h10 = node(i + 1, j);
    h01 = node(i, j + 1);
    h11 = node(i + 1, j + 1);
  }
  return h00 + (h10 - h00) * u + (h01 - h00) * v + (h00 - h10 - h01 + h11) * u * v;
}

bool Terrain::intersect_cell(int ci,
                             int cj,
                             const Eigen::Vector3d& o,
                             const Eigen::Vector3d& d,
                             double ta,
                             double tb,
                             double& t_hit) const {
  const float* row0 = &nodes_[static_cast<std::size_t>(cj) * ni_ + ci];
  const float* row1 = row0 + ni_;
  const double h00 = static_cast<double>(row0[0]);
  const double h10 = static_cast<double>(row0[1]);
  const double h01 = static_cast<double>(row1[0]);
  const double h11 = static_cast<double>(row1[1]);
  const double za = o.z() + ta * d.z();
  const double zb = o.z() + tb * d.z();
  if (std::min(za, zb) > std::max(std::max(h00, h10), std::max(h01, h11))) return false;
  // Along the ray, the bilinear patch is a quadratic in the local parameter tau = t - ta, and
  // the ray height is linear: f(tau) = ray z - ground = C + B tau + A tau^2.
  const double res = params_.resolution;
  const double u0 = (o.x() + ta * d.x()) / res - static_cast<double>(i0_ + ci);
  const double v0 = (o.y() + ta * d.y()) / res - static_cast<double>(j0_ + cj);
  const double du = d.x() / res;
  const double dv = d.y() / res;
  const double a1 = h10 - h00;
  const double a2 = h01 - h00;
  const double e = h00 - h10 - h01 + h11;
  const double c = za - (h00 + a1 * u0 + a2 * v0 + e * u0 * v0);
  if (c <= 0.0) {
    t_hit = ta;
    return true;
  }
  const double b = d.z() - (a1 * du + a2 * dv + e * (u0 * dv + v0 * du));
  const double a = -e * du * dv;
  const double len = tb - ta;
  double tau = std::numeric_limits<double>::infinity();
  if (std::abs(a) < 1e-12) {
    if (b < 0.0) tau = -c / b;
  } else {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
      const double r1 = q / a;
      const double r2 = q != 0.0 ? c / q : std::numeric_limits<double>::infinity();
      for (const double r : {r1, r2}) {
        if (r >= 0.0 && r < tau) tau = r;
      }
    }
  }
  if (tau > len) return false;
  t_hit = ta + tau;
  return true;
}

Terrain::RayResult Terrain::intersect(const Eigen::Vector3d& o,
                                      const Eigen::Vector3d& d,
                                      double t0,
                                      double t1,
                                      double clearance) const {
  RayResult result;
  if (!detail::clip_to_grid(cells_, o, d, t0, t1)) return result;
  double t_hit = std::numeric_limits<double>::infinity();
  // Three levels: super-blocks, blocks, lattice cells; a level is entered only where the ray
  // comes below its maximum (plus `clearance` for the vegetation band report).
  auto visit_block = [&](int bx, int by, double ta, double tb) {
    if (bx >= blocks_.nx || by >= blocks_.ny) return false;
    const double zmin = std::min(o.z() + ta * d.z(), o.z() + tb * d.z());
    const double bmax =
        static_cast<double>(block_max_[static_cast<std::size_t>(by) * blocks_.nx + bx]);
    if (zmin > bmax + clearance) return false;
    if (!std::isfinite(result.t_band)) result.t_band = ta;
    if (zmin > bmax) return false;
    bool hit = false;
    detail::walk_cells(cells_, o, d, ta, tb, [&](int ci, int cj, double ca, double cb) {
      hit = intersect_cell(ci, cj, o, d, ca, cb, t_hit);
      return hit;
    });
    return hit;
  };
  detail::walk_cells(supers_, o, d, t0, t1, [&](int sx, int sy, double ta, double tb) {
    const double zmin = std::min(o.z() + ta * d.z(), o.z() + tb * d.z());
    const double smax =
        static_cast<double>(super_max_[static_cast<std::size_t>(sy) * supers_.nx + sx]);
    if (zmin > smax + clearance) return false;
    bool hit = false;
    detail::walk_cells(blocks_, o, d, ta, tb, [&](int bx, int by, double ba, double bb) {
      hit = visit_block(bx, by, ba, bb);
      return hit;
    });
    return hit;
  });
  result.t_hit = t_hit;
  return result;
}

}  // namespace undergrowth::sim
