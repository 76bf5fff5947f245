// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/height_model.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "undergrowth/traits/height_model.hpp"

// Compile every member of the templates we ship (Sophus' trick).
template class undergrowth::HeightModel<double>;
template class undergrowth::HeightModel<float>;

using undergrowth::HeightModel;
using undergrowth::HeightModelParams;

namespace {

HeightModelParams no_prior_params() {
  HeightModelParams p;
  p.prior_strength = 0.0;
  return p;
}

template <typename Scalar>
double sum_counts(const HeightModel<Scalar>& m) {
  double s = 0.0;
  for (const Scalar c : m.counts()) s += static_cast<double>(c);
  return s;
}

// M_b computed straight from the definition in height_model.hpp, independent of log_table().
template <typename Scalar>
std::vector<double> direct_probabilities(const HeightModel<Scalar>& m) {
  const double total = sum_counts(m);
  const auto bins = static_cast<double>(m.num_bins());
  const double f = m.params().floor_fraction;
  std::vector<double> p;
  for (const Scalar c : m.counts()) {
    const double share = total > 0.0 ? static_cast<double>(c) / total : 1.0 / bins;
    p.push_back((1.0 - f) * share + f / bins);
  }
  return p;
}

// log M at a continuous offset, evaluated directly: piecewise-linear log M through the bin centres,
// flat half a bin beyond the first and last centre, the floor f / B further out.
template <typename Scalar>
double direct_log_density(const HeightModel<Scalar>& m, double dz) {
  const std::vector<double> p = direct_probabilities(m);
  const double lo = m.bin_center(0);
  const double hi = m.bin_center(m.num_bins() - 1);
  const double half = 0.5 * m.bin_size();
  if (dz < lo - half || dz > hi + half) {
    return std::log(m.params().floor_fraction / static_cast<double>(m.num_bins()));
  }
  if (dz <= lo) return std::log(p.front());
  if (dz >= hi) return std::log(p.back());
  for (std::size_t b = 0; b + 1 < p.size(); ++b) {
    const double c0 = m.bin_center(b);
    const double c1 = m.bin_center(b + 1);
    if (dz >= c0 && dz <= c1) {
      const double t = (dz - c0) / (c1 - c0);
      return (1.0 - t) * std::log(p[b]) + t * std::log(p[b + 1]);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// A model with a skewed, known shape: a ground peak and a canopy tail.
template <typename Scalar>
HeightModel<Scalar> skewed_model(unsigned seed) {
  HeightModel<Scalar> m(no_prior_params());
  std::mt19937 rng(seed);
  std::normal_distribution<double> ground(0.0, 0.02);
  std::exponential_distribution<double> canopy(1.0 / 0.15);
  for (int i = 0; i < 4000; ++i) m.add(ground(rng));
  for (int i = 0; i < 6000; ++i) m.add(canopy(rng));
  return m;
}

}  // namespace

TEST_CASE("HeightModel rejects invalid parameters", "[height_model]") {
  HeightModelParams p;
  SECTION("bin size") {
    p.bin_size = GENERATE(0.0, -0.01, std::numeric_limits<double>::quiet_NaN());
  }
  SECTION("range") {
    p.max_offset = p.min_offset;
  }
  SECTION("too many bins") {
    p.bin_size = 1e-9;
  }
  SECTION("floor fraction") {
    p.floor_fraction = GENERATE(0.0, 1.0, -0.1);
  }
  SECTION("prior strength") {
    p.prior_strength = GENERATE(-1.0, std::numeric_limits<double>::infinity());
  }
  CHECK_THROWS_AS(HeightModel<>(p), std::invalid_argument);
}

TEMPLATE_TEST_CASE("HeightModel bins sum to the number of in-range samples",
                   "[height_model]",
                   float,
                   double) {
  HeightModel<TestType> m(no_prior_params());
  REQUIRE(m.num_bins() == 150);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> dz(-0.5, 1.0);
  for (int i = 0; i < 1000; ++i) REQUIRE(m.add(dz(rng)));
  CHECK(sum_counts(m) == Approx(1000.0));
  CHECK(m.sample_weight() == Approx(1000.0));
  CHECK(m.total_weight() == Approx(1000.0));

  // Each sample lands in the bin whose edges contain it.
  HeightModel<TestType> one(no_prior_params());
  one.add(0.123);
  CHECK(static_cast<double>(one.counts()[62]) == 1.0);  // [0.12, 0.13) is bin (0.12 + 0.5) / 0.01
}

TEMPLATE_TEST_CASE("HeightModel ignores out-of-range and non-finite samples",
                   "[height_model]",
                   float,
                   double) {
  HeightModel<TestType> m(no_prior_params());
  CHECK(m.add(-0.5));       // lower edge is inside
  CHECK_FALSE(m.add(1.0));  // upper edge is outside
  CHECK_FALSE(m.add(-0.5001));
  CHECK_FALSE(m.add(7.0));
  CHECK_FALSE(m.add(std::numeric_limits<double>::quiet_NaN()));
  CHECK_FALSE(m.add(std::numeric_limits<double>::infinity()));
  CHECK_FALSE(m.add(0.1, -1.0));  // negative weight
  CHECK_FALSE(m.add(0.1, std::numeric_limits<double>::infinity()));
  CHECK(sum_counts(m) == Approx(1.0));
  CHECK(static_cast<double>(m.counts().front()) == 1.0);
}

TEMPLATE_TEST_CASE("HeightModel honours sample weights", "[height_model]", float, double) {
  HeightModel<TestType> m(no_prior_params());
  m.add(0.005, 2.5);
  m.add(0.005, 0.5);
  m.add(0.3, 1.0);
  CHECK(static_cast<double>(m.counts()[50]) == Approx(3.0));
  CHECK(static_cast<double>(m.counts()[80]) == Approx(1.0));
  CHECK(m.sample_weight() == Approx(4.0));
  // M follows the weights: bin 50 holds 3/4 of the non-floor mass.
  const double f = m.params().floor_fraction;
  CHECK(m.probability(50) == Approx((1.0 - f) * 0.75 + f / 150.0));
}

TEMPLATE_TEST_CASE("HeightModel log M is finite everywhere and M sums to one",
                   "[height_model]",
                   float,
                   double) {
  HeightModelParams p;
  p.prior_strength = GENERATE(0.0, 200.0);
  HeightModel<TestType> m(p);
  const bool with_samples = GENERATE(false, true);
  if (with_samples) m.add(0.02, 50.0);  // a single spike: most bins get only the floor

  double total = 0.0;
  for (std::size_t b = 0; b < m.num_bins(); ++b) total += m.probability(b);
  CHECK(total == Approx(1.0).epsilon(1e-9));

  for (const double dz :
       {-1e12, -3.0, -0.5, -0.5049, 0.0, 0.3333, 0.9999, 1.0049, 1.2, 1e12,
        std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
        std::numeric_limits<double>::quiet_NaN()}) {
    INFO("dz = " << dz);
    CHECK(std::isfinite(m.log_density(dz)));
    CHECK(m.log_density(dz) >= m.log_floor() - 1e-12);
  }
  CHECK(m.log_density(-3.0) == m.log_floor());
  CHECK(m.log_density(1e12) == m.log_floor());
  CHECK(m.log_floor() == Approx(std::log(p.floor_fraction / 150.0)));
  for (const double v : m.log_table()) CHECK(std::isfinite(v));
}

TEMPLATE_TEST_CASE("HeightModel log_density equals the table at centres and is linear between",
                   "[height_model]",
                   float,
                   double) {
  const HeightModel<TestType> m = skewed_model<TestType>(7);
  const std::vector<double>& table = m.log_table();
  const std::vector<double> direct = direct_probabilities(m);
  for (std::size_t b = 0; b < m.num_bins(); ++b) {
    INFO("bin " << b);
    CHECK(m.log_density(m.bin_center(b)) == Approx(table[b]).margin(1e-12));
    CHECK(table[b] == Approx(std::log(direct[b])).margin(1e-9));
  }
  for (std::size_t b = 0; b + 1 < m.num_bins(); b += 7) {
    for (const double t : {0.1, 0.25, 0.5, 0.9}) {
      const double dz = m.bin_center(b) + t * m.bin_size();
      INFO("bin " << b << " t " << t);
      CHECK(m.log_density(dz) == Approx((1.0 - t) * table[b] + t * table[b + 1]).margin(1e-9));
    }
  }
  // Within half a bin outside the outer centres: the edge bin's value.
  CHECK(m.log_density(m.bin_center(0) - 0.4 * m.bin_size()) == Approx(table.front()));
  CHECK(m.log_density(m.bin_center(m.num_bins() - 1) + 0.4 * m.bin_size()) == Approx(table.back()));
}

TEMPLATE_TEST_CASE("HeightModel cross-entropy and KL match a direct evaluation of Eq. 3",
                   "[height_model]",
                   float,
                   double) {
  const HeightModel<TestType> m = skewed_model<TestType>(11);
  // An observation histogram: absolute heights z_b of bins and their weights.
  std::vector<double> z;
  std::vector<double> w;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> weight(0.0, 5.0);
  for (int b = 0; b < 60; ++b) {
    z.push_back(2.0 + 0.01 * (b + 0.5));  // ground near z = 2 m
    w.push_back(b % 5 == 0 ? 0.0 : weight(rng));
  }
  const double total = std::accumulate(w.begin(), w.end(), 0.0);

  // Integer shifts put z - h on bin centres; fractional shifts fall between them; some shifts put
  // part of the histogram outside the model's range (floor).
  const double h = GENERATE(2.0, 2.07, 1.6, 2.003, 2.0451, 2.46, 0.0, 3.5);
  double direct_cross = 0.0;
  double direct_entropy = 0.0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (w[i] <= 0.0) continue;
    const double o = w[i] / total;
    direct_cross += o * direct_log_density(m, z[i] - h);
    direct_entropy += o * std::log(o);
  }
  INFO("h = " << h);
  CHECK(std::isfinite(m.cross_entropy(z, w, h)));
  CHECK(m.cross_entropy(z, w, h) == Approx(direct_cross).epsilon(1e-9));
  CHECK(m.kl_divergence(z, w, h) == Approx(direct_entropy - direct_cross).epsilon(1e-9));
}

TEST_CASE("HeightModel KL is zero for the model itself and smallest at the true shift",
          "[height_model]") {
  const HeightModel<double> m = skewed_model<double>(5);
  std::vector<double> z;
  std::vector<double> w;
  const double true_h = 0.73;
  for (std::size_t b = 0; b < m.num_bins(); ++b) {
    z.push_back(m.bin_center(b) + true_h);
    w.push_back(m.probability(b));
  }
  CHECK(m.kl_divergence(z, w, true_h) == Approx(0.0).margin(1e-12));
  double best_h = 0.0;
  double best_kl = std::numeric_limits<double>::infinity();
  for (int k = -100; k <= 100; ++k) {
    const double h = true_h + 0.0025 * k;
    const double kl = m.kl_divergence(z, w, h);
    CHECK(kl >= -1e-12);
    if (kl < best_kl) {
      best_kl = kl;
      best_h = h;
    }
  }
  CHECK(best_h == Approx(true_h).margin(1e-9));
}

TEST_CASE("HeightModel cross-entropy handles empty and mismatched histograms", "[height_model]") {
  const HeightModel<double> m;
  CHECK(m.cross_entropy({}, {}, 0.0) == 0.0);
  CHECK(m.cross_entropy({1.0, 2.0}, {0.0, 0.0}, 0.0) == 0.0);
  CHECK(m.kl_divergence({}, {}, 0.0) == 0.0);
  CHECK_THROWS_AS(m.cross_entropy({1.0}, {}, 0.0), std::invalid_argument);
}

TEMPLATE_TEST_CASE("HeightModel decay keeps the shape and scales the weight",
                   "[height_model]",
                   float,
                   double) {
  HeightModel<TestType> m = skewed_model<TestType>(9);
  const std::vector<double> before = m.log_table();
  const double total = m.total_weight();
  const double samples = m.sample_weight();
  m.decay(0.25);
  CHECK(m.total_weight() == Approx(0.25 * total));
  CHECK(m.sample_weight() == Approx(0.25 * samples));
  const std::vector<double>& after = m.log_table();
  for (std::size_t b = 0; b < before.size(); ++b) CHECK(after[b] == Approx(before[b]).margin(1e-6));
  m.decay(1.0);
  CHECK(m.total_weight() == Approx(0.25 * total));
  CHECK_THROWS_AS(m.decay(0.0), std::invalid_argument);
  CHECK_THROWS_AS(m.decay(1.5), std::invalid_argument);
  CHECK_THROWS_AS(m.decay(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);

  // After decay new samples outweigh old ones: a spike added now dominates its bin's share.
  const double p_before = m.probability(100);
  m.add(0.505, 0.25 * samples);
  CHECK(m.probability(100) > p_before + 0.3);
}

TEMPLATE_TEST_CASE("HeightModel restored from its state equals the original",
                   "[height_model]",
                   float,
                   double) {
  HeightModelParams p;
  p.bin_size = 0.02;
  p.min_offset = -0.3;
  p.max_offset = 0.9;
  p.prior_strength = 50.0;
  HeightModel<TestType> m(p);
  m.add(0.05, 3.0);
  m.decay(0.9);
  const HeightModel<TestType> back(m.params(), m.counts(), m.sample_weight());
  CHECK(back.params().prior_strength == 50.0);
  CHECK(back.sample_weight() == m.sample_weight());
  REQUIRE(back.num_bins() == m.num_bins());
  for (std::size_t b = 0; b < m.num_bins(); ++b) {
    CHECK(back.counts()[b] == m.counts()[b]);
    CHECK(back.log_table()[b] == m.log_table()[b]);
  }
}

TEST_CASE("HeightModel state constructor rejects an inconsistent state", "[height_model]") {
  const HeightModelParams p = no_prior_params();  // 150 bins
  const std::vector<double> ok(150, 1.0);
  CHECK_NOTHROW(HeightModel<double>(p, ok, 3.0));
  CHECK_THROWS_WITH(HeightModel<double>(p, std::vector<double>(149, 1.0), 0.0),
                    Catch::Contains("149 counts for a range of 150 bins"));
  std::vector<double> negative = ok;
  negative[7] = -1.0;
  CHECK_THROWS_AS(HeightModel<double>(p, negative, 0.0), std::invalid_argument);
  std::vector<double> nan = ok;
  nan[0] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(HeightModel<double>(p, nan, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(HeightModel<double>(p, ok, -1.0), std::invalid_argument);
  HeightModelParams bad = p;
  bad.bin_size = 0.0;
  CHECK_THROWS_AS(HeightModel<double>(bad, ok, 0.0), std::invalid_argument);
}

TEMPLATE_TEST_CASE("HeightModel cap_sample_weight scales a heavy model down, shape kept",
                   "[height_model][warm_start]",
                   float,
                   double) {
  HeightModel<TestType> m = skewed_model<TestType>(9);
  const std::vector<double> before = m.log_table();
  const double total = m.total_weight();
  const double samples = m.sample_weight();
  REQUIRE(samples > 100.0);

  m.cap_sample_weight(2.0 * samples);  // lighter than the cap: unchanged
  CHECK(m.sample_weight() == samples);
  CHECK(m.total_weight() == total);

  const double cap = 0.1 * samples;
  m.cap_sample_weight(cap);
  CHECK(m.sample_weight() == Approx(cap));
  CHECK(m.total_weight() == Approx(0.1 * total));  // the prior's share scaled alike
  const std::vector<double>& after = m.log_table();
  for (std::size_t b = 0; b < before.size(); ++b) CHECK(after[b] == Approx(before[b]).margin(1e-6));

  // Capped, new samples count for as much as the cap says: a spike of the cap's weight now takes
  // about half of the mass.
  m.add(0.505, cap);
  CHECK(m.probability(100) > 0.4);

  m.cap_sample_weight(std::numeric_limits<double>::infinity());  // never scales
  CHECK(m.sample_weight() == Approx(2.0 * cap));
  CHECK_THROWS_AS(m.cap_sample_weight(0.0), std::invalid_argument);
  CHECK_THROWS_AS(m.cap_sample_weight(-1.0), std::invalid_argument);
  CHECK_THROWS_AS(m.cap_sample_weight(std::numeric_limits<double>::quiet_NaN()),
                  std::invalid_argument);
}

TEMPLATE_TEST_CASE(
    "HeightModel keeps its log table current: every writer rebuilds it, queries only "
    "read",
    "[height_model]",
    float,
    double) {
  HeightModel<TestType> m(no_prior_params());
  const std::vector<double>& table = m.log_table();  // a reference held across the writes
  const auto matches_counts = [&]() {
    // The table of a model restored from the same counts (built from scratch).
    const HeightModel<TestType> fresh(m.params(), m.counts(), m.sample_weight());
    return table == fresh.log_table() && m.log_floor() == fresh.log_floor() &&
           m.total_weight() == fresh.total_weight();
  };
  const std::vector<double> empty = table;
  REQUIRE(m.add(0.3, 100.0));
  CHECK(table != empty);  // the write itself updated the table the reference sees
  CHECK(matches_counts());
  const std::vector<double> one = table;
  CHECK(m.add_samples({0.05, -0.1, 7.0}, {2.0, 1.0, 1.0}) == 2);  // 7.0 is out of range
  CHECK(table != one);
  CHECK(matches_counts());
  m.decay(0.5);
  CHECK(matches_counts());
  m.cap_sample_weight(1.0);
  CHECK(matches_counts());
  // Queries are const and do not throw: nothing is left to rebuild.
  static_assert(noexcept(m.log_table())&& noexcept(m.log_floor())&& noexcept(m.log_density(0.0)));
}

TEMPLATE_TEST_CASE("HeightModel add_samples equals add one by one, bit for bit",
                   "[height_model]",
                   float,
                   double) {
  std::mt19937 rng(11);
  std::normal_distribution<double> dz(0.05, 0.2);
  std::uniform_real_distribution<double> weight(0.0, 2.0);
  std::vector<double> z;
  std::vector<double> w;
  for (int i = 0; i < 3000; ++i) {
    z.push_back(dz(rng));
    w.push_back(weight(rng));
  }
  z.push_back(std::numeric_limits<double>::quiet_NaN());
  w.push_back(1.0);
  HeightModel<TestType> one_by_one;
  std::size_t used = 0;
  for (std::size_t i = 0; i < z.size(); ++i) used += one_by_one.add(z[i], w[i]) ? 1 : 0;
  HeightModel<TestType> batch;
  CHECK(batch.add_samples(z, w) == used);
  CHECK(batch.counts() == one_by_one.counts());
  CHECK(batch.sample_weight() == one_by_one.sample_weight());
  CHECK(batch.log_table() == one_by_one.log_table());
  CHECK(batch.add_samples({}, {}) == 0);
  CHECK_THROWS_AS(batch.add_samples({0.1}, {}), std::invalid_argument);
}

TEST_CASE("The Model traits accept HeightModel and say why another type is rejected",
          "[height_model]") {
  using undergrowth::traits::is_ground_model_v;
  using undergrowth::traits::is_learnable_model_v;
  static_assert(is_ground_model_v<HeightModel<double>> && is_ground_model_v<HeightModel<float>>);
  static_assert(is_learnable_model_v<HeightModel<double>> &&
                is_learnable_model_v<HeightModel<float>>);
  struct OnlyAdd {  // the builder's old one-sample interface is not enough
    bool add(double, double) { return true; }
    void decay(double) {}
  };
  static_assert(!is_learnable_model_v<OnlyAdd> && !is_ground_model_v<OnlyAdd>);
  static_assert(!is_learnable_model_v<int> && !is_ground_model_v<int>);
  SUCCEED("checked at compile time");
}
