// SPDX-License-Identifier: BSD-3-Clause
// The compiled core: OnlineGroundEstimator<>::update() for the shipped sensor-frame point sources
// (StridedPointView, std::vector of Eigen 3-vectors, Eigen 3xN). Declared extern at the end of
// undergrowth/online_estimator.hpp (unless UNDERGROWTH_HEADER_ONLY is defined).

#include <vector>

#include <Eigen/Core>

#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/strided.hpp"

namespace undergrowth {

template UpdateResult OnlineGroundEstimator<>::update(const StridedPointView&,
                                                      const Pose3&,
                                                      const Pose3&,
                                                      double);
template UpdateResult OnlineGroundEstimator<>::update(const std::vector<Eigen::Vector3d>&,
                                                      const Pose3&,
                                                      const Pose3&,
                                                      double);
template UpdateResult OnlineGroundEstimator<>::update(const std::vector<Eigen::Vector3f>&,
                                                      const Pose3&,
                                                      const Pose3&,
                                                      double);
template UpdateResult OnlineGroundEstimator<>::update(const Eigen::Matrix3Xd&,
                                                      const Pose3&,
                                                      const Pose3&,
                                                      double);

}  // namespace undergrowth
