// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground_grid.hpp"

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"
#include "undergrowth/baselines.hpp"

// Compile every member of the templates we ship.
template class undergrowth::GroundGrid<undergrowth::HeightModel<double>>;
template class undergrowth::GroundGrid<undergrowth::HeightModel<float>>;

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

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

TEST_CASE("height_at() is height() at the cell under a world position, NaN where height() is",
          "[ground_grid]") {
  undergrowth::testing::SyntheticTerrain terrain;
  std::mt19937_64 rng(5);
  const HeightModel<> model = terrain.model(20000, rng);
  GroundGridParams p = small_params(12, 10);
  GroundGrid<> grid(p);
  // Points on the left half of the window only: the right half stays unknown.
  Points pts = terrain.frame(grid.geometry(), 1200, rng);
  const undergrowth::GridGeometry g = grid.geometry();
  const double split = g.origin.x() + 0.5 * g.cols * g.resolution;
  pts.erase(std::remove_if(pts.begin(), pts.end(),
                           [&](const Eigen::Vector3d& q) { return q.x() >= split; }),
            pts.end());
  grid.add_frame(pts);
  grid.resample(model);
  const undergrowth::Grid<float> h = grid.height();
  int known = 0;
  int unknown = 0;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const undergrowth::Position2 centre = g.cell_center({c, r});
      // Anywhere inside the cell, not only at its centre.
      for (const double d : {0.0, 0.45 * g.resolution, -0.45 * g.resolution}) {
        const double at = grid.height_at(centre + undergrowth::Position2(d, -d));
        if (std::isnan(h(r, c))) {
          CHECK(std::isnan(at));
        } else {
          CHECK(static_cast<float>(at) == h(r, c));
        }
      }
      (std::isnan(h(r, c)) ? unknown : known) += 1;
    }
  }
  CHECK(known > 20);
  CHECK(unknown > 20);
  // Outside the window and for non-finite positions: NaN.
  CHECK(std::isnan(grid.height_at(g.origin - undergrowth::Position2(0.05, 0.05))));
  CHECK(std::isnan(grid.height_at(undergrowth::Position2(std::nan(""), 0.0))));
}
