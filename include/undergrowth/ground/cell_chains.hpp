// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// CellChains: the Markov chain of every cell's ground height (paper section 3.2) and the
/// running average of its samples, which is the estimate (GroundGridParams::sample_period,
/// average_window) and its uncertainty. Per storage slot, structure of arrays.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace undergrowth {

struct CellChains {
  explicit CellChains(std::size_t cells)
      : h(cells, kNaN),
        data(cells, 0.0),
        data_valid(cells, 0U),
        mean(cells, 0.0),
        var(cells, 0.0),
        samples(cells, 0U) {}

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  std::vector<double> h;                 ///< Current state [m]; NaN for a cell without a state.
  std::vector<double> data;              ///< log_data (Eq. 3) at h, when data_valid.
  std::vector<std::uint8_t> data_valid;  ///< data[s] holds log_data(h[s]) of the current model.
  std::vector<double> mean;              ///< Average of the samples [m].
  std::vector<double> var;               ///< Their variance [m^2].
  std::vector<std::uint32_t> samples;    ///< Number of samples averaged.

  /// No state, no samples (a cell entered the window).
  void reset(std::size_t s) noexcept {
    h[s] = kNaN;
    data_valid[s] = 0U;
    clear_samples(s);
  }
  void clear_samples(std::size_t s) noexcept {
    mean[s] = 0.0;
    var[s] = 0.0;
    samples[s] = 0U;
  }
  /// The estimate [m]: the average of the samples, or the state before the first sample.
  [[nodiscard]] double estimate(std::size_t s) const noexcept {
    return samples[s] > 0U ? mean[s] : h[s];
  }
  /// Folds sample x into the average: running mean / variance for the first `window` samples,
  /// then exponential averaging with weight 1 / window.
  void add_sample(std::size_t s, double x, std::uint32_t window) noexcept {
    const std::uint32_t n = samples[s] < 0x7FFFFFFFU ? samples[s] + 1U : samples[s];
    const double alpha = 1.0 / static_cast<double>(n < window ? n : window);
    const double d = x - mean[s];
    mean[s] += alpha * d;
    var[s] = (1.0 - alpha) * (var[s] + alpha * d * d);
    samples[s] = n;
  }

  [[nodiscard]] std::size_t memory_bytes() const noexcept {
    return h.capacity() * sizeof(double) + data.capacity() * sizeof(double) +
           data_valid.capacity() + mean.capacity() * sizeof(double) +
           var.capacity() * sizeof(double) + samples.capacity() * sizeof(std::uint32_t);
  }
};

}  // namespace undergrowth
