// SPDX-License-Identifier: BSD-3-Clause
// The compiled core: OnlineGroundEstimator<> and update_world() for the world-frame clouds the
// project's own tools pass (std::vector of Eigen 3-vectors, float and double). Declared extern at
// the end of undergrowth/online_estimator.hpp (unless UNDERGROWTH_HEADER_ONLY is defined).

#include "undergrowth/online_estimator.hpp"

#include <vector>

#include <Eigen/Core>

#include "undergrowth/traits/eigen.hpp"

namespace undergrowth {

template class OnlineGroundEstimator<HeightModel<double>>;

template UpdateResult OnlineGroundEstimator<>::update_world(const std::vector<Eigen::Vector3d>&,
                                                            const Pose3&,
                                                            double);
template UpdateResult OnlineGroundEstimator<>::update_world(const std::vector<Eigen::Vector3f>&,
                                                            const Pose3&,
                                                            double);

}  // namespace undergrowth
