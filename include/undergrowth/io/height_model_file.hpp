// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The height-model file (warm starts; compiled: link undergrowth::io). Text, format
/// "undergrowth-height-model 1":
///
///     undergrowth-height-model 1
///     bin_size <m>            HeightModelParams, each number with 17 significant digits
///     min_offset <m>
///     max_offset <m>
///     floor_fraction <1>
///     prior_strength <1>
///     sample_weight <1>       HeightModel::sample_weight()
///     num_bins <B>
///     counts
///     <count of bin 0>        B lines: the raw counts (prior included), 17 significant digits
///     ...
///
/// Files are written atomically through undergrowth/io/atomic_file.hpp.

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <utility>
#include <vector>

#include "undergrowth/height_model.hpp"

namespace undergrowth::io {

/// What a height-model file holds.
struct HeightModelFileData {
  HeightModelParams params;
  double sample_weight = 0.0;
  std::vector<double> counts;  ///< One per bin.
};

/// Writes `data` atomically. @throws std::runtime_error naming `file` when it cannot be written.
void write_height_model_file(const std::filesystem::path& file, const HeightModelFileData& data);

/// Reads and validates a height-model file.
/// @throws std::runtime_error naming the file and the problem (missing, wrong header, bad or
/// missing field, invalid parameters, wrong number of counts, negative or non-finite count or
/// sample weight, data after the counts).
HeightModelFileData read_height_model_file(const std::filesystem::path& file);

/// Saves `model` (its parameters, sample weight and raw counts) to `file`, atomically.
/// @throws std::runtime_error naming `file` when it cannot be written.
template <typename Scalar>
void save_height_model(const std::filesystem::path& file, const HeightModel<Scalar>& model) {
  HeightModelFileData data;
  data.params = model.params();
  data.sample_weight = model.sample_weight();
  data.counts.assign(model.counts().begin(), model.counts().end());
  write_height_model_file(file, data);
}

/// Loads a model written by save_height_model(): same parameters, counts and sample weight.
/// @throws std::runtime_error naming the file and the problem (see read_height_model_file()).
template <typename Scalar = double>
HeightModel<Scalar> load_height_model(const std::filesystem::path& file) {
  HeightModelFileData data = read_height_model_file(file);
  std::vector<Scalar> counts(data.counts.size());
  for (std::size_t b = 0; b < counts.size(); ++b) counts[b] = static_cast<Scalar>(data.counts[b]);
  try {
    return HeightModel<Scalar>(data.params, std::move(counts), data.sample_weight);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

}  // namespace undergrowth::io
