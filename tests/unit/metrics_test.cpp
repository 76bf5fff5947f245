// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/metrics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

using undergrowth::error_metrics;

TEST_CASE("Metrics match hand-computed values", "[metrics]") {
  // errors: +1, -3, +2, 0 (cell 4 masked out, cell 5 masked out even though NaN)
  const std::vector<double> truth{1.0, 2.0, 3.0, 4.0, 5.0, 6.0};
  const std::vector<float> estimate{2.F, -1.F,  5.F,
                                    4.F, 100.F, std::numeric_limits<float>::quiet_NaN()};
  const std::vector<bool> mask{true, true, true, true, false, false};
  const undergrowth::ErrorMetrics m = error_metrics(estimate, truth, mask);
  CHECK(m.cells == 4);
  CHECK(m.mean_error == Approx(0.0));
  CHECK(m.rmse == Approx(std::sqrt((1.0 + 9.0 + 4.0 + 0.0) / 4.0)));
  // |e| sorted: 0, 1, 2, 3 -> rank 0.95 * 3 = 2.85 -> 2 + 0.85 * (3 - 2)
  CHECK(m.p95_abs_error == Approx(2.85));
}

TEST_CASE("Percentile interpolates between order statistics", "[metrics]") {
  CHECK(undergrowth::percentile({5.0, 1.0, 3.0}, 50.0) == Approx(3.0));
  CHECK(undergrowth::percentile({1.0, 2.0}, 25.0) == Approx(1.25));
  CHECK(undergrowth::percentile({7.0}, 95.0) == Approx(7.0));
  CHECK(std::isnan(undergrowth::percentile({}, 50.0)));
  CHECK_THROWS_AS(undergrowth::percentile({1.0}, 101.0), std::invalid_argument);
}

TEST_CASE("A masked cell without an estimate is an error, not silently skipped", "[metrics]") {
  const std::vector<double> truth{1.0, 2.0};
  const std::vector<double> estimate{1.0, std::numeric_limits<double>::quiet_NaN()};
  CHECK_THROWS_AS(error_metrics(estimate, truth, {true, true}), std::invalid_argument);
  CHECK_THROWS_AS(error_metrics(estimate, truth, {true}), std::invalid_argument);
}

TEST_CASE("Common cells need finite truth and every map finite", "[metrics]") {
  undergrowth::GridGeometry g;
  g.cols = 3;
  g.rows = 1;
  undergrowth::Grid<float> truth(g, 0.F);
  truth.data[0] = std::numeric_limits<float>::quiet_NaN();
  undergrowth::Grid<float> a(g, 1.F);
  undergrowth::Grid<float> b(g, 1.F);
  b.data[2] = std::numeric_limits<float>::quiet_NaN();
  const auto mask = undergrowth::common_cells(truth, {&a, &b});
  CHECK(mask == std::vector<bool>{false, true, false});
}

TEST_CASE("evaluate() scores every method over the same cells, error_map() shows those cells",
          "[metrics]") {
  undergrowth::GridGeometry g;
  g.cols = 4;
  g.rows = 1;
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  undergrowth::Grid<float> truth(g, 0.F);
  truth.data = {0.F, 1.F, 2.F, nan};
  undergrowth::Grid<float> a(g);
  a.data = {1.F, 1.F, 4.F, 5.F};  // errors +1, 0, +2 (cell 3: no truth)
  undergrowth::Grid<float> b(g);
  b.data = {0.F, nan, 3.F, 5.F};  // unknown in cell 1: cell 1 leaves the set for a too
  const undergrowth::Evaluation e = undergrowth::evaluate(truth, {&a, &b});
  CHECK(e.cells == std::vector<bool>{true, false, true, false});
  REQUIRE(e.methods.size() == 2);
  CHECK(e.methods[0].cells == 2);
  CHECK(e.methods[1].cells == 2);
  CHECK(e.methods[0].mean_error == Approx(1.5));  // (+1 +2) / 2, not (+1 + 0 + 2) / 3
  CHECK(e.methods[1].mean_error == Approx(0.5));

  const undergrowth::Grid<float> err = undergrowth::error_map(a, truth, e.cells);
  CHECK(err.data[0] == 1.F);
  CHECK(std::isnan(err.data[1]));  // a is finite there, but the cell is not scored
  CHECK(err.data[2] == 2.F);
  CHECK(std::isnan(err.data[3]));
  CHECK_THROWS_AS(undergrowth::error_map(a, truth, {true}), std::invalid_argument);
}
