// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "support/reference_sampler.hpp"
#include "support/synthetic_terrain.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/traits/eigen.hpp"

// Compile every member of the templates we ship.
template class undergrowth::GroundGrid<undergrowth::HeightModel<double>>;
template class undergrowth::GroundGrid<undergrowth::HeightModel<float>>;

using undergrowth::CellState;
using undergrowth::DataWeighting;
using undergrowth::GroundGrid;
using undergrowth::GroundGridParams;
using undergrowth::HeightModel;
using undergrowth::HeightModelParams;
using undergrowth::Position2;
using Points = std::vector<Eigen::Vector3d>;

namespace {

double uniform(std::mt19937_64& rng, double a, double b) {
  return a + (b - a) * undergrowth::testing::SyntheticTerrain::uniform(rng);
}
double normal(std::mt19937_64& rng) {
  return undergrowth::testing::SyntheticTerrain::normal(rng);
}

/// A model with a random shape: a mixture of a ground peak and a canopy tail.
HeightModel<> random_model(std::mt19937_64& rng, HeightModelParams mp = {}) {
  mp.prior_strength = 0.0;
  HeightModel<> m(mp);
  const double noise = uniform(rng, 0.005, 0.05);
  const double canopy = uniform(rng, 0.02, 0.3);
  const double share = uniform(rng, 0.1, 0.9);
  for (int i = 0; i < 20000; ++i) {
    const double dz = uniform(rng, 0.0, 1.0) < share
                          ? noise * normal(rng)
                          : -canopy * std::log(1.0 - uniform(rng, 0.0, 1.0));
    m.add(dz);
  }
  return m;
}

/// `n` points in cell (col, row) of a grid at resolution `res` anchored at the origin, at
/// ground + offsets drawn from `draw`.
template <typename Draw>
void add_cell_points(Points& pts, int col, int row, double res, double ground, int n, Draw draw) {
  for (int i = 0; i < n; ++i) {
    const double x = (col + 0.1 + 0.8 * (i % 7) / 7.0) * res;
    const double y = (row + 0.1 + 0.8 * (i % 5) / 5.0) * res;
    pts.emplace_back(x, y, ground + draw());
  }
}

bool same_bits(const undergrowth::Grid<float>& a, const undergrowth::Grid<float>& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

/// Local (col, row) of the window -> storage slot.
std::size_t slot(const GroundGrid<>& g, int col, int row) {
  return g.window().slot_of_local({col, row});
}

GroundGridParams small_params(int cols, int rows) {
  GroundGridParams p;
  p.cols = cols;
  p.rows = rows;
  p.sweeps_per_update = 1;
  return p;
}

/// Runs `updates` resample() calls.
void run(GroundGrid<>& g, const HeightModel<>& m, int updates) {
  for (int i = 0; i < updates; ++i) g.resample(m);
}

}  // namespace

TEST_CASE("GroundGridParams validation names the field", "[ground_grid]") {
  GroundGridParams p;
  CHECK_NOTHROW(p.validate());
  p.sigma_g = 0.0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("sigma_g"));
  p = {};
  p.threads = 0;
  CHECK_THROWS_AS(GroundGrid<>(p), std::invalid_argument);
  p = {};
  p.cols = 0;
  CHECK_THROWS_AS(GroundGrid<>(p), std::invalid_argument);
  p = {};
  p.sample_period = 0;
  CHECK_THROWS_AS(p.validate(), std::invalid_argument);
}

TEST_CASE("A model with another bin size is rejected", "[ground_grid]") {
  GroundGrid<> g(small_params(3, 3));
  HeightModelParams mp;
  mp.bin_size = 0.02;
  const HeightModel<> m(mp);
  CHECK_THROWS_AS(g.initialise_new_cells(m), std::invalid_argument);
  CHECK_THROWS_AS(g.resample(m), std::invalid_argument);
}

TEST_CASE("Points are binned per cell on the absolute height lattice", "[ground_grid]") {
  GroundGridParams p = small_params(4, 3);
  GroundGrid<> g(p);
  const Points pts = {{0.05, 0.05, 0.123},
                      {0.06, 0.04, 0.1299},
                      {0.05, 0.05, -0.001},
                      {0.35, 0.25, 1.0},
                      {0.45, 0.05, 0.0},
                      {-0.01, 0.05, 0.0},
                      {0.05, 0.05, std::numeric_limits<double>::quiet_NaN()}};
  CHECK(g.add_frame(pts) == 4);  // one beyond x, one beyond -x, one NaN
  const std::vector<undergrowth::ObservationBin> h = g.histogram(slot(g, 0, 0));
  REQUIRE(h.size() == 2);
  CHECK(h[0].bin == -1);
  CHECK(h[0].weight == 1.0);
  CHECK(h[1].bin == 12);
  CHECK(h[1].weight == 2.0);
  const undergrowth::Grid<float> count = g.observation_count();
  CHECK(count(0, 0) == 3.0F);
  CHECK(count(2, 3) == 1.0F);
  CHECK(count(1, 1) == 0.0F);
  CHECK(g.cell_state(slot(g, 0, 0)) == CellState::kPending);
}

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

TEST_CASE("The fast sampler and the reference give statistically indistinguishable maps",
          "[ground_grid][oracle][mcmc]") {
  // K independent chains of each sampler from the same initial state (the fast grid's brute-force
  // initialisation) on the same observations; per cell, the mean over a chain's samples. The
  // fast path (sparse histograms, shift tables, early rejection, counter-based streams) and
  // the reference (dense histograms, full -KL, plain Metropolis, std::mt19937_64) target the same
  // posterior, so their chain means differ only by Monte Carlo error: the Welch statistics z of
  // the cells have E[z^2] ~ 1.3 for 10 chains each. A sampler off by a few mm fails (control).
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(11);
  const HeightModel<> model = terrain.model(50000, rng);
  GroundGridParams p = small_params(12, 10);
  p.average_window = 1 << 20;  // plain running mean of every sample
  p.bridge_radius = 2;
  Points pts;
  for (int f = 0; f < 3; ++f) {
    GroundGrid<> shape(p);
    const Points frame = terrain.frame(shape.geometry(), 500, rng);
    pts.insert(pts.end(), frame.begin(), frame.end());
  }
  constexpr int kChains = 10;
  constexpr int kSweeps = 300;
  const std::size_t cells = static_cast<std::size_t>(p.cols * p.rows);
  const auto fast_means = [&](const GroundGridParams& q, std::vector<double>& start) {
    std::vector<std::vector<double>> means;
    for (int k = 0; k < kChains; ++k) {
      GroundGridParams pk = q;
      pk.seed = 100 + static_cast<std::uint64_t>(k);
      pk.sweeps_per_update = kSweeps;
      GroundGrid<> grid(pk);
      grid.add_frame(pts);
      grid.initialise_new_cells(model);
      if (k == 0) {
        start.resize(cells);
        for (int r = 0; r < p.rows; ++r) {
          for (int c = 0; c < p.cols; ++c) start[r * p.cols + c] = grid.sample(slot(grid, c, r));
        }
      }
      grid.resample(model);
      const undergrowth::Grid<float> h = grid.height();
      means.emplace_back(h.data.begin(), h.data.end());
    }
    return means;
  };
  const auto reference_means = [&](const GroundGridParams& q, const std::vector<double>& start) {
    std::vector<std::vector<double>> means;
    for (int k = 0; k < kChains; ++k) {
      GroundGrid<> shape(q);
      undergrowth::testing::ReferenceSampler<HeightModel<>> ref(q, shape.geometry());
      ref.add(pts);
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) ref.cell(r, c).h = start[r * p.cols + c];
      }
      std::mt19937_64 chain_rng(500 + static_cast<std::uint64_t>(k));
      std::vector<double> sum(cells, 0.0);
      for (int i = 0; i < kSweeps; ++i) {
        ref.sweep(model, chain_rng);
        const undergrowth::Grid<float> h = ref.heights();
        for (std::size_t j = 0; j < cells; ++j) sum[j] += static_cast<double>(h.data[j]);
      }
      for (double& v : sum) v /= kSweeps;
      means.push_back(sum);
    }
    return means;
  };
  // Mean of the cells' Welch z^2 and the RMS difference of the chain-averaged maps [m].
  const auto compare = [&](const std::vector<std::vector<double>>& a,
                           const std::vector<std::vector<double>>& b) {
    double z2 = 0.0;
    int n = 0;
    for (std::size_t j = 0; j < cells; ++j) {
      if (std::isnan(a[0][j]) || std::isnan(b[0][j])) continue;
      const auto moments = [&](const std::vector<std::vector<double>>& m) {
        double mean = 0.0;
        for (const auto& chain : m) mean += chain[j];
        mean /= kChains;
        double var = 0.0;
        for (const auto& chain : m) var += (chain[j] - mean) * (chain[j] - mean);
        return std::pair<double, double>(mean, var / (kChains - 1) / kChains);
      };
      const auto [ma, va] = moments(a);
      const auto [mb, vb] = moments(b);
      z2 += (ma - mb) * (ma - mb) / (va + vb + 1e-12);
      ++n;
    }
    return std::pair<double, int>(z2 / n, n);
  };
  std::vector<double> start;
  const auto fast = fast_means(p, start);
  const auto reference = reference_means(p, start);
  const auto [z2, n] = compare(fast, reference);
  INFO("cells compared " << n << ", mean z^2 " << z2);
  CHECK(n > 100);
  CHECK(z2 < 2.0);
  // Control: the reference with a smoothing std 20 % wider is told apart.
  GroundGridParams wider = p;
  wider.sigma_g = 1.2 * p.sigma_g;
  const auto [z2_wrong, n_wrong] = compare(fast, reference_means(wider, start));
  INFO("control: mean z^2 " << z2_wrong << " over " << n_wrong << " cells");
  CHECK(z2_wrong > 4.0);
}

TEST_CASE("MH samples of an isolated cell follow its exact conditional", "[ground_grid][mcmc]") {
  // Goodness of fit: Kolmogorov-Smirnov distance between 4000 thinned samples (every 10th sweep)
  // and the numerically normalised conditional. For independent samples the 0.1 % critical value
  // is 1.95 / sqrt(4000) = 0.031; thinning leaves some autocorrelation, so the bound is 0.04.
  std::mt19937_64 rng(3);
  struct Case {
    DataWeighting weighting;
    double lambda;
    double proposal;
    int points;
  };
  const Case cases[] = {{DataWeighting::kNormalised, 2.0, 0.05, 20},
                        {DataWeighting::kNormalised, 20.0, 0.05, 3},
                        {DataWeighting::kCountWeighted, 2.0, 0.02, 15},
                        {DataWeighting::kTempered, 0.0, 0.03, 40}};
  for (const Case& k : cases) {
    const HeightModel<> model = random_model(rng);
    GroundGridParams p = small_params(1, 1);
    p.weighting = k.weighting;
    p.lambda_g = k.lambda;
    p.proposal_sigma = k.proposal;
    p.seed = 99;
    GroundGrid<> grid(p);
    Points pts;
    add_cell_points(pts, 0, 0, p.resolution, 0.4, k.points,
                    [&] { return 0.03 * normal(rng) + 0.1 * uniform(rng, 0.0, 1.0); });
    grid.add_frame(pts);
    grid.initialise_new_cells(model);
    const std::size_t s = 0;
    run(grid, model, 200);  // burn-in
    std::vector<double> samples;
    for (int i = 0; i < 4000; ++i) {
      run(grid, model, 10);
      samples.push_back(grid.sample(s));
    }
    std::sort(samples.begin(), samples.end());
    // Exact CDF by the trapezoid rule on a fine grid.
    const undergrowth::HeightBounds b = grid.bounds(s);
    const int n = 20000;
    std::vector<double> hs(n + 1);
    std::vector<double> logp(n + 1);
    double top = -std::numeric_limits<double>::infinity();
    for (int i = 0; i <= n; ++i) {
      hs[i] = b.lo + (b.hi - b.lo) * i / n;
      logp[i] = grid.conditional_log_prob(s, std::min(hs[i], b.hi), model);
      top = std::max(top, logp[i]);
    }
    std::vector<double> cdf(n + 1, 0.0);
    for (int i = 1; i <= n; ++i) {
      cdf[i] = cdf[i - 1] +
               0.5 * (std::exp(logp[i - 1] - top) + std::exp(logp[i] - top)) * (hs[i] - hs[i - 1]);
    }
    for (double& v : cdf) v /= cdf.back();
    double d = 0.0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const double u = (samples[i] - b.lo) / (b.hi - b.lo) * n;
      const int j = std::clamp(static_cast<int>(u), 0, n - 1);
      const double f = cdf[j] + (cdf[j + 1] - cdf[j]) * (u - j);
      const double emp_hi = static_cast<double>(i + 1) / static_cast<double>(samples.size());
      const double emp_lo = static_cast<double>(i) / static_cast<double>(samples.size());
      d = std::max({d, std::abs(emp_hi - f), std::abs(f - emp_lo)});
    }
    INFO("weighting " << static_cast<int>(k.weighting) << " lambda " << k.lambda);
    CHECK(d < 0.04);
  }
}

TEST_CASE("Brute-force initialisation returns the lattice-grid maximum of the conditional",
          "[ground_grid]") {
  std::mt19937_64 rng(8);
  const HeightModel<> model = random_model(rng);
  for (const int subdivisions : {1, 3}) {
    GroundGridParams p = small_params(9, 9);
    p.init_subdivisions = subdivisions;
    p.bridge_radius = 0;
    GroundGrid<> grid(p);
    // First frame: isolated cells (no neighbours: data + prior only).
    Points pts;
    for (int r = 0; r < 9; r += 3) {
      for (int c = 0; c < 9; c += 3) {
        add_cell_points(pts, c, r, p.resolution, 0.1 * c, 12,
                        [&] { return uniform(rng, -0.1, 0.5); });
      }
    }
    grid.add_frame(pts);
    CHECK(grid.initialise_new_cells(model) == 9);
    const double step = p.bin_size / subdivisions;
    const auto check_cell = [&](int c, int r) {
      const std::size_t s = slot(grid, c, r);
      REQUIRE(grid.cell_state(s) == CellState::kObserved);
      const undergrowth::HeightBounds b = grid.bounds(s);
      // Candidates h = g * bin / subdivisions - min_offset inside the bounds.
      double best = -std::numeric_limits<double>::infinity();
      double best_h = std::numeric_limits<double>::quiet_NaN();
      for (double g = std::ceil((b.lo + model.min_offset()) / step);
           g <= std::floor((b.hi + model.min_offset()) / step); g += 1.0) {
        const double h = g * step - model.min_offset();
        const double v = grid.conditional_log_prob(s, h, model);
        if (v > best) {
          best = v;
          best_h = h;
        }
      }
      CHECK(grid.sample(s) == Approx(best_h).margin(1e-12));
    };
    for (int r = 0; r < 9; r += 3) {
      for (int c = 0; c < 9; c += 3) check_cell(c, r);
    }
    // Second frame: cells next to initialised ones (smoothing over their fixed states).
    Points more;
    add_cell_points(more, 1, 0, p.resolution, 0.2, 7, [&] { return uniform(rng, 0.0, 0.3); });
    add_cell_points(more, 4, 4, p.resolution, 0.5, 5, [&] { return uniform(rng, 0.0, 0.3); });
    grid.add_frame(more);
    CHECK(grid.initialise_new_cells(model) == 2);
    check_cell(1, 0);
    check_cell(4, 4);
  }
}

/// A model of visible ground with stereo noise only: N(0, sigma).
HeightModel<> ground_model(double sigma, std::uint64_t seed) {
  HeightModelParams mp;
  mp.prior_strength = 0.0;
  HeightModel<> model(mp);
  std::mt19937_64 rng(seed);
  for (int i = 0; i < 50000; ++i) model.add(sigma * normal(rng));
  return model;
}

TEST_CASE("Smoothing pulls an outlier cell towards its neighbours", "[ground_grid]") {
  const HeightModel<> model = ground_model(0.01, 21);
  const auto centre_estimate = [&](double sigma_g) {
    GroundGridParams p = small_params(7, 7);
    p.sigma_g = sigma_g;
    p.lambda_g = 0.0;
    GroundGrid<> grid(p);
    Points pts;
    std::mt19937_64 data_rng(4);
    for (int r = 0; r < 7; ++r) {
      for (int c = 0; c < 7; ++c) {
        const double ground = (r == 3 && c == 3) ? 0.15 : 0.0;
        add_cell_points(pts, c, r, p.resolution, ground, 10,
                        [&] { return 0.01 * normal(data_rng); });
      }
    }
    grid.add_frame(pts);
    grid.initialise_new_cells(model);
    run(grid, model, 400);
    return static_cast<double>(grid.height()(3, 3));
  };
  const double loose = centre_estimate(1.0);
  const double tight = centre_estimate(0.005);
  CHECK(loose > 0.1);           // its own data: ~0.15
  CHECK(tight < loose - 0.05);  // pulled towards the neighbours at 0
  CHECK(tight < 0.08);
}

TEST_CASE("The prior lowers a cell whose data is symmetric", "[ground_grid]") {
  const HeightModel<> model = ground_model(0.03, 2);  // symmetric
  const auto estimate = [&](double lambda) {
    GroundGridParams p = small_params(1, 1);
    p.lambda_g = lambda;
    p.sample_period = 1;
    p.average_window = 100000;
    p.proposal_sigma = 0.05;
    GroundGrid<> grid(p);
    Points pts;
    for (const double dz : {-0.04, -0.02, 0.0, 0.0, 0.02, 0.04})
      pts.emplace_back(0.05, 0.05, 0.3 + dz);
    grid.add_frame(pts);
    grid.initialise_new_cells(model);
    run(grid, model, 20000);
    return static_cast<double>(grid.height()(0, 0));
  };
  const double flat = estimate(0.0);
  const double low = estimate(40.0);
  CHECK(flat == Approx(0.305).margin(0.01));  // bin centres: the data's centre is 0.305
  CHECK(low < flat - 0.01);
}

TEST_CASE("A fully obscured patch is bridged from the surrounding ground; no data is NaN",
          "[ground_grid]") {
  std::mt19937_64 rng(6);
  const HeightModel<> model = ground_model(0.01, 6);
  GroundGridParams p = small_params(30, 5);
  p.bridge_radius = 5;
  p.sigma_g = 0.02;
  GroundGrid<> grid(p);
  Points pts;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 30; ++c) {
      if ((c >= 5 && c < 15) || c >= 20) continue;  // obscured patch 5..14; nothing beyond 19
      add_cell_points(pts, c, r, p.resolution, 0.2, 10, [&] { return 0.01 * normal(rng); });
    }
  }
  grid.add_frame(pts);
  grid.initialise_new_cells(model);
  run(grid, model, 300);
  const undergrowth::Grid<float> h = grid.height();
  const undergrowth::Grid<float> sd = grid.height_std();
  for (int r = 0; r < 5; ++r) {
    for (int c = 5; c < 15; ++c) {
      const std::size_t s = slot(grid, c, r);
      CHECK(grid.cell_state(s) == CellState::kBridged);
      CHECK(h(r, c) == Approx(0.2).margin(0.05));  // bridged (the prior sags it a little) ...
      CHECK(grid.bounds(s).lo < 0.2 - 0.25);       // ... not dropped to its bound
      CHECK(std::isfinite(sd(r, c)));
    }
    for (int c = 20; c < 25; ++c) CHECK(grid.cell_state(slot(grid, c, r)) == CellState::kBridged);
    for (int c = 25; c < 30; ++c) {
      CHECK(grid.cell_state(slot(grid, c, r)) == CellState::kUnknown);
      CHECK(std::isnan(h(r, c)));
      CHECK(std::isnan(sd(r, c)));
    }
  }
}

TEST_CASE("Bounds and states equal brute force while scrolling, adding and expiring data",
          "[ground_grid][oracle]") {
  // The grid recomputes bounds and states only around the cells whose data changed (and the
  // window's entering and leaving edges). After every update, every cell is checked against a
  // brute-force scan of the histograms around it: own data <=> observed with bounds from the
  // bound_radius neighbourhood; otherwise data within bridge_radius => bridged (those bounds) or
  // frozen; none => unknown or frozen.
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(23);
  const HeightModel<> model = terrain.model(20000, rng);
  for (const int threads : {1, 2}) {
    GroundGridParams p = small_params(40, 31);
    p.horizon_frames = 3;
    p.bridge_radius = 3;
    p.bound_radius = 1;
    p.threads = threads;
    GroundGrid<> grid(p, Position2(0.13, -0.21));
    Position2 centre(2.0, 1.5);
    int checked_cells = 0;
    for (int u = 0; u < 40; ++u) {
      // Small steps in any direction, now and then a jump of more than the window.
      const double jump = uniform(rng, 0.0, 1.0) < 0.05 ? 6.0 : 0.35;
      centre += Position2(uniform(rng, -jump, jump), uniform(rng, -jump, jump));
      grid.center_on(centre);
      // Points over a random sub-rectangle of the window (some frames empty).
      const undergrowth::GridGeometry g = grid.geometry();
      const double x0 = g.origin.x() + uniform(rng, 0.0, 0.8) * g.cols * g.resolution;
      const double y0 = g.origin.y() + uniform(rng, 0.0, 0.8) * g.rows * g.resolution;
      const double wx = uniform(rng, 0.2, 1.5);
      const double wy = uniform(rng, 0.2, 1.5);
      Points pts;
      const int n = uniform(rng, 0.0, 1.0) < 0.1 ? 0 : 300;
      for (int i = 0; i < n; ++i) {
        const double x = x0 + wx * uniform(rng, 0.0, 1.0);
        const double y = y0 + wy * uniform(rng, 0.0, 1.0);
        pts.emplace_back(x, y, terrain.ground(x, y) + terrain.draw_offset(rng));
      }
      grid.add_frame(pts);
      grid.resample(model);
      const auto range_of = [&](int c, int r, int radius, std::int64_t& lo, std::int64_t& hi) {
        lo = std::numeric_limits<std::int64_t>::max();
        hi = std::numeric_limits<std::int64_t>::min();
        for (int rr = std::max(r - radius, 0); rr <= std::min(r + radius, p.rows - 1); ++rr) {
          for (int cc = std::max(c - radius, 0); cc <= std::min(c + radius, p.cols - 1); ++cc) {
            for (const undergrowth::ObservationBin& b : grid.histogram(slot(grid, cc, rr))) {
              lo = std::min(lo, b.bin);
              hi = std::max(hi, b.bin);
            }
          }
        }
        return lo <= hi;
      };
      for (int r = 0; r < p.rows; ++r) {
        for (int c = 0; c < p.cols; ++c) {
          const std::size_t sl = slot(grid, c, r);
          const CellState st = grid.cell_state(sl);
          std::int64_t lo = 0;
          std::int64_t hi = 0;
          INFO("update " << u << " threads " << threads << " cell " << c << "," << r);
          if (!grid.histogram(sl).empty()) {
            REQUIRE(st == CellState::kObserved);
            REQUIRE(range_of(c, r, p.bound_radius, lo, hi));
          } else if (range_of(c, r, p.bridge_radius, lo, hi)) {
            REQUIRE((st == CellState::kBridged || st == CellState::kFrozen));
            if (st == CellState::kFrozen) continue;
          } else {
            REQUIRE((st == CellState::kUnknown || st == CellState::kFrozen));
            continue;
          }
          const undergrowth::HeightBounds b = grid.bounds(sl);
          REQUIRE(b.lo ==
                  Approx(static_cast<double>(lo) * p.bin_size - p.bound_below).margin(1e-12));
          REQUIRE(b.hi ==
                  Approx(static_cast<double>(hi + 1) * p.bin_size + p.bound_above).margin(1e-12));
          ++checked_cells;
        }
      }
    }
    CHECK(checked_cells > 5000);
  }
}

TEST_CASE("Maps are bit-identical for the same seed and any thread count", "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 model_rng(1);
  const HeightModel<> model = terrain.model(20000, model_rng);
  const auto make = [&](int threads, std::uint64_t seed) {
    GroundGridParams p = small_params(23, 17);
    p.threads = threads;
    p.seed = seed;
    p.sweeps_per_update = 3;
    p.horizon_frames = 2;
    GroundGrid<> grid(p, Position2(-0.37, 0.81));
    std::mt19937_64 rng(42);
    for (int f = 0; f < 4; ++f) {
      grid.center_on(Position2(0.8 + 0.15 * f, 1.6 - 0.1 * f));
      grid.add_frame(terrain.frame(grid.geometry(), 1500, rng));
      grid.initialise_new_cells(model);
      grid.resample(model);
    }
    return grid;
  };
  const GroundGrid<> a = make(1, 7);
  const GroundGrid<> b = make(1, 7);
  const GroundGrid<> c = make(2, 7);
  const GroundGrid<> d = make(3, 7);
  const GroundGrid<> e = make(1, 8);
  CHECK(same_bits(a.height(), b.height()));
  CHECK(same_bits(a.height_std(), b.height_std()));
  CHECK(same_bits(a.height(), c.height()));
  CHECK(same_bits(a.height_std(), c.height_std()));
  CHECK(same_bits(a.height(), d.height()));
  CHECK_FALSE(same_bits(a.height(), e.height()));
}

TEST_CASE("Scrolling keeps each world cell's state and resets entered cells", "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(9);
  const HeightModel<> model = terrain.model(20000, rng);
  GroundGridParams p = small_params(12, 10);
  p.sweeps_per_update = 5;
  GroundGrid<> grid(p);
  grid.center_on(Position2(1.0, 1.0));
  grid.add_frame(terrain.frame(grid.geometry(), 3000, rng));
  grid.initialise_new_cells(model);
  grid.resample(model);
  const undergrowth::GridGeometry g0 = grid.geometry();
  const undergrowth::Grid<float> h0 = grid.height();
  const undergrowth::Grid<float> s0 = grid.height_std();
  grid.center_on(Position2(1.33, 0.85));  // +3 columns, -2 rows
  const undergrowth::GridGeometry g1 = grid.geometry();
  CHECK(g1.origin.x() == Approx(g0.origin.x() + 0.3));
  CHECK(g1.origin.y() == Approx(g0.origin.y() - 0.2));
  const undergrowth::Grid<float> h1 = grid.height();
  const undergrowth::Grid<float> s1 = grid.height_std();
  int kept = 0;
  for (int r = 0; r < g1.rows; ++r) {
    for (int c = 0; c < g1.cols; ++c) {
      const std::optional<undergrowth::CellIndex> old = g0.cell_of(g1.cell_center({c, r}));
      if (old) {
        CHECK(std::memcmp(&h1(r, c), &h0.at(*old), sizeof(float)) == 0);
        CHECK(std::memcmp(&s1(r, c), &s0.at(*old), sizeof(float)) == 0);
        ++kept;
      } else {
        CHECK(std::isnan(h1(r, c)));
        CHECK(grid.observation_count()(r, c) == 0.0F);
      }
    }
  }
  CHECK(kept == (12 - 3) * (10 - 2));
  // Sampling goes on after the scroll.
  grid.add_frame(terrain.frame(grid.geometry(), 3000, rng));
  CHECK(grid.initialise_new_cells(model) == static_cast<std::size_t>(12 * 10 - kept));
  CHECK(grid.resample(model) == 5);
}

TEST_CASE("Observations expire after horizon_frames; cells without data freeze", "[ground_grid]") {
  std::mt19937_64 rng(12);
  const HeightModel<> model = random_model(rng);
  GroundGridParams p = small_params(6, 1);
  p.horizon_frames = 2;
  p.bridge_radius = 1;
  GroundGrid<> grid(p);
  const auto frame = [&](int col, int n) {
    Points pts;
    add_cell_points(pts, col, 0, p.resolution, 0.3, n, [&] { return uniform(rng, 0.0, 0.2); });
    return pts;
  };
  grid.add_frame(frame(0, 5));
  grid.resample(model);
  grid.add_frame(frame(3, 4));
  grid.resample(model);
  CHECK(grid.observation_count()(0, 0) == 5.0F);
  const std::size_t s0 = slot(grid, 0, 0);
  CHECK(grid.cell_state(s0) == CellState::kObserved);
  CHECK(grid.cell_state(slot(grid, 1, 0)) == CellState::kBridged);
  grid.add_frame(frame(3, 6));  // frame 1 expires: cell 0 has no data left
  CHECK(grid.observation_count()(0, 0) == 0.0F);
  CHECK(grid.observation_count()(0, 3) == 10.0F);
  CHECK(grid.cell_state(s0) == CellState::kFrozen);
  CHECK(grid.cell_state(slot(grid, 1, 0)) == CellState::kFrozen);  // its support expired too
  const float before = grid.height()(0, 0);
  CHECK(std::isfinite(before));
  run(grid, model, 5);
  CHECK(grid.height()(0, 0) == before);  // frozen: kept, not resampled
  grid.add_frame(frame(0, 3));           // data again: sampled again, no re-initialisation
  CHECK(grid.cell_state(s0) == CellState::kObserved);
  CHECK(grid.initialise_new_cells(model) == 0);
}

TEST_CASE("With horizon_frames = 1 a cell holds exactly the latest frame", "[ground_grid]") {
  GroundGridParams p = small_params(3, 3);
  p.horizon_frames = 1;
  for (const int threads : {1, 2}) {
    p.threads = threads;
    GroundGrid<> grid(p);
    grid.add_frame(Points{{0.05, 0.05, 0.11}, {0.05, 0.05, 0.12}, {0.15, 0.15, 0.3}});
    CHECK(grid.observation_count()(0, 0) == 2.0F);
    grid.add_frame(Points{{0.05, 0.05, 0.5}});
    CHECK(grid.observation_count()(0, 0) == 1.0F);
    CHECK(grid.observation_count()(1, 1) == 0.0F);
    const std::vector<undergrowth::ObservationBin> h = grid.histogram(slot(grid, 0, 0));
    REQUIRE(h.size() == 1);
    CHECK(h[0].bin == 50);
  }
}

TEST_CASE("The anytime mode sweeps at least once and keeps sweeping within its budget",
          "[ground_grid]") {
  std::mt19937_64 rng(13);
  const HeightModel<> model = random_model(rng);
  GroundGridParams p = small_params(5, 5);
  p.budget_ms = 5.0;
  GroundGrid<> grid(p);
  Points pts;
  for (int c = 0; c < 5; ++c) add_cell_points(pts, c, 2, p.resolution, 0.1, 4, [] { return 0.0; });
  grid.add_frame(pts);
  const std::size_t sweeps = grid.resample(model);
  CHECK(sweeps >= 1);
  CHECK(grid.sweeps() == sweeps);
}

TEST_CASE("On a synthetic field the estimate beats the per-cell median", "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(17);
  const HeightModel<> model = terrain.model(100000, rng);
  for (const DataWeighting weighting :
       {DataWeighting::kNormalised, DataWeighting::kCountWeighted}) {
    GroundGridParams p = small_params(30, 30);
    p.weighting = weighting;
    p.sweeps_per_update = 20;
    GroundGrid<> grid(p);
    undergrowth::BaselineAccumulator baseline(grid.geometry());
    for (int f = 0; f < 8; ++f) {
      const Points pts = terrain.frame(grid.geometry(), 3 * 900, rng);
      grid.add_frame(pts);
      baseline.insert(pts);
      grid.initialise_new_cells(model);
      grid.resample(model);
    }
    const undergrowth::Grid<float> truth = terrain.truth(grid.geometry());
    const undergrowth::Grid<float> est = grid.height();
    const undergrowth::Grid<float> sd = grid.height_std();
    const undergrowth::Grid<float> median = baseline.maps().median;
    double me = 0.0;
    double se = 0.0;
    double me_median = 0.0;
    double se_median = 0.0;
    double var = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < truth.data.size(); ++i) {
      if (std::isnan(median.data[i])) continue;
      const double e = static_cast<double>(est.data[i]) - truth.data[i];
      const double em = static_cast<double>(median.data[i]) - truth.data[i];
      me += e;
      se += e * e;
      me_median += em;
      se_median += em * em;
      var += static_cast<double>(sd.data[i]) * sd.data[i];
      ++n;
    }
    me /= n;
    me_median /= n;
    const double rmse = std::sqrt(se / n);
    const double rmse_median = std::sqrt(se_median / n);
    const double sigma = std::sqrt(var / n);  // RMS of the reported per-cell std
    INFO("weighting " << static_cast<int>(weighting) << ": ME " << me << " RMSE " << rmse
                      << " sigma " << sigma << " | median ME " << me_median << " RMSE "
                      << rmse_median);
    CHECK(std::abs(me) < 2.0 * sigma);
    CHECK(rmse < rmse_median);
    CHECK(std::abs(me) < std::abs(me_median));
  }
}

TEST_CASE("Portable log and exp match the standard library", "[ground_grid][detail]") {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 20000; ++i) {
    const double x = std::exp(uniform(rng, -700.0, 700.0));
    CHECK(undergrowth::detail::portable_log(x) == Approx(std::log(x)).epsilon(1e-14).margin(1e-15));
    const double y = uniform(rng, -700.0, 700.0);
    CHECK(undergrowth::detail::portable_exp(y) == Approx(std::exp(y)).epsilon(1e-14));
  }
  CHECK(undergrowth::detail::portable_log(1.0) == 0.0);
  CHECK(undergrowth::detail::portable_log(0.0) == -std::numeric_limits<double>::infinity());
  CHECK(std::isnan(undergrowth::detail::portable_log(-1.0)));
  CHECK(undergrowth::detail::portable_log(5e-320) == Approx(std::log(5e-320)).epsilon(1e-12));
  CHECK(undergrowth::detail::portable_exp(0.0) == 1.0);
  CHECK(undergrowth::detail::portable_exp(-800.0) == 0.0);
}

TEST_CASE("The ziggurat draws standard normal variates", "[ground_grid][detail]") {
  const undergrowth::detail::NormalZiggurat zig;
  std::vector<double> x;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    undergrowth::detail::CounterRng rng(undergrowth::detail::stream_key(1, 2, 3, k));
    x.push_back(zig(rng));
  }
  double m = 0.0;
  double v = 0.0;
  double tail = 0.0;
  for (const double xi : x) {
    m += xi;
    v += xi * xi;
    tail += std::abs(xi) > 3.0 ? 1.0 : 0.0;
  }
  m /= static_cast<double>(x.size());
  v = v / static_cast<double>(x.size()) - m * m;
  CHECK(std::abs(m) < 0.01);  // 4.5 standard errors
  CHECK(v == Approx(1.0).margin(0.015));
  CHECK(tail / static_cast<double>(x.size()) == Approx(0.0027).margin(0.0006));
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = 0.5 * std::erfc(-x[i] / std::sqrt(2.0));
    d = std::max(d, std::abs(f - (static_cast<double>(i) + 0.5) / static_cast<double>(x.size())));
  }
  CHECK(d < 1.95 / std::sqrt(static_cast<double>(x.size())));  // KS at the 0.1 % level
}

TEST_CASE("The exponential ziggurat draws Exp(1) variates", "[ground_grid][detail]") {
  const undergrowth::detail::ExponentialZiggurat zig;
  std::vector<double> x;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    undergrowth::detail::CounterRng rng(undergrowth::detail::stream_key(5, -4, 7, k));
    x.push_back(zig(rng));
  }
  double m = 0.0;
  double tail = 0.0;
  for (const double xi : x) {
    m += xi;
    tail += xi > 7.69711747013104972 ? 1.0 : 0.0;  // beyond the ziggurat's base layer
  }
  m /= static_cast<double>(x.size());
  CHECK(m == Approx(1.0).margin(0.01));  // 4.5 standard errors
  CHECK(tail / static_cast<double>(x.size()) ==
        Approx(std::exp(-7.69711747013104972)).margin(2e-4));
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = 1.0 - std::exp(-x[i]);
    d = std::max(d, std::abs(f - (static_cast<double>(i) + 0.5) / static_cast<double>(x.size())));
  }
  CHECK(d < 1.95 / std::sqrt(static_cast<double>(x.size())));  // KS at the 0.1 % level
}

TEST_CASE("Box min/max filters equal brute force", "[ground_grid][detail]") {
  std::mt19937_64 rng(4);
  for (const std::size_t radius : {0U, 1U, 2U, 3U, 5U, 9U}) {
    const std::size_t cols = 13;
    const std::size_t rows = 7;
    std::vector<int> in(cols * rows);
    for (int& v : in) v = static_cast<int>(uniform(rng, -100.0, 100.0));
    std::vector<int> out, tmp, g, h;
    undergrowth::detail::box_filter(
        in, cols, rows, radius, std::numeric_limits<int>::max(),
        [](int a, int b) { return std::min(a, b); }, out, tmp, g, h);
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < cols; ++c) {
        int want = std::numeric_limits<int>::max();
        for (std::size_t rr = 0; rr < rows; ++rr) {
          for (std::size_t cc = 0; cc < cols; ++cc) {
            const auto dr =
                static_cast<std::size_t>(std::abs(static_cast<long>(rr) - static_cast<long>(r)));
            const auto dc =
                static_cast<std::size_t>(std::abs(static_cast<long>(cc) - static_cast<long>(c)));
            if (dr <= radius && dc <= radius) want = std::min(want, in[rr * cols + cc]);
          }
        }
        CHECK(out[r * cols + c] == want);
      }
    }
  }
}

TEST_CASE("The thread pool runs every participant once per job", "[ground_grid][detail]") {
  undergrowth::detail::ThreadPool pool(3);
  for (int job = 0; job < 200; ++job) {
    std::vector<int> hits(3, 0);
    pool.run([&](int t) { hits[static_cast<std::size_t>(t)] += 1; });
    CHECK(hits == std::vector<int>{1, 1, 1});
  }
  CHECK_THROWS_AS(pool.run([](int t) {
    if (t == 1) throw std::runtime_error("worker");
  }),
                  std::runtime_error);
  std::size_t covered = 0;
  for (int t = 0; t < 3; ++t) {
    const undergrowth::detail::Range r = undergrowth::detail::split_range(10, 3, t);
    covered += r.end - r.begin;
  }
  CHECK(covered == 10);
}
