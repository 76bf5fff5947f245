// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// HeightModel: the distribution M(dz) of observed point heights relative to the true ground
/// (paper section 3.1, Fig. 3), learned online from wheel contacts, with a floor so that log M is
/// finite everywhere, and exponential forgetting. Its file format (warm starts) is in
/// undergrowth/io/height_model_file.hpp.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace undergrowth {

/// Parameters of HeightModel. Plain aggregate; heights are relative to the true ground [m].
struct HeightModelParams {
  double bin_size = 0.01;    ///< Histogram bin width [m]. > 0.
  double min_offset = -0.5;  ///< Lower edge of the first bin [m] (below-ground stereo errors).
  double max_offset = 1.0;   ///< Upper edge of the last bin [m] (tallest vegetation). > min_offset.
  /// Fraction of the probability mass spread uniformly over the bins (the floor), (0, 1). Beyond
  /// the range the density is this floor too, so log M is finite everywhere.
  double floor_fraction = 1e-3;
  /// Pseudo-count weight of the default prior (see default_prior_density()); 0 = none, so an empty
  /// model is uniform. Real samples outweigh it after a few wheel passes.
  double prior_strength = 200.0;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const {
    if (!(bin_size > 0.0 && bin_size <= 1.0)) {
      throw std::invalid_argument("HeightModelParams.bin_size must be in (0, 1]");
    }
    if (!(min_offset >= -50.0 && min_offset <= 50.0)) {
      throw std::invalid_argument("HeightModelParams.min_offset must be in [-50, 50]");
    }
    if (!(max_offset >= -50.0 && max_offset <= 50.0)) {
      throw std::invalid_argument("HeightModelParams.max_offset must be in [-50, 50]");
    }
    if (!(max_offset > min_offset)) {
      throw std::invalid_argument("HeightModelParams: need min_offset < max_offset");
    }
    if ((max_offset - min_offset) / bin_size > 10000.0) {
      throw std::invalid_argument(
          "HeightModelParams: (max_offset - min_offset) / bin_size must be <= 10000 bins");
    }
    if (!(floor_fraction > 0.0 && floor_fraction < 1.0)) {
      throw std::invalid_argument("HeightModelParams.floor_fraction must be in (0, 1)");
    }
    if (!(prior_strength >= 0.0) || !std::isfinite(prior_strength)) {
      throw std::invalid_argument("HeightModelParams.prior_strength must be finite and >= 0");
    }
  }
};

/// The default prior shape, used before any wheel contact: what a stereo camera sees of ground
/// under low vegetation when nothing is known. Density (unnormalised) of dz [m]:
///   0.5 * N(dz; 0, 0.03 m)               visible ground with ~3 cm of stereo noise, plus
///   0.5 * Exp(dz; mean 0.1 m), dz >= 0   vegetation tops above it.
/// Deliberately broad and generic: the learned model replaces it within a few metres of driving.
inline double default_prior_density(double dz) {
  constexpr double kNoise = 0.03;
  constexpr double kCanopyMean = 0.1;
  constexpr double kPi = 3.14159265358979323846;
  const double ground =
      std::exp(-0.5 * dz * dz / (kNoise * kNoise)) / (kNoise * std::sqrt(2 * kPi));
  const double canopy = dz >= 0.0 ? std::exp(-dz / kCanopyMean) / kCanopyMean : 0.0;
  return 0.5 * ground + 0.5 * canopy;
}

/// Histogram model M of heights relative to the true ground.
///
/// M_b = (1 - floor_fraction) * c_b / sum(c) + floor_fraction / B for bin b of B, so M is a proper
/// distribution over the bins and log M_b >= log(floor_fraction / B). Class invariants: counts are
/// finite and >= 0, and the log table always matches them: every writer (add, add_samples, decay,
/// cap_sample_weight, the constructors) rebuilds it before it returns (O(B) logs, B = num_bins()),
/// so const queries only read and are safe from several threads whenever no writer runs. Add
/// many samples with add_samples() (one rebuild for the batch), not add() in a loop.
template <typename Scalar = double>
class HeightModel {
 public:
  /// Starts from the default prior scaled to params.prior_strength.
  /// @throws std::invalid_argument for invalid params.
  explicit HeightModel(const HeightModelParams& params = {}) : params_(params) {
    params_.validate();
    const auto bins = static_cast<std::size_t>(
        std::llround((params_.max_offset - params_.min_offset) / params_.bin_size));
    counts_.assign(std::max<std::size_t>(bins, 1), Scalar(0));
    if (params_.prior_strength > 0.0) {
      double sum = 0.0;
      std::vector<double> shape(counts_.size());
      for (std::size_t b = 0; b < shape.size(); ++b) {
        shape[b] = default_prior_density(bin_center(b));
        sum += shape[b];
      }
      for (std::size_t b = 0; b < shape.size(); ++b) {
        counts_[b] = static_cast<Scalar>(params_.prior_strength * shape[b] / sum);
      }
    }
    rebuild_table();
  }

  /// Restores a saved state (see undergrowth/io/height_model_file.hpp): `counts` are the raw
  /// counts (prior included), one per bin of params' range; `sample_weight` as sample_weight().
  /// @throws std::invalid_argument for invalid params, a wrong number of counts, a negative or
  /// non-finite count or sample weight.
  HeightModel(const HeightModelParams& params, std::vector<Scalar> counts, double sample_weight)
      : HeightModel(without_prior(params)) {
    if (counts.size() != counts_.size()) {
      throw std::invalid_argument("HeightModel: " + std::to_string(counts.size()) +
                                  " counts for a range of " + std::to_string(counts_.size()) +
                                  " bins");
    }
    for (const Scalar c : counts) {
      if (!std::isfinite(static_cast<double>(c)) || c < Scalar(0)) {
        throw std::invalid_argument("HeightModel: a count is negative or not finite");
      }
    }
    if (!std::isfinite(sample_weight) || sample_weight < 0.0) {
      throw std::invalid_argument("HeightModel: sample_weight is negative or not finite");
    }
    params_.prior_strength = params.prior_strength;
    counts_ = std::move(counts);
    sample_weight_ = sample_weight;
    rebuild_table();
  }

  [[nodiscard]] const HeightModelParams& params() const noexcept { return params_; }
  [[nodiscard]] std::size_t num_bins() const noexcept { return counts_.size(); }
  [[nodiscard]] double bin_size() const noexcept { return params_.bin_size; }
  [[nodiscard]] double min_offset() const noexcept { return params_.min_offset; }
  /// Centre of bin b, relative to the ground [m].
  [[nodiscard]] double bin_center(std::size_t b) const noexcept {
    return params_.min_offset + (static_cast<double>(b) + 0.5) * params_.bin_size;
  }
  /// Raw (weighted, decayed) counts, prior included.
  [[nodiscard]] const std::vector<Scalar>& counts() const noexcept { return counts_; }
  [[nodiscard]] double total_weight() const noexcept { return total_; }
  /// Weight of real samples added since construction/load, after decay (prior excluded).
  [[nodiscard]] double sample_weight() const noexcept { return sample_weight_; }

  /// Adds one sample dz = z_point - z_ground [m] with a weight >= 0. Samples outside
  /// [min_offset, max_offset) or non-finite are ignored (returns false; nothing changes).
  /// O(B): the table is rebuilt; use add_samples() for many samples.
  bool add(double dz, double weight = 1.0) {
    if (!accumulate(dz, weight)) return false;
    rebuild_table();
    return true;
  }

  /// Adds samples dz[i] with weights[i], in order, as add() would one by one (the same counts
  /// bit for bit), and rebuilds the table once. Returns the number of samples used.
  /// O(n + B). @throws std::invalid_argument when the sizes differ.
  std::size_t add_samples(const std::vector<double>& dz, const std::vector<double>& weights) {
    if (dz.size() != weights.size()) {
      throw std::invalid_argument("HeightModel::add_samples: dz and weights differ in size");
    }
    std::size_t used = 0;
    for (std::size_t i = 0; i < dz.size(); ++i) used += accumulate(dz[i], weights[i]) ? 1 : 0;
    if (used > 0) rebuild_table();
    return used;
  }

  /// Exponential forgetting: multiplies every count by `factor` in (0, 1]. Forgetting alone does
  /// not change the shape of M; it lets new samples outweigh old ones.
  /// @throws std::invalid_argument for a factor outside (0, 1].
  void decay(double factor) {
    if (!(factor > 0.0 && factor <= 1.0)) {
      throw std::invalid_argument("HeightModel::decay: factor must be in (0, 1]");
    }
    for (Scalar& c : counts_) c = static_cast<Scalar>(static_cast<double>(c) * factor);
    sample_weight_ *= factor;
    rebuild_table();
  }

  /// Caps the weight a loaded model brings (warm starts): when sample_weight() > cap, multiplies
  /// every count (the prior's share too) by cap / sample_weight(), so M keeps its shape and
  /// sample_weight() becomes cap; otherwise nothing changes. cap = +infinity never scales.
  /// @throws std::invalid_argument unless cap > 0 (NaN included).
  void cap_sample_weight(double cap) {
    if (!(cap > 0.0)) {
      throw std::invalid_argument("HeightModel::cap_sample_weight: cap must be > 0, got " +
                                  std::to_string(cap));
    }
    if (!(sample_weight_ > cap)) return;
    const double factor = cap / sample_weight_;
    for (Scalar& c : counts_) c = static_cast<Scalar>(static_cast<double>(c) * factor);
    sample_weight_ = cap;
    rebuild_table();
  }

  /// log M_b for every bin (dimensionless log-probabilities).
  [[nodiscard]] const std::vector<double>& log_table() const noexcept { return log_table_; }
  /// log M beyond the model's range: log(floor_fraction / B).
  [[nodiscard]] double log_floor() const noexcept { return log_floor_; }
  /// Probability of bin b.
  [[nodiscard]] double probability(std::size_t b) const { return std::exp(log_table()[b]); }

  /// log M at a continuous offset dz [m]: linear interpolation of log M between bin centres,
  /// the edge bin's value within half a bin of the range, and log_floor() beyond. Always finite.
  [[nodiscard]] double log_density(double dz) const noexcept {
    const double u = (dz - params_.min_offset) / params_.bin_size - 0.5;
    const auto last = static_cast<double>(counts_.size() - 1);
    if (!(u >= -0.5 && u <= last + 0.5)) return log_floor_;  // also NaN dz
    if (u <= 0.0) return log_table_.front();
    if (u >= last) return log_table_.back();
    const auto b = static_cast<std::size_t>(u);
    const double f = u - static_cast<double>(b);
    return (1.0 - f) * log_table_[b] + f * log_table_[b + 1];
  }

  /// Cross-entropy term of Eq. (3): sum_b O_b log M(z_b - h) with the observation histogram O
  /// normalised to sum 1, given as absolute bin heights `z` [m] and weights `w` (same size).
  /// This is -KL(O || M_h) up to the h-independent entropy of O, so it orders shifts exactly as
  /// Eq. (3) does. Returns 0 for an empty histogram (no data: no data term).
  /// @throws std::invalid_argument when sizes differ.
  [[nodiscard]] double cross_entropy(const std::vector<double>& z,
                                     const std::vector<double>& w,
                                     double h) const {
    if (z.size() != w.size()) {
      throw std::invalid_argument("HeightModel::cross_entropy: z and w differ in size");
    }
    double sum = 0.0;
    double weight = 0.0;
    for (std::size_t i = 0; i < z.size(); ++i) {
      if (!(w[i] > 0.0)) continue;
      sum += w[i] * log_density(z[i] - h);
      weight += w[i];
    }
    return weight > 0.0 ? sum / weight : 0.0;
  }

  /// KL(O || M_h) of Eq. (3) (>= 0 up to interpolation), for tests and diagnostics.
  [[nodiscard]] double kl_divergence(const std::vector<double>& z,
                                     const std::vector<double>& w,
                                     double h) const {
    const double total = std::accumulate(w.begin(), w.end(), 0.0);
    if (!(total > 0.0)) return 0.0;
    double entropy_term = 0.0;
    for (const double wi : w) {
      if (wi > 0.0) entropy_term += (wi / total) * std::log(wi / total);
    }
    return entropy_term - cross_entropy(z, w, h);
  }

 private:
  static HeightModelParams without_prior(HeightModelParams params) noexcept {
    params.prior_strength = 0.0;
    return params;
  }
  /// Adds one sample to the counts (the table is left to the caller); false when ignored.
  bool accumulate(double dz, double weight) noexcept {
    if (!std::isfinite(dz) || !(weight >= 0.0) || !std::isfinite(weight)) return false;
    const double u = (dz - params_.min_offset) / params_.bin_size;
    if (!(u >= 0.0) || u >= static_cast<double>(counts_.size())) return false;
    counts_[static_cast<std::size_t>(u)] += static_cast<Scalar>(weight);
    sample_weight_ += weight;
    return true;
  }
  /// log_table_, log_floor_ and total_ from counts_ (no allocation after construction).
  void rebuild_table() {
    total_ = 0.0;
    for (const Scalar c : counts_) total_ += static_cast<double>(c);
    const auto bins = static_cast<double>(counts_.size());
    const double floor = params_.floor_fraction / bins;
    log_table_.resize(counts_.size());
    for (std::size_t b = 0; b < counts_.size(); ++b) {
      const double share = total_ > 0.0 ? static_cast<double>(counts_[b]) / total_ : 1.0 / bins;
      log_table_[b] = std::log((1.0 - params_.floor_fraction) * share + floor);
    }
    log_floor_ = std::log(floor);
  }

  HeightModelParams params_;
  std::vector<Scalar> counts_;
  double sample_weight_ = 0.0;
  std::vector<double> log_table_;  ///< log M_b, rebuilt by every writer.
  double log_floor_ = 0.0;
  double total_ = 0.0;  ///< Sum of counts_ at the last rebuild (= now).
};

}  // namespace undergrowth

// The default type is compiled into the undergrowth library (src/core): link
// undergrowth::undergrowth, or define UNDERGROWTH_HEADER_ONLY to instantiate it from this header
// instead.
#ifndef UNDERGROWTH_HEADER_ONLY
namespace undergrowth {
extern template class HeightModel<double>;
}  // namespace undergrowth
#endif
