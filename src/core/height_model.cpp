// SPDX-License-Identifier: BSD-3-Clause
// The compiled core: HeightModel<double> and its wheel-contact builder (the default types), so a
// user's translation unit does not instantiate them (undergrowth/height_model.hpp and
// wheel_contact_model_builder.hpp declare them extern).

#include "undergrowth/height_model.hpp"

#include "undergrowth/wheel_contact_model_builder.hpp"

namespace undergrowth {

template class HeightModel<double>;
template class WheelContactModelBuilder<HeightModel<double>>;

}  // namespace undergrowth
