// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Estimator parameters from a YAML file (`--config FILE`) and from command-line overrides.
/// The file mirrors EstimatorParams: top-level keys, and the sections `model:` (HeightModelParams),
/// `builder:` (ModelBuilderParams) and `grid:` (GroundGridParams), each key spelt as the field.
/// Unknown keys and wrong types are errors naming the file and the key (a typo must not silently
/// fall back to a default).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "undergrowth/online_estimator.hpp"

namespace undergrowth::cli {

/// @throws std::runtime_error naming the file, the key and the problem.
EstimatorParams read_estimator_config(const std::filesystem::path& file);

/// The parameters as a YAML document that read_estimator_config() reads back.
std::string estimator_config_yaml(const EstimatorParams& params);

/// Applies the common command-line overrides (unset ones leave the value alone).
void apply_overrides(EstimatorParams& params,
                     std::optional<std::uint64_t> seed,
                     std::optional<int> threads,
                     std::optional<double> budget_ms,
                     std::optional<int> sweeps);

}  // namespace undergrowth::cli
