// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/ground_grid.hpp"

#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "undergrowth/traits/eigen.hpp"

template class undergrowth::GroundGrid<undergrowth::HeightModel<double>>;
template class undergrowth::GroundGrid<undergrowth::HeightModel<float>>;

TEST_CASE("GroundGrid smoke", "[ground_grid]") {
  undergrowth::GroundGridParams p;
  p.cols = 10;
  p.rows = 10;
  undergrowth::GroundGrid<> grid(p);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 100; ++i)
    pts.emplace_back(0.05 + 0.1 * (i % 10), 0.05 + 0.1 * (i / 10), 0.02);
  CHECK(grid.add_frame(pts) == 100);
  undergrowth::HeightModel<> model;
  CHECK(grid.initialise_new_cells(model) == 100);
  CHECK(grid.resample(model) == 4);
  const auto h = grid.height();
  CHECK(h(5, 5) == Approx(0.0).margin(0.1));
}
