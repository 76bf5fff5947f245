// SPDX-License-Identifier: BSD-3-Clause
// The compiled core: GroundGrid<HeightModel<double>> (declared extern in
// undergrowth/ground_grid.hpp).

#include "undergrowth/ground_grid.hpp"

#include "undergrowth/height_model.hpp"

namespace undergrowth {

template class GroundGrid<HeightModel<double>>;

}  // namespace undergrowth
