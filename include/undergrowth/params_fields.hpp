// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The one list of every parameter struct's fields: key (spelt as the C++ member), unit, one-line
/// meaning and documented range. The `--config` reader and printer, docs/config.md and the
/// language bindings all iterate it; validate() enforces the same ranges (a test checks both
/// agree), plus the cross-field limits stated in each struct's validate().
///
///   visit_fields(params, v)   calls v(const ParamField&, member&) for each scalar field, in the
///                             order of the config file; params may be const.
///   visit_sections(est, v)    calls v(const ParamSection&, sub_struct&) for EstimatorParams'
///                             model, builder and grid sections.
///
/// Member types are bool, int, std::size_t, std::uint64_t, double, DataWeighting and Position2
/// (the range then applies to each coordinate). Not listed: GroundGridParams::bin_size, which
/// always equals HeightModelParams::bin_size.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/wheel_contact_model_builder.hpp"

namespace undergrowth {

/// One end of a documented range. An infinite end that is inclusive admits infinity itself
/// (YAML `.inf`); an exclusive infinite end only says "finite".
struct FieldBound {
  double value;
  bool inclusive;
};

inline constexpr double kFieldInf = std::numeric_limits<double>::infinity();
/// An end that belongs to the range (incl) or does not (excl); see ParamField::lo/hi.
constexpr FieldBound incl(double value) {
  return {value, true};
}
constexpr FieldBound excl(double value) {
  return {value, false};
}

/// A parameter field as the config file, its printer, the docs and the bindings see it.
struct ParamField {
  const char* key;   ///< Config key, spelt as the C++ member.
  const char* unit;  ///< "m", "ms", "cells", ...; "" when dimensionless or not a number.
  const char* doc;   ///< One line.
  FieldBound lo = excl(-kFieldInf);  ///< Lower end of the range (numbers only).
  FieldBound hi = excl(kFieldInf);   ///< Upper end of the range (numbers only).

  /// Whether x lies in [lo, hi] (NaN never does).
  [[nodiscard]] constexpr bool contains(double x) const {
    if (x != x) return false;
    if (x < lo.value || (x == lo.value && !lo.inclusive)) return false;
    if (x > hi.value || (x == hi.value && !hi.inclusive)) return false;
    return true;
  }
};

/// A section of EstimatorParams (a nested parameter struct).
struct ParamSection {
  const char* key;   ///< Config section name.
  const char* type;  ///< The C++ struct.
  const char* doc;   ///< One line.
};

/// Config spelling of DataWeighting.
inline constexpr std::array<std::pair<const char*, DataWeighting>, 3> kDataWeightingNames{{
    {"normalised", DataWeighting::kNormalised},
    {"count_weighted", DataWeighting::kCountWeighted},
    {"tempered", DataWeighting::kTempered},
}};

namespace detail {
template <class P, class T>
using if_params_t = std::enable_if_t<std::is_same_v<std::remove_const_t<P>, T>>;
}  // namespace detail

template <class P, class V>
detail::if_params_t<P, HeightModelParams> visit_fields(P& p, V&& v) {
  v(ParamField{"bin_size", "m", "histogram bin width", excl(0.0), incl(1.0)}, p.bin_size);
  v(ParamField{"min_offset", "m", "lower edge of the first bin (below-ground stereo errors)",
               incl(-50.0), incl(50.0)},
    p.min_offset);
  v(ParamField{"max_offset", "m",
               "upper edge of the last bin (tallest vegetation); > min_offset, at most 10000 bins",
               incl(-50.0), incl(50.0)},
    p.max_offset);
  v(ParamField{"floor_fraction", "", "probability mass spread uniformly over the bins (the floor)",
               excl(0.0), excl(1.0)},
    p.floor_fraction);
  v(ParamField{"prior_strength", "", "pseudo-count weight of the default prior; 0: none", incl(0.0),
               excl(kFieldInf)},
    p.prior_strength);
}

template <class P, class V>
detail::if_params_t<P, ModelBuilderParams> visit_fields(P& p, V&& v) {
  v(ParamField{"max_tracked_points", "points",
               "hard bound on the tracked points (about 37 bytes each)", incl(1.0), incl(1e7)},
    p.max_tracked_points);
  v(ParamField{"cell_size", "m", "side of the spatial hash cells of tracked points", incl(1e-3),
               incl(100.0)},
    p.cell_size);
  v(ParamField{"max_points_per_cell", "points",
               "points kept per hash cell (a uniform random subset beyond)", incl(1.0), incl(1e6)},
    p.max_points_per_cell);
  v(ParamField{"corridor_margin", "m", "tracked corridor: half the wheel width plus this",
               incl(0.0), incl(100.0)},
    p.corridor_margin);
  v(ParamField{"look_ahead", "m", "points tracked at most this far ahead of the front patch",
               excl(0.0), incl(1000.0)},
    p.look_ahead);
  v(ParamField{"wheel_clearance", "m", "points this close to a current patch are not tracked",
               incl(0.0), incl(100.0)},
    p.wheel_clearance);
  v(ParamField{"height_band", "m", "points farther above or below the contact plane are ignored",
               excl(0.0), incl(1000.0)},
    p.height_band);
  v(ParamField{"drop_behind_margin", "m", "tracked points this far behind the rear patch drop",
               incl(0.0), incl(1000.0)},
    p.drop_behind_margin);
  v(ParamField{"retain_margin", "m", "tracked points this far outside every corridor drop",
               incl(0.0), incl(1000.0)},
    p.retain_margin);
  v(ParamField{"forgetting_half_life", "s", "half-life of the model's counts; .inf: never forget",
               excl(0.0), incl(kFieldInf)},
    p.forgetting_half_life);
  v(ParamField{"forget_when_stationary", "",
               "false: the forgetting clock runs only while the vehicle moves"},
    p.forget_when_stationary);
  v(ParamField{"stationary_distance", "m",
               "a wheel moving less than this between updates counts as standing still", incl(0.0),
               incl(1000.0)},
    p.stationary_distance);
  v(ParamField{"max_sweep_distance", "m", "a longer wheel move is a jump, not swept", excl(0.0),
               incl(1e4)},
    p.max_sweep_distance);
  v(ParamField{"seed", "", "seed of the reservoir subsampling"}, p.seed);
  v(ParamField{"relief_cap", "m",
               "samples corrected for the map's relief within their patch, by at most this; 0: off",
               incl(0.0), incl(10.0)},
    p.relief_cap);
}

template <class P, class V>
detail::if_params_t<P, GroundGridParams> visit_fields(P& p, V&& v) {
  v(ParamField{"cols", "cells", "cells along world x; cols * rows <= 4e7", incl(1.0), incl(1e5)},
    p.cols);
  v(ParamField{"rows", "cells", "cells along world y", incl(1.0), incl(1e5)}, p.rows);
  v(ParamField{"resolution", "m", "cell side", incl(1e-3), incl(100.0)}, p.resolution);
  v(ParamField{"lambda_g", "1/m", "prior slope, Eq. (2): log P(h) = -lambda_g h", incl(0.0),
               excl(kFieldInf)},
    p.lambda_g);
  v(ParamField{"sigma_g", "m", "smoothing std, Eq. (4)", excl(0.0), excl(kFieldInf)}, p.sigma_g);
  v(ParamField{"weighting", "", "data term weighting by the cell's count n, Eq. (3)"}, p.weighting);
  v(ParamField{"canopy_rise", "m",
               "cells whose low is this far above their neighbourhood's get weight 1/n (0: off)",
               incl(0.0), incl(100.0)},
    p.canopy_rise);
  v(ParamField{"canopy_weight", "",
               "a canopy cell's data term weight times n (1: the paper's 1/n; 0: no data)",
               incl(0.0), incl(1.0)},
    p.canopy_weight);
  v(ParamField{"seen_spread", "m",
               "cells whose upper quartile is this close to their median use a Laplace kernel "
               "(0: off)",
               incl(0.0), incl(100.0)},
    p.seen_spread);
  v(ParamField{"seen_rise", "m",
               "seen ground: the median at most this far above the neighbours' mean estimate",
               incl(0.0), incl(100.0)},
    p.seen_rise);
  v(ParamField{"tempering_count", "", "n0 of the tempered weighting", excl(0.0), excl(kFieldInf)},
    p.tempering_count);
  v(ParamField{"proposal_sigma", "m", "std of the Gaussian MH proposal", excl(0.0),
               excl(kFieldInf)},
    p.proposal_sigma);
  v(ParamField{"bound_below", "m", "bounds of h: this below the nearby robust low height",
               incl(0.0), incl(100.0)},
    p.bound_below);
  v(ParamField{"bound_above", "m", "bounds of h: this above the nearby observed maximum", incl(0.0),
               incl(100.0)},
    p.bound_above);
  v(ParamField{"bound_radius", "cells", "radius of the bounds' neighbourhood (Chebyshev)",
               incl(0.0), incl(1000.0)},
    p.bound_radius);
  v(ParamField{"bound_quantile", "",
               "robust bounds: share of a cell's lowest points ignored (0: minimum)", incl(0.0),
               incl(0.5)},
    p.bound_quantile);
  v(ParamField{"bridge_radius", "cells", "cells without data this close to data are bridged",
               incl(0.0), incl(1000.0)},
    p.bridge_radius);
  v(ParamField{"bridge_between_data", "",
               "bridge only cells with data on two opposite sides (no extrapolation)"},
    p.bridge_between_data);
  v(ParamField{"init_subdivisions", "", "brute-force initialisation steps per histogram bin",
               incl(1.0), incl(1000.0)},
    p.init_subdivisions);
  v(ParamField{"sweeps_per_update", "sweeps", "sweeps per update when budget_ms is 0", incl(0.0),
               incl(1e4)},
    p.sweeps_per_update);
  v(ParamField{"budget_ms", "ms", "> 0: sweep until this time per update is spent (anytime)",
               incl(0.0), incl(1e4)},
    p.budget_ms);
  v(ParamField{"sample_period", "sweeps", "a sample of every cell each this many sweeps", incl(1.0),
               incl(1e4)},
    p.sample_period);
  v(ParamField{"average_window", "samples", "running mean, then moving average over this many",
               incl(1.0), incl(1e9)},
    p.average_window);
  v(ParamField{"horizon_frames", "frames", "observations of this many frames kept; 0: all",
               incl(0.0), incl(1e4)},
    p.horizon_frames);
  v(ParamField{"threads", "", "worker threads; results do not depend on it", incl(1.0),
               incl(256.0)},
    p.threads);
  v(ParamField{"seed", "", "seed of the per-cell random streams"}, p.seed);
}

template <class P, class V>
detail::if_params_t<P, EstimatorParams> visit_fields(P& p, V&& v) {
  v(ParamField{"window_ahead", "m", "the window is centred this far ahead of the base",
               incl(-1000.0), incl(1000.0)},
    p.window_ahead);
  v(ParamField{"recenter_distance", "m", "the window scrolls when its centre is this far off",
               incl(0.0), incl(1000.0)},
    p.recenter_distance);
  v(ParamField{"learn_model", "", "learn the height model from wheel contacts"}, p.learn_model);
  v(ParamField{"grid_anchor", "m", "world x, y of the grid lattice: cell edges at anchor + k res",
               incl(-1e8), incl(1e8)},
    p.grid_anchor);
  v(ParamField{"warm_start_weight", "",
               "a warm-start model is scaled down to this sample weight (1-4 m of driving)",
               excl(0.0), incl(kFieldInf)},
    p.warm_start_weight);
  v(ParamField{"std_from_wheels", "",
               "the std is at least the map error the wheels measure at the cell's depth"},
    p.std_from_wheels);
  v(ParamField{"track_sigma", "m",
               "run/evaluate correct the survey map by the wheels' tracks with this kernel std "
               "(0: off)",
               incl(0.0), incl(TrackCorrectionParams::kMaxSigma)},
    p.track_sigma);
  v(ParamField{"track_shrinkage", "contacts",
               "the track correction's shrinkage towards none, in contacts", incl(0.0),
               incl(TrackCorrectionParams::kMaxShrinkage)},
    p.track_shrinkage);
}

/// EstimatorParams' nested parameter structs, in the order of the config file.
template <class P, class V>
detail::if_params_t<P, EstimatorParams> visit_sections(P& p, V&& v) {
  v(ParamSection{"model", "HeightModelParams",
                 "The height-above-ground histogram (used when no warm-start model is given)"},
    p.model);
  v(ParamSection{"builder", "ModelBuilderParams",
                 "Learning the height model from wheel contacts (paper 3.1)"},
    p.builder);
  v(ParamSection{"grid", "GroundGridParams", "The grid and its sampler (paper 3.2)"}, p.grid);
}

template <class P, class V>
detail::if_params_t<P, SpeedLimiterParams> visit_fields(P& p, V&& v) {
  v(ParamField{"a_max", "m/s^2", "allowed vertical acceleration of a wheel contact, Eq. (6)",
               excl(0.0), excl(kFieldInf)},
    p.a_max);
  v(ParamField{"v_cap", "m/s", "speed where nothing limits", excl(0.0), excl(kFieldInf)}, p.v_cap);
  v(ParamField{"accel", "m/s^2", "longitudinal acceleration limit", excl(0.0), excl(kFieldInf)},
    p.accel);
  v(ParamField{"decel", "m/s^2", "braking limit", excl(0.0), excl(kFieldInf)}, p.decel);
  v(ParamField{"ds", "m", "arc-length step of the paths; <= window / 2", excl(0.0),
               excl(kFieldInf)},
    p.ds);
  v(ParamField{"smoothing_length", "m", "smoothing window W; 0: the contact length", incl(0.0),
               excl(kFieldInf)},
    p.smoothing_length);
  v(ParamField{"min_smoothing_length", "m", "lower bound on W", incl(0.0), excl(kFieldInf)},
    p.min_smoothing_length);
  v(ParamField{"unknown_speed", "m/s", "wheel speed over unknown ground; <= v_cap", incl(0.0),
               excl(kFieldInf)},
    p.unknown_speed);
  v(ParamField{"use_uncertainty", "", "lower speeds on uncertain ground"}, p.use_uncertainty);
  v(ParamField{"uncertainty_k", "", "|y''| inflated by this times std(y'')", incl(0.0),
               excl(kFieldInf)},
    p.uncertainty_k);
}

}  // namespace undergrowth
