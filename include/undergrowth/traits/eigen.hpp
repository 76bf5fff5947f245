// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Point-source adaptors for Eigen containers: std::vector of 3- or 4-vectors (float or double,
/// any allocator; a 4-vector's w is ignored) and 3xN matrices (one point per column).

#include <cstddef>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/traits/point_source.hpp"

namespace undergrowth::traits {

template <typename Scalar, int D, int Options, typename Alloc>
struct PointSource<std::vector<Eigen::Matrix<Scalar, D, 1, Options, D, 1>, Alloc>> {
  static_assert(D == 3 || D == 4, "only 3D or homogeneous 4D points");
  static_assert(std::is_floating_point_v<Scalar>, "only float or double coordinates");
  using Points = std::vector<Eigen::Matrix<Scalar, D, 1, Options, D, 1>, Alloc>;

  static std::size_t size(const Points& points) { return points.size(); }
  static Eigen::Vector3d point(const Points& points, std::size_t i) {
    return points[i].template head<3>().template cast<double>();
  }
};

template <typename Scalar, int Options, int MaxCols>
struct PointSource<Eigen::Matrix<Scalar, 3, Eigen::Dynamic, Options, 3, MaxCols>> {
  static_assert(std::is_floating_point_v<Scalar>, "only float or double coordinates");
  using Points = Eigen::Matrix<Scalar, 3, Eigen::Dynamic, Options, 3, MaxCols>;

  static std::size_t size(const Points& points) { return static_cast<std::size_t>(points.cols()); }
  static Eigen::Vector3d point(const Points& points, std::size_t i) {
    return points.col(static_cast<Eigen::Index>(i)).template cast<double>();
  }
};

}  // namespace undergrowth::traits
