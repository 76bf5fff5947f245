// SPDX-License-Identifier: BSD-3-Clause
// The compiled core: GroundGrid<HeightModel<double>> and CellHistograms::add_frame() for
// std::vector<Eigen::Vector3d> (declared extern in undergrowth/ground_grid.hpp and
// ground/cell_histograms.hpp).

#include "undergrowth/ground_grid.hpp"

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/ground/cell_histograms.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace undergrowth {

template class GroundGrid<HeightModel<double>>;
template std::size_t CellHistograms::add_frame(const std::vector<Eigen::Vector3d>&,
                                               const RollingWindow&,
                                               detail::Workers&);

}  // namespace undergrowth
