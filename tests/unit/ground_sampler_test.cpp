// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground/ground_sampler.hpp"

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"
#include "support/reference_sampler.hpp"

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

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
  const std::size_t cells = static_cast<std::size_t>(p.cols) * static_cast<std::size_t>(p.rows);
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
  // Control: the reference with a smoothing std twice as wide is told apart (20 % was enough
  // under the paper's normalised data term, 50 % with tempering_count 3; the default's stronger
  // data term leaves the smoothing less say).
  GroundGridParams wider = p;
  wider.sigma_g = 2.0 * p.sigma_g;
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
  // lambda 60: the posterior mean moves down by about lambda times the data's variance of h
  // (more than 1 cm here with the default tempering).
  const double flat = estimate(0.0);
  const double low = estimate(60.0);
  CHECK(flat == Approx(0.305).margin(0.01));  // bin centres: the data's centre is 0.305
  CHECK(low < flat - 0.01);
}

TEST_CASE("Maps are bit-identical for the same seed and any thread count", "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 model_rng(1);
  const HeightModel<> model = terrain.model(20000, model_rng);
  // Also with the seen-ground kernel (a wide spread, so that many cells use it).
  const double seen_spread = GENERATE(0.0, 0.1);
  const auto make = [&](int threads, std::uint64_t seed) {
    GroundGridParams p = small_params(23, 17);
    p.seen_spread = seen_spread;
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
  std::size_t seen = 0;
  for (std::size_t s = 0; s < a.window().size(); ++s) seen += a.seen_ground_cell(s) ? 1U : 0U;
  INFO("seen_spread " << seen_spread << ": " << seen << " cells used the kernel");
  CHECK((seen_spread > 0.0) == (seen > 0U));
  CHECK(same_bits(a.height(), b.height()));
  CHECK(same_bits(a.height_std(), b.height_std()));
  CHECK(same_bits(a.height(), c.height()));
  CHECK(same_bits(a.height_std(), c.height_std()));
  CHECK(same_bits(a.height(), d.height()));
  CHECK_FALSE(same_bits(a.height(), e.height()));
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

namespace {

/// A model learned, without a prior, from 50 000 point offsets N(mean, 3 cm) above the ground.
HeightModel<> gaussian_offsets_model(double mean, std::uint64_t seed) {
  HeightModelParams mp;
  mp.prior_strength = 0.0;
  HeightModel<> m(mp);
  std::mt19937_64 rng(seed);
  std::vector<double> dz(50000);
  for (double& d : dz) d = mean + 0.03 * normal(rng);
  m.add_samples(dz, std::vector<double>(dz.size(), 1.0));
  return m;
}

}  // namespace

TEST_CASE("Where the ground is seen, seen_spread scores the points under the Laplace kernel",
          "[ground_grid][seen]") {
  // A model that says points lie 2 cm above the ground (as a model learned from wheels that
  // miss the soil can), and cells whose points lie on it: N(0, 8 mm) about a 0.2 m plane. The
  // learned model puts the map 2 cm low; the kernel puts it at the points' median. Cells whose
  // points spread upwards (half of them up to 0.3 m above, as vegetation) are not seen ground,
  // and their maps are those without the option, bit for bit.
  const HeightModel<> shifted = gaussian_offsets_model(0.02, 5);
  const auto make_points = [](bool vegetated) {
    Points pts;
    std::mt19937_64 rng(6);
    for (int r = 0; r < 12; ++r) {
      for (int c = 0; c < 12; ++c) {
        int k = 0;
        add_cell_points(pts, c, r, 0.1, 0.2, 30, [&] {
          const bool canopy = vegetated && (k++ % 2 == 1);
          return canopy ? uniform(rng, 0.05, 0.3) : 0.008 * normal(rng);
        });
      }
    }
    return pts;
  };
  const auto mean_error = [](const GroundGrid<>& g) {
    double sum = 0.0;
    for (const float v : g.height().data) sum += static_cast<double>(v) - 0.2;
    return sum / static_cast<double>(g.height().data.size());
  };
  const auto seen_cells = [](const GroundGrid<>& g) {
    int n = 0;
    for (int r = 0; r < 12; ++r) {
      for (int c = 0; c < 12; ++c) n += g.seen_ground_cell(slot(g, c, r)) ? 1 : 0;
    }
    return n;
  };
  GroundGridParams off = small_params(12, 12);
  off.sweeps_per_update = 4;
  GroundGridParams on = off;
  on.seen_spread = 0.02;

  GroundGrid<> plain(off);
  GroundGrid<> seen(on);
  const Points ground = make_points(false);
  for (GroundGrid<>* g : {&plain, &seen}) {
    g->add_frame(ground);
    run(*g, shifted, 60);
  }
  INFO("mean error: model " << 1000 * mean_error(plain) << " mm, kernel " << 1000 * mean_error(seen)
                            << " mm, kernel scale " << 1000 * seen.seen_kernel_scale() << " mm");
  CHECK(mean_error(plain) < -0.012);
  CHECK(std::abs(mean_error(seen)) < 0.003);
  CHECK(seen_cells(seen) >= 130);  // of 144: edge cells have fewer neighbours, all have some
  CHECK(seen_cells(plain) == 0);
  // The kernel's scale is the points' mean absolute deviation (8 mm * sqrt(2 / pi) = 6.4 mm,
  // plus the 1 cm bins' rounding).
  CHECK(seen.seen_kernel_scale() == Approx(0.0072).margin(0.0012));
  // The conditional a test reads is the one the sweeps use.
  const std::size_t s = slot(seen, 6, 6);
  const double h = seen.height()(6, 6);
  CHECK(seen.conditional_log_prob(s, h, shifted) > seen.conditional_log_prob(s, h - 0.02, shifted));

  GroundGrid<> plain_veg(off);
  GroundGrid<> seen_veg(on);
  const Points vegetated = make_points(true);
  for (GroundGrid<>* g : {&plain_veg, &seen_veg}) {
    g->add_frame(vegetated);
    run(*g, shifted, 20);
  }
  CHECK(seen_cells(seen_veg) == 0);
  CHECK(same_bits(plain_veg.height(), seen_veg.height()));
}

TEST_CASE("With canopy_weight 0 a canopy cell's points carry no height, only its bounds",
          "[ground_grid][canopy]") {
  // A 16 x 16 field of ground points, N(0, 8 mm) about a 0.2 m plane, with a solid clump of
  // 4 x 4 cells whose points lie well above it (no ground seen). The model says points lie on
  // the ground. The canopy rule flags the clump (its lows are 0.25 m above the lows 0.5 m away).
  // With weight 0 the map does not depend on where in the clump its points lie (two clumps, one
  // 10 cm taller: the same bits, as long as the bounds they set do not bind), and the clump's
  // map lies on the ground around it; with the paper's 1 / n it does depend on them.
  const HeightModel<> on_ground = gaussian_offsets_model(0.0, 9);
  const auto in_clump = [](int c, int r) {
    return c >= 6 && c < 10 && r >= 6 && r < 10;
  };
  const auto field = [&](double clump_low) {
    Points pts;
    std::mt19937_64 rng(10);
    for (int r = 0; r < 16; ++r) {
      for (int c = 0; c < 16; ++c) {
        add_cell_points(pts, c, r, 0.1, 0.2, 20, [&] {
          const double u = uniform(rng, 0.0, 0.1);  // drawn for every point: the same streams
          const double n = 0.008 * normal(rng);
          return in_clump(c, r) ? clump_low + u : n;
        });
      }
    }
    return pts;
  };
  const auto clump_error = [&](const GroundGrid<>& g) {  // mean over the clump [m]
    double sum = 0.0;
    for (int r = 6; r < 10; ++r) {
      for (int c = 6; c < 10; ++c) sum += static_cast<double>(g.height()(r, c)) - 0.2;
    }
    return sum / 16.0;
  };
  GroundGridParams paper_weight = small_params(16, 16);
  paper_weight.sweeps_per_update = 4;
  GroundGridParams no_data = paper_weight;
  no_data.canopy_weight = 0.0;
  const auto make = [&](const GroundGridParams& p, double clump_low) {
    GroundGrid<> g(p);
    g.add_frame(field(clump_low));
    run(g, on_ground, 40);
    return g;
  };
  const GroundGrid<> a = make(paper_weight, 0.25);
  const GroundGrid<> a_taller = make(paper_weight, 0.35);
  const GroundGrid<> b = make(no_data, 0.25);
  const GroundGrid<> b_taller = make(no_data, 0.35);
  for (int r = 0; r < 16; ++r) {
    for (int c = 0; c < 16; ++c) {
      REQUIRE(a.canopy_cell(slot(a, c, r)) == in_clump(c, r));
      REQUIRE(b.canopy_cell(slot(b, c, r)) == in_clump(c, r));
    }
  }
  INFO("clump's mean error: weight 1/n " << 1000 * clump_error(a) << " mm, weight 0 "
                                         << 1000 * clump_error(b) << " mm");
  CHECK(same_bits(b.height(), b_taller.height()));
  CHECK_FALSE(same_bits(a.height(), a_taller.height()));
  CHECK(std::abs(clump_error(b)) < 0.02);
  CHECK(std::abs(static_cast<double>(b.height()(1, 1)) - 0.2) < 0.01);  // ground: on its points
  // A canopy cell's conditional with weight 0 is the prior and the smoothing alone (Eq. 2 and
  // Eq. 4 about the mean of its neighbours' current states), whatever its points say.
  const auto terms = undergrowth::ConditionalTerms::from(no_data);
  double mean = 0.0;
  for (int dr = -1; dr <= 1; ++dr) {
    for (int dc = -1; dc <= 1; ++dc) {
      if (dr != 0 || dc != 0) mean += b.sample(slot(b, 7 + dc, 7 + dr)) / 8.0;
    }
  }
  for (const double h : {0.19, 0.22, 0.26}) {
    CHECK(b.conditional_log_prob(slot(b, 7, 7), h, on_ground) ==
          Approx(undergrowth::log_prior(h, terms.lambda_g) +
                 undergrowth::log_smoothing(h, mean, terms.inv_two_sigma2))
              .epsilon(1e-12));
  }
}

TEST_CASE("canopy_weight outside [0, 1] is rejected", "[ground_grid][canopy]") {
  GroundGridParams p = small_params(4, 4);
  p.canopy_weight = -0.1;
  CHECK_THROWS_AS(GroundGrid<>(p), std::invalid_argument);
  p.canopy_weight = 1.5;
  CHECK_THROWS_AS(GroundGrid<>(p), std::invalid_argument);
  p.canopy_weight = 0.0;
  CHECK_NOTHROW(GroundGrid<>(p));
}
