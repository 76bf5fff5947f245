// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The paper's conditional of one cell's ground height (section 3.2), term by term. Every user
/// of the conditional (the brute-force initialisation, the Metropolis step, conditional_log_prob)
/// goes through these functions, so each equation is written once:
///
///     log P(h_i | h_Ni, O_i) = log_prior(h_i)                       Eq. (2): -lambda_g h_i
///                            + log_data(O_i, h_i)                   Eq. (3): c(n) sum_b O_ib log M
///                            + log_smoothing(h_i, mean_8(h_Ni))     Eq. (4)
///                                                                    = Eq. (1), log_conditional
///
/// up to an h-independent constant, inside the cell's bounds. Heights are world z [m]; O_i is the
/// cell's histogram of ABSOLUTE point heights on the lattice z = k * bin_size, n_i its total
/// weight and c(n) the data weighting (data_weight(); c(n) = 1/n is the paper's normalised form).

#include <cstddef>
#include <cstdint>

#include "undergrowth/detail/histogram_shift.hpp"
#include "undergrowth/ground_grid_params.hpp"

namespace undergrowth {

/// A cell's observations as the data term sees them.
struct CellData {
  const detail::HistogramEntry* entries = nullptr;  ///< Non-empty bins, in storage order.
  std::size_t size = 0;                             ///< Number of entries (0: no data).
  double weight = 0.0;                              ///< n: the sum of the entries' weights.
  double factor = 0.0;                              ///< c(n), see data_weight().
  std::int32_t min_bin = 0;                         ///< Lowest / highest entry bin (size > 0).
  std::int32_t max_bin = 0;
};

/// c(n), the weight of the data term (Eq. 3) for a cell of total point weight n > 0 (0 for
/// n <= 0): 1/n (normalised, the paper), 1 (count weighted) or min(n, n0)/n (tempered).
[[nodiscard]] inline double data_weight(DataWeighting weighting,
                                        double n,
                                        double tempering_count) noexcept {
  if (!(n > 0.0)) return 0.0;
  switch (weighting) {
    case DataWeighting::kNormalised:
      return 1.0 / n;
    case DataWeighting::kCountWeighted:
      return 1.0;
    case DataWeighting::kTempered:
      return (n < tempering_count ? n : tempering_count) / n;
  }
  return 0.0;
}

/// Eq. (2): the exponential prior on the ground height, -lambda_g h.
[[nodiscard]] inline double log_prior(double h, double lambda_g) noexcept {
  return -lambda_g * h;
}

/// Eq. (2) from h to h_new: log_prior(h_new) - log_prior(h), as -lambda_g (h_new - h).
[[nodiscard]] inline double log_prior_change(double h, double h_new, double lambda_g) noexcept {
  return -lambda_g * (h_new - h);
}

/// Eq. (3): c(n) sum_b O_b log M(z_b - h) through the model's shift tables; 0 without data.
[[nodiscard]] inline double log_data(const CellData& d,
                                     double h,
                                     const detail::ShiftTables& tables) {
  return d.size == 0 ? 0.0
                     : d.factor * tables.cross_sum(d.entries, d.size, h, d.min_bin, d.max_bin);
}

/// An upper bound of log_data(d, h) over every h: c(n) n max log M, plus a margin for rounding.
/// The Metropolis step rejects without evaluating Eq. (3) when even this bound cannot accept
/// (exact early rejection).
[[nodiscard]] inline double log_data_upper_bound(const CellData& d,
                                                 const detail::ShiftTables& tables) noexcept {
  const double cap = d.factor * d.weight * tables.max_log();
  return cap + 1e-9 * (cap < 0.0 ? -cap : cap) + 1e-12;
}

/// mean_8 of Eq. (4): the mean of the 8-connected neighbours of *centre that have a state (are
/// not NaN), in a row-major layout with `row_stride` elements per row; summed in a fixed order
/// (top row left to right, left, right, bottom row), so results are deterministic. False, with
/// `mean` untouched, when no neighbour has a state (the cell then has no smoothing term).
[[nodiscard]] inline bool neighbour_mean(const double* centre,
                                         std::ptrdiff_t row_stride,
                                         double& mean) noexcept {
  double sum = 0.0;
  int count = 0;
  const auto take = [&](double v) {
    if (v == v) {
      sum += v;
      ++count;
    }
  };
  const std::ptrdiff_t w = row_stride;
  take(centre[-w - 1]);
  take(centre[-w]);
  take(centre[-w + 1]);
  take(centre[-1]);
  take(centre[1]);
  take(centre[w - 1]);
  take(centre[w]);
  take(centre[w + 1]);
  if (count == 0) return false;
  mean = sum / static_cast<double>(count);
  return true;
}

/// Eq. (4): -(h - mean)^2 / (2 sigma_g^2), with inv_two_sigma2 = 1 / (2 sigma_g^2).
[[nodiscard]] inline double log_smoothing(double h, double mean, double inv_two_sigma2) noexcept {
  return -((h - mean) * (h - mean) * inv_two_sigma2);
}

/// Eq. (4) from h to h_new: log_smoothing(h_new) - log_smoothing(h), as
/// ((h - mean)^2 - (h_new - mean)^2) / (2 sigma_g^2).
[[nodiscard]] inline double log_smoothing_change(double h,
                                                 double h_new,
                                                 double mean,
                                                 double inv_two_sigma2) noexcept {
  const double e0 = h - mean;
  const double e1 = h_new - mean;
  return (e0 * e0 - e1 * e1) * inv_two_sigma2;
}

/// The constants of the conditional.
struct ConditionalTerms {
  double lambda_g = 0.0;        ///< Eq. (2) [1/m].
  double inv_two_sigma2 = 0.0;  ///< 1 / (2 sigma_g^2) of Eq. (4) [1/m^2].
  [[nodiscard]] static ConditionalTerms from(const GroundGridParams& p) noexcept {
    return {p.lambda_g, 1.0 / (2.0 * p.sigma_g * p.sigma_g)};
  }
};

/// Eq. (1): log_prior + log_data + log_smoothing at h (no smoothing term when has_mean is
/// false); bounds are the caller's.
[[nodiscard]] inline double log_conditional(const CellData& d,
                                            double h,
                                            const detail::ShiftTables& tables,
                                            const ConditionalTerms& terms,
                                            bool has_mean,
                                            double mean) {
  double v = log_prior(h, terms.lambda_g) + log_data(d, h, tables);
  if (has_mean) v += log_smoothing(h, mean, terms.inv_two_sigma2);
  return v;
}

}  // namespace undergrowth
