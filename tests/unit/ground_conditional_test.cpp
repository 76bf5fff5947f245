// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground_conditional.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"
#include "support/reference_sampler.hpp"
#include "undergrowth/ground/seen_ground_kernel.hpp"

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

TEST_CASE("Shift tables equal HeightModel::log_density at integer, half and random shifts",
          "[ground_grid][detail]") {
  std::mt19937_64 rng(11);
  // Dyadic bin and offset: f = 1/2 is exact, so the edge steps are tested exactly.
  HeightModelParams mp;
  mp.bin_size = 0.25;
  mp.min_offset = -0.5;
  mp.max_offset = 1.0;
  const HeightModel<> m = random_model(rng, mp);
  undergrowth::detail::ShiftTables t;
  CHECK(t.assign(m));
  CHECK_FALSE(t.assign(m));  // unchanged
  for (int k = -12; k <= 12; ++k) {
    const undergrowth::detail::HistogramEntry e{k, 1U, 1.0};
    for (int q = -40; q <= 40; ++q) {
      const double h = q * 0.125;  // integer and half shifts
      const double want = m.log_density((k + 0.5) * mp.bin_size - h);
      CHECK(t.cross_sum(&e, 1, h, k, k) == Approx(want).epsilon(1e-12));
      CHECK(t.cross_sum(&e, 1, h) == Approx(want).epsilon(1e-12));
    }
    for (int q = 0; q < 50; ++q) {
      const double h = uniform(rng, -3.0, 3.0);
      const double want = m.log_density((k + 0.5) * mp.bin_size - h);
      CHECK(t.cross_sum(&e, 1, h, k, k) == Approx(want).epsilon(1e-12));
    }
  }
}

TEST_CASE("Fast conditional log-probabilities equal the reference implementation",
          "[ground_grid][oracle]") {
  std::mt19937_64 rng(5);
  for (const DataWeighting weighting :
       {DataWeighting::kNormalised, DataWeighting::kCountWeighted, DataWeighting::kTempered}) {
    for (int trial = 0; trial < 3; ++trial) {
      HeightModelParams mp;
      mp.min_offset = trial == 1 ? -0.437 : -0.5;  // not a multiple of the bin size
      mp.max_offset = trial == 2 ? 0.6 : 1.0;
      mp.floor_fraction = trial == 2 ? 0.05 : 1e-3;
      const HeightModel<> model = random_model(rng, mp);
      GroundGridParams p = small_params(7, 6);
      p.weighting = weighting;
      p.bridge_radius = 2;
      p.bound_quantile = 0.0;  // the reference has the paper's bounds (robust: cell_states_test)
      GroundGrid<> grid(p);
      undergrowth::testing::ReferenceSampler<HeightModel<>> ref(p, grid.geometry());
      Points pts;
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) {
          if (uniform(rng, 0.0, 1.0) < 0.3) continue;  // some cells without data
          const double ground = 0.2 + 0.05 * c - 0.03 * r;
          const int n = 1 + static_cast<int>(uniform(rng, 0.0, 30.0));
          add_cell_points(pts, c, r, p.resolution, ground, n,
                          [&] { return uniform(rng, -0.2, 1.3) * uniform(rng, 0.0, 1.0); });
        }
      }
      grid.add_frame(pts);
      ref.add(pts);
      grid.initialise_new_cells(model);
      run(grid, model, 3);
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) ref.cell(r, c).h = grid.sample(slot(grid, c, r));
      }
      int compared = 0;
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) {
          const std::size_t s = slot(grid, c, r);
          const auto& cell = ref.cell(r, c);
          const undergrowth::HeightBounds b = grid.bounds(s);
          if (std::isnan(cell.lo)) {
            CHECK(std::isnan(b.lo));
            continue;
          }
          REQUIRE(b.lo == Approx(cell.lo).margin(1e-12));
          REQUIRE(b.hi == Approx(cell.hi).margin(1e-12));
          for (int q = 0; q < 40; ++q) {
            double h = uniform(rng, cell.lo, cell.hi);
            // Every other draw on the lattice h = k * bin - min_offset (integer shifts).
            if (q % 2 == 0)
              h = std::round((h + mp.min_offset) / mp.bin_size) * mp.bin_size - mp.min_offset;
            if (h < cell.lo || h > cell.hi) continue;
            const double fast = grid.conditional_log_prob(s, h, model);
            const double slow = ref.log_conditional(r, c, h, model) + ref.entropy_offset(r, c);
            REQUIRE(std::isfinite(fast));
            CHECK(std::abs(fast - slow) <= 1e-9 * std::max(std::abs(slow), 1e-3));
            ++compared;
          }
          const double below = grid.conditional_log_prob(s, cell.lo - 1e-6, model);
          CHECK(below == -std::numeric_limits<double>::infinity());
        }
      }
      CHECK(compared > 500);
    }
  }
}

TEST_CASE("The conditional is the sum of its named terms", "[ground_grid]") {
  using namespace undergrowth;  // NOLINT(google-build-using-namespace)
  std::mt19937_64 rng(3);
  const HeightModel<> m = random_model(rng);
  detail::ShiftTables tables;
  tables.assign(m);
  const std::vector<detail::HistogramEntry> e = {{3, 2U, 2.0}, {-1, 1U, 1.0}, {7, 4U, 4.0}};
  CellData d{e.data(), e.size(), 7.0, data_weight(DataWeighting::kNormalised, 7.0, 10.0), -1, 7};
  const ConditionalTerms terms{2.5, 1.0 / (2.0 * 0.03 * 0.03)};
  for (int k = 0; k < 50; ++k) {
    const double h = uniform(rng, -0.2, 0.2);
    const double mean = uniform(rng, -0.1, 0.1);
    const double want = -2.5 * h + d.factor * tables.cross_sum(e.data(), e.size(), h) -
                        (h - mean) * (h - mean) / (2.0 * 0.03 * 0.03);
    CHECK(log_conditional(d, h, tables, terms, true, mean) == Approx(want).epsilon(1e-12));
    CHECK(log_conditional(d, h, tables, terms, false, mean) ==
          Approx(want + (h - mean) * (h - mean) * terms.inv_two_sigma2).epsilon(1e-12));
    CHECK(log_data(d, h, tables) <= log_data_upper_bound(d, tables));
    const double h2 = h + uniform(rng, -0.05, 0.05);
    CHECK(log_prior_change(h, h2, 2.5) ==
          Approx(log_prior(h2, 2.5) - log_prior(h, 2.5)).margin(1e-12));
    CHECK(log_smoothing_change(h, h2, mean, terms.inv_two_sigma2) ==
          Approx(log_smoothing(h2, mean, terms.inv_two_sigma2) -
                 log_smoothing(h, mean, terms.inv_two_sigma2))
              .margin(1e-9));
  }
  const CellData none{};
  CHECK(log_data(none, 0.1, tables) == 0.0);
  CHECK(data_weight(DataWeighting::kNormalised, 4.0, 10.0) == 0.25);
  CHECK(data_weight(DataWeighting::kCountWeighted, 4.0, 10.0) == 1.0);
  CHECK(data_weight(DataWeighting::kTempered, 4.0, 10.0) == 1.0);
  CHECK(data_weight(DataWeighting::kTempered, 40.0, 10.0) == 0.25);
  CHECK(data_weight(DataWeighting::kNormalised, 0.0, 10.0) == 0.0);
}

TEST_CASE("mean_8 averages the neighbours that have a state", "[ground_grid]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double patch[9] = {1.0, nan, 3.0, nan, 100.0, 5.0, nan, nan, 8.0};
  double m = -1.0;
  REQUIRE(undergrowth::neighbour_mean(patch + 4, 3, m));
  CHECK(m == Approx((1.0 + 3.0 + 5.0 + 8.0) / 4.0));  // the centre is not a neighbour
  double empty[9] = {nan, nan, nan, nan, 2.0, nan, nan, nan, nan};
  m = -1.0;
  CHECK_FALSE(undergrowth::neighbour_mean(empty + 4, 3, m));
  CHECK(m == -1.0);
}

TEST_CASE(
    "Under a matched model the tempered data term's posterior mean beats the median, its "
    "maximum lies on the bin lattice",
    "[ground_grid]") {
  // 2000 cells of 30 points, heights N(h, 8 mm), scored with Eq. (3) under a model learned from
  // 400k offsets of the same distribution (1 cm bins, no prior). Point bins and model bins share
  // the lattice and log M is linear between bin centres, so the log-likelihood is piecewise
  // linear in h with every kink at a multiple of the bin size: its maximum lies on the lattice
  // (an extra bin / sqrt(12) of error). The sampler reports a posterior mean instead, which is
  // not quantised and, with the default tempering c(n) = n0 / n, is more accurate than the median.
  std::mt19937_64 rng(31);
  std::normal_distribution<double> noise(0.0, 0.008);
  HeightModelParams mp;
  mp.prior_strength = 0.0;
  HeightModel<> model(mp);
  std::vector<double> dz(400000);
  for (double& v : dz) v = noise(rng);
  model.add_samples(dz, std::vector<double>(dz.size(), 1.0));
  undergrowth::detail::ShiftTables tables;
  tables.assign(model);
  constexpr int kCells = 2000;
  constexpr int kPoints = 30;
  constexpr double kStep = 0.0002;  // [m] grid of h for the maximum and the posterior mean
  double se_mean = 0.0, se_median = 0.0, bias = 0.0;
  int on_lattice = 0;
  for (int c = 0; c < kCells; ++c) {
    const double truth = uniform(rng, 0.0, 1.0);
    std::vector<double> z(kPoints);
    std::map<std::int32_t, double> bins;
    for (double& v : z) {
      v = truth + noise(rng);
      bins[static_cast<std::int32_t>(std::floor(v / mp.bin_size))] += 1.0;
    }
    std::vector<undergrowth::detail::HistogramEntry> e;
    for (const auto& [bin, w] : bins) e.push_back({bin, static_cast<std::uint32_t>(w), w});
    const undergrowth::CellData d{
        e.data(),        e.size(),
        double{kPoints}, undergrowth::GroundGridParams{}.tempering_count / kPoints,
        e.front().bin,   e.back().bin};
    std::vector<double> h, lp;
    for (double x = truth - 0.08; x <= truth + 0.08; x += kStep) {
      h.push_back(x);
      lp.push_back(undergrowth::log_data(d, x, tables));
    }
    const std::size_t best =
        static_cast<std::size_t>(std::max_element(lp.begin(), lp.end()) - lp.begin());
    // The maximum is a kink: within one grid step of a multiple of the bin size.
    const double to_lattice = std::abs(h[best] / mp.bin_size - std::round(h[best] / mp.bin_size));
    on_lattice += to_lattice * mp.bin_size <= kStep ? 1 : 0;
    double wsum = 0.0, hsum = 0.0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      const double p = std::exp(lp[i] - lp[best]);
      wsum += p;
      hsum += p * h[i];
    }
    const double mean = hsum / wsum;
    std::nth_element(z.begin(), z.begin() + kPoints / 2, z.end());
    const double median = z[kPoints / 2];
    se_mean += (mean - truth) * (mean - truth);
    se_median += (median - truth) * (median - truth);
    bias += mean - truth;
  }
  const double rmse_mean = std::sqrt(se_mean / kCells);
  const double rmse_median = std::sqrt(se_median / kCells);
  INFO("posterior mean RMSE " << 1000 * rmse_mean << " mm, median " << 1000 * rmse_median
                              << " mm, on lattice " << on_lattice);
  CHECK(on_lattice == kCells);
  CHECK(rmse_mean < 0.9 * rmse_median);
  CHECK(std::abs(bias / kCells) < 0.3e-3);
}

TEST_CASE("The seen-ground kernel is a Laplace density on the bin lattice", "[ground_grid][seen]") {
  const undergrowth::SeenGroundKernel k(0.01, 0.012);
  const std::vector<double>& t = k.log_table();
  REQUIRE(t.size() % 2 == 0);
  const std::size_t half = t.size() / 2;
  CHECK(k.min_offset() == Approx(-0.01 * static_cast<double>(half)));
  CHECK(-k.min_offset() >= 6.0 * 0.012);  // reaches past 6 b
  double mass = 0.0;
  for (std::size_t j = 0; j < t.size(); ++j) {
    const double u = k.min_offset() + (static_cast<double>(j) + 0.5) * 0.01;  // bin centre
    CHECK(t[j] == Approx(std::max(-std::log(2.0 * 0.012) - std::abs(u) / 0.012, k.log_floor())));
    CHECK(t[j] == Approx(t[t.size() - 1 - j]));  // symmetric about 0
    mass += std::exp(t[j]) * 0.01;
  }
  CHECK(mass == Approx(1.0).margin(0.05));  // a density (midpoint rule, 1 cm bins)
  CHECK(k.log_floor() == Approx(-std::log(2.0 * 0.012) - 6.0));
  CHECK(k.log_floor() == t.front());  // flat from 6 b on, inside the table and beyond
  CHECK_THROWS_AS(undergrowth::SeenGroundKernel(0.01, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(undergrowth::SeenGroundKernel(0.0, 0.01), std::invalid_argument);
  // Under Eq. (3) its maximum is at the median of the points, whatever the outliers.
  undergrowth::detail::ShiftTables tables;
  tables.assign(k);
  const std::vector<undergrowth::detail::HistogramEntry> e = {
      {20, 3, 3.0}, {21, 4, 4.0}, {22, 2, 2.0}, {-30, 1, 1.0}, {70, 1, 1.0}};
  const undergrowth::CellData d{e.data(), e.size(), 11.0, 1.0, -30, 70};
  double best = -1e300;
  double best_h = 0.0;
  for (double h = 0.0; h <= 0.5; h += 0.0005) {
    const double v = undergrowth::log_data(d, h, tables);
    if (v > best) {
      best = v;
      best_h = h;
    }
  }
  CHECK(best_h == Approx(0.215).margin(0.0051));  // the median bin's centre, 0.215
}
