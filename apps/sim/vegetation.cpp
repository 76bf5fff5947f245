// SPDX-License-Identifier: BSD-3-Clause
#include "sim/vegetation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

#include "sim/random.hpp"

namespace undergrowth::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::uint32_t kKindShift = 30;
constexpr std::uint32_t kIndexMask = (1U << kKindShift) - 1U;
constexpr float kNoTop = -std::numeric_limits<float>::infinity();

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("VegetationParams: " + what);
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Smallest root in [t0, t1] of a t^2 + 2 b t + c = 0 entering the surface (the minus root);
// inf when none.
double entry_root(double a, double b, double c, double t0, double t1) {
  if (a <= 1e-18) return std::numeric_limits<double>::infinity();
  const double disc = b * b - a * c;
  if (disc < 0.0) return std::numeric_limits<double>::infinity();
  const double t = (-b - std::sqrt(disc)) / a;
  return (t >= t0 && t <= t1) ? t : std::numeric_limits<double>::infinity();
}

}  // namespace

void VegetationParams::validate() const {
  require(tile_size > 0.0 && tile_size <= 100.0, "tile_size must be in (0, 100] m");
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const StalkLayer& l = layers[i];
    const std::string at = "layers[" + std::to_string(i) + "].";
    require(l.density >= 0.0 && l.density <= 20000.0, at + "density must be in [0, 20000] /m^2");
    require(l.stalks_per_plant >= 1.0, at + "stalks_per_plant must be >= 1");
    require(l.row_jitter >= 0.0 && l.cluster_spread >= 0.0, at + "jitters must be >= 0");
    require(l.height_min > 0.0 && l.height_max >= l.height_min,
            at + "heights must satisfy 0 < height_min <= height_max");
    require(l.height_sd >= 0.0 && l.height_field_sd >= 0.0 && l.height_field_length > 0.0,
            at + "height spreads >= 0 and height_field_length > 0");
    require(l.broken_fraction >= 0.0 && l.broken_fraction <= 1.0,
            at + "broken_fraction must be in [0, 1]");
    require(l.diameter_min > 0.0 && l.diameter_max >= l.diameter_min,
            at + "diameters must satisfy 0 < diameter_min <= diameter_max");
    require(l.lean_sd >= 0.0 && std::abs(l.lean_bias) < 1.0, at + "lean_sd >= 0, |lean_bias| < 1");
    require(l.density_variation >= 0.0 && l.density_variation < 1.0 && l.density_length > 0.0,
            at + "density_variation in [0, 1) and density_length > 0");
    require(l.patch_fraction > 0.0 && l.patch_fraction <= 1.0 && l.patch_length > 0.0,
            at + "patch_fraction in (0, 1] and patch_length > 0");
    require(l.track_flatten >= 0.0 && l.track_flatten <= 1.0,
            at + "track_flatten must be in [0, 1]");
  }
  require(straw.pieces_per_m2 >= 0.0 && straw.pieces_per_m2 <= 5000.0,
          "straw.pieces_per_m2 must be in [0, 5000]");
  require(straw.length_min > 0.0 && straw.length_max >= straw.length_min,
          "straw lengths must satisfy 0 < length_min <= length_max");
  require(straw.diameter_min > 0.0 && straw.diameter_max >= straw.diameter_min,
          "straw diameters must satisfy 0 < diameter_min <= diameter_max");
  require(straw.along_rows >= 0.0 && straw.along_rows <= 1.0, "straw.along_rows in [0, 1]");
  require(tussocks.per_m2 >= 0.0 && tussocks.per_m2 <= 20.0, "tussocks.per_m2 in [0, 20]");
  require(tussocks.radius_min > 0.0 && tussocks.radius_max >= tussocks.radius_min,
          "tussock radii must satisfy 0 < radius_min <= radius_max");
  require(tussocks.height_min > 0.0 && tussocks.height_max >= tussocks.height_min,
          "tussock heights must satisfy 0 < height_min <= height_max");
}

Vegetation::Vegetation(const VegetationParams& params,
                       const CropRows& rows,
                       const Terrain& terrain,
                       std::uint64_t seed,
                       const detail::WalkGrid& index)
    : params_(params), rows_(rows), grid_(index) {
  params_.validate();
  rows_.validate();
  if (!(grid_.size > 0.0) || grid_.nx <= 0 || grid_.ny <= 0) {
    throw std::invalid_argument("Vegetation: the index grid must have cells");
  }
  generate(terrain, seed);
  build_index();
}

void Vegetation::generate(const Terrain& terrain, std::uint64_t seed) {
  const double x_lo = grid_.x0;
  const double y_lo = grid_.y0;
  const double x_hi = grid_.x0 + grid_.nx * grid_.size;
  const double y_hi = grid_.y0 + grid_.ny * grid_.size;
  const double tile = params_.tile_size;
  const auto ti0 = static_cast<std::int64_t>(std::floor(x_lo / tile));
  const auto ti1 = static_cast<std::int64_t>(std::floor(x_hi / tile));
  const auto tj0 = static_cast<std::int64_t>(std::floor(y_lo / tile));
  const auto tj1 = static_cast<std::int64_t>(std::floor(y_hi / tile));
  const double cr = std::cos(rows_.direction);
  const double sr = std::sin(rows_.direction);
  const double noise_sd = ValueNoise::standard_deviation();
  auto inside = [&](double x, double y) {
    return x >= x_lo && x < x_hi && y >= y_lo && y < y_hi;
  };
  // Per-layer smooth fields: density modulation, mean height, patches.
  struct LayerFields {
    ValueNoise density;
    ValueNoise height;
    ValueNoise patch;
    double patch_threshold;
  };
  std::vector<LayerFields> fields;
  for (std::size_t li = 0; li < params_.layers.size(); ++li) {
    const StalkLayer& layer = params_.layers[li];
    const auto salt = static_cast<std::int64_t>(li);
    fields.push_back({ValueNoise(hash_key(seed, 301, salt), layer.density_length),
                      ValueNoise(hash_key(seed, 302, salt), layer.height_field_length),
                      ValueNoise(hash_key(seed, 303, salt), layer.patch_length),
                      layer.patch_fraction < 1.0
                          ? noise_sd * upper_normal_quantile(layer.patch_fraction)
                          : 0.0});
  }
  // One batch per row of tiles; rows are generated on two threads and concatenated in order,
  // so the primitives (and their order) do not depend on the split.
  struct Batch {
    std::vector<Stalk> stalks;
    std::vector<Straw> straws;
    std::vector<Lobe> lobes;
    std::size_t crushed = 0;
  };
  auto generate_row = [&](std::int64_t tj, Batch& out) {
    auto add_straw = [&](const Eigen::Vector2d& a2, const Eigen::Vector2d& b2, double r) {
      const Eigen::Vector3d a(a2.x(), a2.y(), terrain.height(a2.x(), a2.y()) + r);
      const Eigen::Vector3d b(b2.x(), b2.y(), terrain.height(b2.x(), b2.y()) + r);
      const Eigen::Vector3d axis = b - a;
      const double len = axis.norm();
      if (!(len > 1e-6)) return;
      const Eigen::Vector3d u = axis / len;
      out.straws.push_back({static_cast<float>(a.x()), static_cast<float>(a.y()),
                            static_cast<float>(a.z()), static_cast<float>(u.x()),
                            static_cast<float>(u.y()), static_cast<float>(u.z()),
                            static_cast<float>(len), static_cast<float>(r)});
    };
    for (std::size_t li = 0; li < params_.layers.size(); ++li) {
      const StalkLayer& layer = params_.layers[li];
      if (!(layer.density > 0.0)) continue;
      const auto salt = static_cast<std::int64_t>(li);
      const LayerFields& field = fields[li];
      const double max_mod = 1.0 + layer.density_variation;
      // Acceptance of a candidate plant at (x, y): density modulation and patch membership.
      auto accept_probability = [&](double x, double y) {
        double p = (1.0 + layer.density_variation * field.density(x, y)) / max_mod;
        if (layer.patch_fraction < 1.0) {
          p *= smoothstep(field.patch_threshold - 0.05, field.patch_threshold + 0.05,
                          field.patch(x, y));
        }
        return p;
      };
      const double plants_per_m2 = layer.density / layer.stalks_per_plant;
      auto emit_plant = [&](double px, double py, Stream& rng) {
        if (!rng.bernoulli(accept_probability(px, py))) return;
        const int n = 1 + rng.poisson(layer.stalks_per_plant - 1.0);
        const double mean_h =
            layer.height + layer.height_field_sd * field.height(px, py) / noise_sd;
        for (int s = 0; s < n; ++s) {
          const double x = px + layer.cluster_spread * rng.normal();
          const double y = py + layer.cluster_spread * rng.normal();
          double h = mean_h + layer.height_sd * rng.normal();
          if (rng.bernoulli(layer.broken_fraction))
            h = rng.uniform(layer.height_min, std::max(h, layer.height_min));
          h = std::clamp(h, layer.height_min, layer.height_max);
          const double r = 0.5 * rng.uniform(layer.diameter_min, layer.diameter_max);
          // Lean as a slope (horizontal offset per metre of height); for the small angles of
          // standing stubble the slope and the angle agree within 1 %.
          const double lean_along = layer.lean_bias + layer.lean_sd * rng.normal();
          const double lean_across = layer.lean_sd * rng.normal();
          const double crush = rng.uniform();
          if (!inside(x, y)) continue;
          if (crush < layer.track_flatten &&
              crush < layer.track_flatten * terrain.track_fraction(x, y)) {
            // Crushed by the traffic that made the rut: lies along the track, base where it stood.
            const double ang =
                rows_.direction + 0.3 * rng.normal() + (rng.bernoulli(0.5) ? 0.0 : kPi);
            const Eigen::Vector2d base(x, y);
            add_straw(base, base + h * Eigen::Vector2d(std::cos(ang), std::sin(ang)), r);
            ++out.crushed;
            continue;
          }
          const double ground = terrain.height(x, y);
          // The base is sunk 2 cm so that no gap opens under it on sloping ground.
          out.stalks.push_back({static_cast<float>(x), static_cast<float>(y),
                                static_cast<float>(ground - 0.02), static_cast<float>(ground + h),
                                static_cast<float>(lean_along * cr - lean_across * sr),
                                static_cast<float>(lean_along * sr + lean_across * cr),
                                static_cast<float>(r)});
        }
      };
      for (std::int64_t ti = ti0; ti <= ti1; ++ti) {
        const double bx0 = static_cast<double>(ti) * tile;
        const double by0 = static_cast<double>(tj) * tile;
        const std::uint64_t tile_key = hash_key(seed, 310 + salt, ti, tj);
        if (layer.in_rows) {
          // Rows: across coordinate c = -x sin + y cos = offset + k * spacing.
          double cmin = std::numeric_limits<double>::infinity();
          double cmax = -cmin;
          for (const double cx : {bx0, bx0 + tile}) {
            for (const double cy : {by0, by0 + tile}) {
              const double c = -cx * sr + cy * cr;
              cmin = std::min(cmin, c);
              cmax = std::max(cmax, c);
            }
          }
          const auto k0 =
              static_cast<std::int64_t>(std::ceil((cmin - rows_.offset) / rows_.spacing));
          const auto k1 =
              static_cast<std::int64_t>(std::floor((cmax - rows_.offset) / rows_.spacing));
          for (std::int64_t k = k0; k <= k1; ++k) {
            const double c = rows_.offset + static_cast<double>(k) * rows_.spacing;
            // Row points: p(a) = a * (cr, sr) + c * (-sr, cr); clip a to the tile.
            double a0 = -std::numeric_limits<double>::infinity();
            double a1 = -a0;
            const double px0 = -c * sr;
            const double py0 = c * cr;
            bool empty = false;
            for (int axis = 0; axis < 2; ++axis) {
              const double dir = axis == 0 ? cr : sr;
              const double p0 = axis == 0 ? px0 : py0;
              const double lo = axis == 0 ? bx0 : by0;
              if (std::abs(dir) < 1e-12) {
                if (p0 < lo || p0 >= lo + tile) empty = true;
                continue;
              }
              double ta = (lo - p0) / dir;
              double tb = (lo + tile - p0) / dir;
              if (ta > tb) std::swap(ta, tb);
              a0 = std::max(a0, ta);
              a1 = std::min(a1, tb);
            }
            if (empty || !(a1 > a0)) continue;
            Stream rng(hash_key(tile_key, k));
            const int plants = rng.poisson(plants_per_m2 * rows_.spacing * (a1 - a0) * max_mod);
            for (int p = 0; p < plants; ++p) {
              const double a = rng.uniform(a0, a1);
              const double off = layer.row_jitter * rng.normal();
              emit_plant(a * cr - (c + off) * sr, a * sr + (c + off) * cr, rng);
            }
          }
        } else {
          Stream rng(tile_key);
          const int plants = rng.poisson(plants_per_m2 * tile * tile * max_mod);
          for (int p = 0; p < plants; ++p) {
            const double x = bx0 + tile * rng.uniform();
            const double y = by0 + tile * rng.uniform();
            emit_plant(x, y, rng);
          }
        }
      }
    }
    for (std::int64_t ti = ti0; ti <= ti1; ++ti) {
      const double bx0 = static_cast<double>(ti) * tile;
      const double by0 = static_cast<double>(tj) * tile;
      if (params_.straw.pieces_per_m2 > 0.0) {
        const StrawParams& sp = params_.straw;
        Stream rng(hash_key(seed, 401, ti, tj));
        const int n = rng.poisson(sp.pieces_per_m2 * tile * tile);
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d c(bx0 + tile * rng.uniform(), by0 + tile * rng.uniform());
          const double len = rng.uniform(sp.length_min, sp.length_max);
          const double r = 0.5 * rng.uniform(sp.diameter_min, sp.diameter_max);
          const double ang = rng.bernoulli(sp.along_rows) ? rows_.direction + 0.25 * rng.normal()
                                                          : rng.uniform(0.0, kPi);
          if (!inside(c.x(), c.y())) continue;
          const Eigen::Vector2d u(std::cos(ang), std::sin(ang));
          add_straw(c - 0.5 * len * u, c + 0.5 * len * u, r);
        }
      }
      if (params_.tussocks.per_m2 > 0.0) {
        const TussockParams& tp = params_.tussocks;
        Stream rng(hash_key(seed, 402, ti, tj));
        const int n = rng.poisson(tp.per_m2 * tile * tile);
        for (int i = 0; i < n; ++i) {
          const double cx = bx0 + tile * rng.uniform();
          const double cy = by0 + tile * rng.uniform();
          const double radius = rng.uniform(tp.radius_min, tp.radius_max);
          const double height = rng.uniform(tp.height_min, tp.height_max);
          const int lobes = 1 + static_cast<int>(rng.uniform() * 3.0);
          for (int l = 0; l < lobes; ++l) {
            const double scale = l == 0 ? 1.0 : rng.uniform(0.55, 0.85);
            const double ang = rng.uniform(0.0, 2.0 * kPi);
            const double off = l == 0 ? 0.0 : 0.5 * radius * rng.uniform();
            const double lx = cx + off * std::cos(ang);
            const double ly = cy + off * std::sin(ang);
            if (!inside(lx, ly)) continue;
            // Centre a little below the ground so the lobe meets it with a steep flank.
            const double ground = terrain.height(lx, ly);
            const double b = 1.1 * height * scale;
            out.lobes.push_back({static_cast<float>(lx), static_cast<float>(ly),
                                 static_cast<float>(ground + height * scale - b),
                                 static_cast<float>(radius * scale), static_cast<float>(b)});
          }
        }
      }
    }
  };
  const auto num_rows = static_cast<std::size_t>(tj1 - tj0 + 1);
  std::vector<Batch> batches(num_rows);
  auto worker = [&](std::size_t first) {
    for (std::size_t r = first; r < num_rows; r += 2) {
      generate_row(tj0 + static_cast<std::int64_t>(r), batches[r]);
    }
  };
  std::thread helper(worker, 1);
  worker(0);
  helper.join();
  for (Batch& b : batches) {
    stalks_.insert(stalks_.end(), b.stalks.begin(), b.stalks.end());
    straws_.insert(straws_.end(), b.straws.begin(), b.straws.end());
    lobes_.insert(lobes_.end(), b.lobes.begin(), b.lobes.end());
    counts_.crushed += b.crushed;
    b = Batch{};
  }
  counts_.stalks = stalks_.size();
  counts_.straws = straws_.size();
  counts_.lobes = lobes_.size();
}

void Vegetation::add_stalk(const Eigen::Vector2d& base,
                           double z_bottom,
                           double z_top,
                           double radius) {
  stalks_.push_back({static_cast<float>(base.x()), static_cast<float>(base.y()),
                     static_cast<float>(z_bottom), static_cast<float>(z_top), 0.0F, 0.0F,
                     static_cast<float>(radius)});
  counts_.stalks = stalks_.size();
  build_index();
}

void Vegetation::build_index() {
  if (stalks_.size() + straws_.size() + lobes_.size() > kIndexMask) {
    throw std::invalid_argument("Vegetation: too many primitives for the index");
  }
  const std::size_t cells = static_cast<std::size_t>(grid_.nx) * grid_.ny;
  struct Box {
    double x0, y0, x1, y1, top;
  };
  auto stalk_box = [](const Stalk& s) {
    const double h = static_cast<double>(s.z1 - s.z0);
    const double tx = static_cast<double>(s.x) + static_cast<double>(s.lx) * h;
    const double ty = static_cast<double>(s.y) + static_cast<double>(s.ly) * h;
    const double r = static_cast<double>(s.r);
    return Box{std::min(static_cast<double>(s.x), tx) - r,
               std::min(static_cast<double>(s.y), ty) - r,
               std::max(static_cast<double>(s.x), tx) + r,
               std::max(static_cast<double>(s.y), ty) + r, static_cast<double>(s.z1)};
  };
  auto straw_box = [](const Straw& s) {
    const double r = static_cast<double>(s.r);
    const double len = static_cast<double>(s.len);
    const double bx = static_cast<double>(s.ax) + static_cast<double>(s.ux) * len;
    const double by = static_cast<double>(s.ay) + static_cast<double>(s.uy) * len;
    const double bz = static_cast<double>(s.az) + static_cast<double>(s.uz) * len;
    return Box{
        std::min(static_cast<double>(s.ax), bx) - r, std::min(static_cast<double>(s.ay), by) - r,
        std::max(static_cast<double>(s.ax), bx) + r, std::max(static_cast<double>(s.ay), by) + r,
        std::max(static_cast<double>(s.az), bz) + r};
  };
  auto lobe_box = [](const Lobe& l) {
    const double a = static_cast<double>(l.a);
    return Box{static_cast<double>(l.cx) - a, static_cast<double>(l.cy) - a,
               static_cast<double>(l.cx) + a, static_cast<double>(l.cy) + a,
               static_cast<double>(l.cz) + static_cast<double>(l.b)};
  };
  cell_top_.assign(cells, kNoTop);
  std::vector<std::uint32_t> count(cells + 1, 0);
  // Two passes over the same visitor: count, then fill.
  auto for_each_cell = [&](const Box& b, auto&& f) {
    const int ix0 = std::max(0, static_cast<int>(std::floor((b.x0 - grid_.x0) / grid_.size)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((b.y0 - grid_.y0) / grid_.size)));
    const int ix1 =
        std::min(grid_.nx - 1, static_cast<int>(std::floor((b.x1 - grid_.x0) / grid_.size)));
    const int iy1 =
        std::min(grid_.ny - 1, static_cast<int>(std::floor((b.y1 - grid_.y0) / grid_.size)));
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) f(static_cast<std::size_t>(iy) * grid_.nx + ix);
    }
  };
  auto visit_all = [&](auto&& f) {
    for (std::size_t i = 0; i < stalks_.size(); ++i) {
      const Box b = stalk_box(stalks_[i]);
      for_each_cell(b, [&](std::size_t c) { f(c, static_cast<std::uint32_t>(i), b.top); });
    }
    for (std::size_t i = 0; i < straws_.size(); ++i) {
      const Box b = straw_box(straws_[i]);
      for_each_cell(b, [&](std::size_t c) {
        f(c, (1U << kKindShift) | static_cast<std::uint32_t>(i), b.top);
      });
    }
    for (std::size_t i = 0; i < lobes_.size(); ++i) {
      const Box b = lobe_box(lobes_[i]);
      for_each_cell(b, [&](std::size_t c) {
        f(c, (2U << kKindShift) | static_cast<std::uint32_t>(i), b.top);
      });
    }
  };
  visit_all([&](std::size_t c, std::uint32_t, double top) {
    ++count[c + 1];
    cell_top_[c] = std::max(cell_top_[c], static_cast<float>(top));
  });
  for (std::size_t c = 0; c < cells; ++c) count[c + 1] += count[c];
  cell_start_ = count;
  entries_.assign(count[cells], Entry{0, 0.0F});
  std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
  visit_all([&](std::size_t c, std::uint32_t entry, double top) {
    entries_[fill[c]++] = Entry{entry, static_cast<float>(top)};
  });
  for (std::size_t c = 0; c < cells; ++c) {
    std::sort(entries_.begin() + cell_start_[c], entries_.begin() + cell_start_[c + 1],
              [](const Entry& a, const Entry& b) {
                return a.top > b.top || (a.top == b.top && a.id < b.id);
              });
  }
}

// The per-kind tests are defined before their uses so that the compiler inlines them into the
// cell walk.
inline double Vegetation::hit_stalk(
    const Stalk& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1) {
  double t = std::numeric_limits<double>::infinity();
  const double z0 = static_cast<double>(s.z0);
  const double z1 = static_cast<double>(s.z1);
  const double lx = static_cast<double>(s.lx);
  const double ly = static_cast<double>(s.ly);
  const double r = static_cast<double>(s.r);
  // Sheared coordinates: q(t) = ray_xy - base - lean * (ray_z - z0) = q0 + t w.
  const double qx = o.x() - static_cast<double>(s.x) - lx * (o.z() - z0);
  const double qy = o.y() - static_cast<double>(s.y) - ly * (o.z() - z0);
  const double wx = d.x() - lx * d.z();
  const double wy = d.y() - ly * d.z();
  const double a = wx * wx + wy * wy;
  const double b = qx * wx + qy * wy;
  const double c = qx * qx + qy * qy - r * r;
  const double ts = entry_root(a, b, c, t0, t1);
  if (std::isfinite(ts)) {
    const double z = o.z() + ts * d.z();
    if (z >= z0 && z <= z1) t = ts;
  }
  if (d.z() < 0.0) {  // through the cut top
    const double tc = (z1 - o.z()) / d.z();
    if (tc >= t0 && tc <= t1 && tc < t) {
      const double ex = qx + tc * wx;
      const double ey = qy + tc * wy;
      if (ex * ex + ey * ey <= r * r) t = tc;
    }
  }
  return t;
}

inline double Vegetation::hit_straw(
    const Straw& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1) {
  double t = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d u(static_cast<double>(s.ux), static_cast<double>(s.uy),
                          static_cast<double>(s.uz));
  const Eigen::Vector3d m =
      o - Eigen::Vector3d(static_cast<double>(s.ax), static_cast<double>(s.ay),
                          static_cast<double>(s.az));
  const double md = m.dot(u);
  const double dd = d.dot(u);
  const Eigen::Vector3d mp = m - md * u;
  const Eigen::Vector3d dp = d - dd * u;
  const double r = static_cast<double>(s.r);
  const double ts = entry_root(dp.squaredNorm(), mp.dot(dp), mp.squaredNorm() - r * r, t0, t1);
  if (std::isfinite(ts)) {
    const double axial = md + ts * dd;
    if (axial >= 0.0 && axial <= static_cast<double>(s.len)) t = ts;
  }
  return t;
}

inline double Vegetation::hit_lobe(
    const Lobe& l, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1) {
  const double ia = 1.0 / static_cast<double>(l.a);
  const double ib = 1.0 / static_cast<double>(l.b);
  const Eigen::Vector3d m((o.x() - static_cast<double>(l.cx)) * ia,
                          (o.y() - static_cast<double>(l.cy)) * ia,
                          (o.z() - static_cast<double>(l.cz)) * ib);
  const Eigen::Vector3d dd(d.x() * ia, d.y() * ia, d.z() * ib);
  return entry_root(dd.squaredNorm(), m.dot(dd), m.squaredNorm() - 1.0, t0, t1);
}

double Vegetation::intersect_primitive(std::uint32_t entry,
                                       const Eigen::Vector3d& o,
                                       const Eigen::Vector3d& d,
                                       double t0,
                                       double t1) const {
  const std::uint32_t index = entry & kIndexMask;
  switch (entry >> kKindShift) {
    case 0:
      return hit_stalk(stalks_[index], o, d, t0, t1);
    case 1:
      return hit_straw(straws_[index], o, d, t0, t1);
    default:
      return hit_lobe(lobes_[index], o, d, t0, t1);
  }
}

Vegetation::Hit Vegetation::intersect_brute_force(const Eigen::Vector3d& o,
                                                  const Eigen::Vector3d& d,
                                                  double t0,
                                                  double t1) const {
  Hit best;
  auto consider = [&](std::uint32_t entry) {
    const double t = intersect_primitive(entry, o, d, t0, t1);
    if (t < best.t) {
      best.t = t;
      const std::uint32_t kind = entry >> kKindShift;
      best.kind = kind == 0 ? SurfaceKind::kStalk
                            : (kind == 1 ? SurfaceKind::kStraw : SurfaceKind::kTussock);
    }
  };
  for (std::size_t i = 0; i < stalks_.size(); ++i) consider(static_cast<std::uint32_t>(i));
  for (std::size_t i = 0; i < straws_.size(); ++i) {
    consider((1U << kKindShift) | static_cast<std::uint32_t>(i));
  }
  for (std::size_t i = 0; i < lobes_.size(); ++i) {
    consider((2U << kKindShift) | static_cast<std::uint32_t>(i));
  }
  return best;
}

Vegetation::Hit Vegetation::intersect(const Eigen::Vector3d& o,
                                      const Eigen::Vector3d& d,
                                      double t0,
                                      double t1) const {
  Hit best;
  if (entries_.empty() || !(t1 >= t0)) return best;
  if (!detail::clip_to_grid(grid_, o, d, t0, t1)) return best;
  detail::walk_cells(grid_, o, d, t0, t1, [&](int ix, int iy, double ta, double tb) {
    const std::size_t cell = static_cast<std::size_t>(iy) * grid_.nx + ix;
    const double top = static_cast<double>(cell_top_[cell]);
    const double zmin = std::min(o.z() + ta * d.z(), o.z() + tb * d.z());
    if (zmin > top) return false;
    const double z_skip = zmin - 1e-6;  // margin for the float-rounded tops
    const double t_lim = std::min(best.t, t1);
    for (std::uint32_t e = cell_start_[cell]; e < cell_start_[cell + 1]; ++e) {
      if (static_cast<double>(entries_[e].top) < z_skip) break;  // all later ones are lower
      const std::uint32_t entry = entries_[e].id;
      const std::uint32_t kind = entry >> kKindShift;
      const std::uint32_t index = entry & kIndexMask;
      const double t = kind == 0 ? hit_stalk(stalks_[index], o, d, t0, t_lim)
                                 : intersect_primitive(entry, o, d, t0, t_lim);
      if (t < best.t) {
        best.t = t;
        best.kind = kind == 0 ? SurfaceKind::kStalk
                              : (kind == 1 ? SurfaceKind::kStraw : SurfaceKind::kTussock);
      }
    }
    return best.t <= tb;
  });
  if (best.t > t1) best.t = std::numeric_limits<double>::infinity();
  return best;
}

}  // namespace undergrowth::sim
