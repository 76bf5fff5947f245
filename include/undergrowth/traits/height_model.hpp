// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// What the estimator's templates ask of their `Model` parameter (HeightModel<double> and
/// HeightModel<float> have it all), as traits for the class templates' static_asserts.
///
///  - a ground model (GroundGrid reads it): bin_size(), min_offset() and log_floor() convertible
///    to double, log_table() assignable to a std::vector<double> (log M per bin);
///  - a learnable model (WheelContactModelBuilder writes it):
///    add_samples(const std::vector<double>& dz, const std::vector<double>& weights) returning
///    the number of samples used (convertible to std::size_t), and decay(double factor) with
///    factor in (0, 1].

#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

namespace undergrowth::traits {

template <typename M, typename = void>
struct is_ground_model : std::false_type {};

template <typename M>
struct is_ground_model<
    M,
    std::void_t<decltype(static_cast<double>(std::declval<const M&>().bin_size())),
                decltype(static_cast<double>(std::declval<const M&>().min_offset())),
                decltype(static_cast<double>(std::declval<const M&>().log_floor())),
                decltype(std::declval<std::vector<double>&>() =
                             std::declval<const M&>().log_table())>> : std::true_type {};

template <typename M>
inline constexpr bool is_ground_model_v = is_ground_model<M>::value;

template <typename M, typename = void>
struct is_learnable_model : std::false_type {};

template <typename M>
struct is_learnable_model<
    M,
    std::void_t<decltype(static_cast<std::size_t>(
                    std::declval<M&>().add_samples(std::declval<const std::vector<double>&>(),
                                                   std::declval<const std::vector<double>&>()))),
                decltype(std::declval<M&>().decay(1.0))>> : std::true_type {};

template <typename M>
inline constexpr bool is_learnable_model_v = is_learnable_model<M>::value;

}  // namespace undergrowth::traits
