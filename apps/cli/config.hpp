// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Estimator parameters from a YAML file (`--config FILE`) and from command-line overrides.
/// The file mirrors EstimatorParams: top-level keys, and the sections `model:` (HeightModelParams),
/// `builder:` (ModelBuilderParams) and `grid:` (GroundGridParams), each key spelt as the field
/// and listed once in undergrowth/params_fields.hpp; plus `stereo:` (StereoRunSettings: the
/// stereo front end of `run` on `sensor: stereo` datasets, listed below). Unknown or repeated
/// keys, wrong types, integers out of range and values outside the documented ranges are errors
/// naming the file and the key (a typo must not silently fall back to a default).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <type_traits>

#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/params_fields.hpp"

namespace undergrowth::cli {

/// The camera-independent settings of the stereo front end (SGBM's disparity search follows the
/// dataset's camera, see apps::stereo_params_for). Defaults are apps::StereoParams' and
/// apps::BelowGroundFilter's.
struct StereoRunSettings {
  double min_range = apps::StereoParams{}.min_range;  ///< [m]
  double max_range = apps::StereoParams{}.max_range;  ///< [m]
  int border = apps::StereoParams{}.border;           ///< [px]
  double min_texture = apps::StereoParams{}.min_texture;
  bool drop_unchecked_left = apps::StereoParams{}.drop_unchecked_left;
  int uniqueness_ratio = apps::SgbmParams{}.uniqueness_ratio;        ///< [%]
  int speckle_window_size = apps::SgbmParams{}.speckle_window_size;  ///< [px]
  apps::BelowGroundFilter below_ground;

  /// Copies the settings into `params` (the rest stays as the camera made it).
  void apply(apps::StereoParams& params) const;
};

/// The `stereo:` section's fields (see undergrowth/params_fields.hpp). The ranges are those
/// apps::StereoParams::validate() and apps::BelowGroundFilter::validate() enforce.
template <class P, class V>
std::enable_if_t<std::is_same_v<std::remove_const_t<P>, StereoRunSettings>> visit_fields(P& p,
                                                                                         V&& v) {
  v(ParamField{"min_range", "m", "points closer to the left camera are dropped", incl(0.0)},
    p.min_range);
  v(ParamField{"max_range", "m", "points farther are dropped; > min_range", excl(0.0)},
    p.max_range);
  v(ParamField{"border", "px", "ignore this many pixels at each image border", incl(0.0)},
    p.border);
  v(ParamField{"min_texture", "grey levels", "pixels with less texture get no disparity; 0: off",
               incl(0.0)},
    p.min_texture);
  v(ParamField{"drop_unchecked_left", "", "drop matches SGBM's left-right check cannot check"},
    p.drop_unchecked_left);
  v(ParamField{"uniqueness_ratio", "%", "SGBM's uniqueness margin", incl(0.0), incl(100.0)},
    p.uniqueness_ratio);
  v(ParamField{"speckle_window_size", "px", "SGBM's speckle filter window; 0: off", incl(0.0)},
    p.speckle_window_size);
  v(ParamField{"below_ground_filter", "", "drop points far below the wheel plane"},
    p.below_ground.enabled);
  v(ParamField{"below_ground_margin", "m", "allowance at the vehicle (ruts, furrows, roll)",
               incl(0.0)},
    p.below_ground.margin);
  v(ParamField{"below_ground_max_grade_deg", "deg", "steepest drop relative to the wheel plane",
               excl(0.0), excl(90.0)},
    p.below_ground.max_grade_deg);
}

/// Everything a --config file holds.
struct RunConfig {
  EstimatorParams estimator;
  StereoRunSettings stereo;
};

/// @throws std::runtime_error naming the file, the key and the problem.
RunConfig read_run_config(const std::filesystem::path& file);
/// The same from YAML text; `name` stands for the file in messages (e.g. "config").
RunConfig read_run_config_text(const std::string& yaml, const std::string& name);
/// SpeedLimiterParams from YAML text whose keys are its field list's (params_fields.hpp), read
/// and validated like a --config section; `name` stands for the source in messages.
SpeedLimiterParams read_speed_limiter_text(const std::string& yaml, const std::string& name);
/// read_run_config(file).estimator.
EstimatorParams read_estimator_config(const std::filesystem::path& file);

/// The parameters as a YAML document that read_run_config() reads back.
std::string run_config_yaml(const RunConfig& config);
/// The estimator part alone (no `stereo:` section).
std::string estimator_config_yaml(const EstimatorParams& params);

/// docs/config.md: every key of every section with its default, accepted values, unit and
/// meaning, generated from the field lists (`undergrowth config --markdown`).
std::string config_reference_markdown();

/// Applies the common command-line overrides (unset ones leave the value alone).
void apply_overrides(EstimatorParams& params,
                     std::optional<std::uint64_t> seed,
                     std::optional<int> threads,
                     std::optional<double> budget_ms,
                     std::optional<int> sweeps);

}  // namespace undergrowth::cli
