// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The one customisation point through which every undergrowth algorithm reads points.

#include <cstddef>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

namespace undergrowth::traits {

/// Specialise this for your container to make it a point source.
///
/// Required (static, usually inline one-liners):
///
///     static std::size_t size(const T& source);
///     static Eigen::Vector3d point(const T& source, std::size_t i);
///
/// `point()` returns x, y, z in metres in whatever frame the caller says the source is in
/// (the algorithm's documentation names the frame it expects). Indices are dense:
/// 0 <= i < size(source). A point with a non-finite coordinate is skipped by every algorithm.
///
/// Optional:
///
///     static double weight(const T& source, std::size_t i);   // default: 1.0
///
/// The primary template is left undefined on purpose: a type without a specialisation fails in
/// require_point_source<T>() with a readable message.
template <typename T, typename Enable = void>
struct PointSource;

template <typename T, typename = void>
struct is_point_source : std::false_type {};

template <typename T>
struct is_point_source<
    T,
    std::void_t<decltype(PointSource<T>::size(std::declval<const T&>())),
                decltype(PointSource<T>::point(std::declval<const T&>(), std::size_t{}))>>
    : std::bool_constant<std::is_convertible_v<decltype(PointSource<T>::point(
                                                   std::declval<const T&>(), std::size_t{})),
                                               Eigen::Vector3d>> {};

template <typename T>
inline constexpr bool is_point_source_v = is_point_source<T>::value;

template <typename T, typename = void>
struct has_weight : std::false_type {};

template <typename T>
struct has_weight<
    T,
    std::void_t<decltype(PointSource<T>::weight(std::declval<const T&>(), std::size_t{}))>>
    : std::true_type {};

/// Call first thing in every public function template that takes a point source.
template <typename T>
constexpr void require_point_source() {
  static_assert(is_point_source_v<T>,
                "T is not a point source: specialise undergrowth::traits::PointSource<T> with "
                "static size(const T&) and point(const T&, std::size_t) -> Eigen::Vector3d "
                "(see undergrowth/traits/point_source.hpp)");
}

/// Number of points in `source`.
template <typename T>
std::size_t size(const T& source) {
  return PointSource<T>::size(source);
}

/// The i-th point [m]; 0 <= i < size(source).
template <typename T>
Eigen::Vector3d point(const T& source, std::size_t i) {
  return PointSource<T>::point(source, i);
}

/// The i-th point's weight (1 when the source has none).
template <typename T>
double weight(const T& source, std::size_t i) {
  if constexpr (has_weight<T>::value) {
    return PointSource<T>::weight(source, i);
  } else {
    return 1.0;
  }
}

}  // namespace undergrowth::traits

namespace undergrowth {
#if defined(__cpp_concepts) && __cpp_concepts >= 201907L
/// C++20 spelling of the same requirement.
template <typename T>
concept PointSourceType = traits::is_point_source_v<T>;
#endif
}  // namespace undergrowth
