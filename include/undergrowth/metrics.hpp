// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Height-map error metrics (docs/outputs.md, metrics.json; paper Table 1): errors are estimate -
/// truth over a common set of cells, reported in the units of the inputs (the CLI reports mm).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "undergrowth/grid/grid.hpp"

namespace undergrowth {

struct ErrorMetrics {
  double mean_error = std::numeric_limits<double>::quiet_NaN();     ///< ME: mean of (est - truth).
  double rmse = std::numeric_limits<double>::quiet_NaN();           ///< Root mean square error.
  double p95_abs_error = std::numeric_limits<double>::quiet_NaN();  ///< 95th pct of |est - truth|.
  std::size_t cells = 0;  ///< Cells the figures are computed over.
};

/// Percentile q in [0, 100] of `values` by linear interpolation between order statistics
/// (NumPy's default). NaN for an empty input. @throws std::invalid_argument for q outside [0, 100].
inline double percentile(std::vector<double> values, double q) {
  if (!(q >= 0.0 && q <= 100.0)) throw std::invalid_argument("percentile: q must be in [0, 100]");
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double rank = q / 100.0 * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double f = rank - static_cast<double>(lo);
  if (values[hi] == values[lo]) return values[lo];  // also for infinities
  return values[lo] + f * (values[hi] - values[lo]);
}

/// The median of `values`: percentile 50 (the mean of the two middle values for an even count).
/// NaN for an empty input.
inline double median(std::vector<double> values) {
  return percentile(std::move(values), 50.0);
}

/// Metrics over the cells where `mask` is true (mask.size() == estimate.size() == truth.size()).
/// A masked cell whose estimate or truth is not finite is an error: the caller chooses the
/// common cell set, so a method that leaves a chosen cell unknown must be noticed, not skipped.
/// @throws std::invalid_argument on size mismatch or a non-finite value in a masked cell.
template <typename A, typename B>
ErrorMetrics error_metrics(const std::vector<A>& estimate,
                           const std::vector<B>& truth,
                           const std::vector<bool>& mask) {
  if (estimate.size() != truth.size() || mask.size() != truth.size()) {
    throw std::invalid_argument("error_metrics: estimate, truth and mask differ in size");
  }
  std::vector<double> abs_errors;
  double sum = 0.0;
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!mask[i]) continue;
    const double e = static_cast<double>(estimate[i]) - static_cast<double>(truth[i]);
    if (!std::isfinite(e)) {
      throw std::invalid_argument("error_metrics: non-finite estimate or truth in cell " +
                                  std::to_string(i) + " of the common cell set");
    }
    sum += e;
    sum_sq += e * e;
    abs_errors.push_back(std::abs(e));
  }
  ErrorMetrics m;
  m.cells = abs_errors.size();
  if (m.cells == 0) return m;
  const auto n = static_cast<double>(m.cells);
  m.mean_error = sum / n;
  m.rmse = std::sqrt(sum_sq / n);
  m.p95_abs_error = percentile(std::move(abs_errors), 95.0);
  return m;
}

/// How well a map's std describes its errors (issue 11's calibration check): over the masked
/// cells, the share of errors within +-2 std and the median of |error| / std. For a Gaussian
/// error with a correct std they are 0.954 and 0.674. A cell with std 0 and a non-zero error
/// counts as outside (|error| / std = infinity).
struct Calibration {
  std::size_t cells = 0;                                             ///< Masked cells scored.
  double within_two_std = std::numeric_limits<double>::quiet_NaN();  ///< Share in [0, 1].
  double median_abs_z = std::numeric_limits<double>::quiet_NaN();    ///< median |error| / std.
};

/// Calibration of (estimate, std) against truth over `mask`; cells where any of the three is not
/// finite are skipped (the mask chooses the set; a std may be unknown where an estimate is not).
/// @throws std::invalid_argument on size mismatch.
template <typename A, typename S, typename B>
Calibration calibration(const std::vector<A>& estimate,
                        const std::vector<S>& std_dev,
                        const std::vector<B>& truth,
                        const std::vector<bool>& mask) {
  if (estimate.size() != truth.size() || std_dev.size() != truth.size() ||
      mask.size() != truth.size()) {
    throw std::invalid_argument("calibration: estimate, std, truth and mask differ in size");
  }
  std::vector<double> z;
  std::size_t inside = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!mask[i]) continue;
    const double e = std::abs(static_cast<double>(estimate[i]) - static_cast<double>(truth[i]));
    const double s = static_cast<double>(std_dev[i]);
    if (!std::isfinite(e) || !std::isfinite(s) || s < 0.0) continue;
    const double zi = s > 0.0 ? e / s : (e > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
    if (zi <= 2.0) ++inside;
    z.push_back(zi);
  }
  Calibration c;
  c.cells = z.size();
  if (c.cells == 0) return c;
  c.within_two_std = static_cast<double>(inside) / static_cast<double>(c.cells);
  c.median_abs_z = median(std::move(z));
  return c;
}

/// The common cell set: cells where truth and every given map are finite.
template <typename T>
std::vector<bool> common_cells(const Grid<T>& truth, const std::vector<const Grid<float>*>& maps) {
  std::vector<bool> mask(truth.data.size(), false);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    bool ok = std::isfinite(static_cast<double>(truth.data[i]));
    for (const Grid<float>* m : maps) {
      if (m->data.size() != truth.data.size()) {
        throw std::invalid_argument("common_cells: a map's size differs from the truth's");
      }
      ok = ok && std::isfinite(m->data[i]);
    }
    mask[i] = ok;
  }
  return mask;
}

/// The evaluation protocol (`run`'s metrics.json, `demo`'s tables and Figure 5, the tests): every
/// method is scored over one common cell set, common_cells(truth, maps), so the figures of the
/// methods compare the same cells. (A baseline map is NaN exactly where a cell has no
/// observation, so with the baselines among `maps` the set is also "observed at least once".)
struct Evaluation {
  std::vector<bool> cells;            ///< common_cells(truth, maps).
  std::vector<ErrorMetrics> methods;  ///< error_metrics() of each map over `cells`, in order.
};

/// Scores `maps` against `truth` by the protocol above.
/// @throws std::invalid_argument when a map's size differs from the truth's.
template <typename T>
Evaluation evaluate(const Grid<T>& truth, const std::vector<const Grid<float>*>& maps) {
  Evaluation e;
  e.cells = common_cells(truth, maps);
  e.methods.reserve(maps.size());
  for (const Grid<float>* m : maps)
    e.methods.push_back(error_metrics(m->data, truth.data, e.cells));
  return e;
}

/// The error map of `estimate` on `cells` (an Evaluation's): estimate - truth in float, NaN
/// outside `cells` (so a figure shows exactly the cells the metrics are computed over).
/// @throws std::invalid_argument when the sizes differ.
template <typename T>
Grid<float> error_map(const Grid<float>& estimate,
                      const Grid<T>& truth,
                      const std::vector<bool>& cells) {
  if (estimate.data.size() != truth.data.size() || cells.size() != truth.data.size()) {
    throw std::invalid_argument("error_map: estimate, truth and cells differ in size");
  }
  Grid<float> e = estimate;
  for (std::size_t i = 0; i < e.data.size(); ++i) {
    e.data[i] = cells[i] ? estimate.data[i] - static_cast<float>(truth.data[i])
                         : std::numeric_limits<float>::quiet_NaN();
  }
  return e;
}

}  // namespace undergrowth
