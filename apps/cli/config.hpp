// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Estimator parameters from a YAML file (`--config FILE`) and from command-line overrides.
/// The file mirrors EstimatorParams: top-level keys, and the sections `model:` (HeightModelParams),
/// `builder:` (ModelBuilderParams) and `grid:` (GroundGridParams), each key spelt as the field;
/// plus `stereo:` (StereoRunSettings: the stereo front end of `run` on `sensor: stereo` datasets).
/// Unknown keys and wrong types are errors naming the file and the key (a typo must not silently
/// fall back to a default).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "undergrowth/online_estimator.hpp"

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

/// Everything a --config file holds.
struct RunConfig {
  EstimatorParams estimator;
  StereoRunSettings stereo;
};

/// @throws std::runtime_error naming the file, the key and the problem.
RunConfig read_run_config(const std::filesystem::path& file);
/// read_run_config(file).estimator.
EstimatorParams read_estimator_config(const std::filesystem::path& file);

/// The parameters as a YAML document that read_run_config() reads back.
std::string run_config_yaml(const RunConfig& config);
/// The estimator part alone (no `stereo:` section).
std::string estimator_config_yaml(const EstimatorParams& params);

/// Applies the common command-line overrides (unset ones leave the value alone).
void apply_overrides(EstimatorParams& params,
                     std::optional<std::uint64_t> seed,
                     std::optional<int> threads,
                     std::optional<double> budget_ms,
                     std::optional<int> sweeps);

}  // namespace undergrowth::cli
