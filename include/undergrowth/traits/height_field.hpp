// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The customisation point through which ground surfaces are read (what the speed limiter and the
/// metrics sample). Any gridded or analytic map type becomes a height field by specialising
/// HeightField<T>.

#include <type_traits>
#include <utility>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::traits {

/// Specialise for any ground surface. Required:
///
///     static double height(const T& field, const Position2& p);  // world z [m] at world x, y;
///                                                                 // NaN = unknown
///
/// Shipped: Grid<float> and Grid<double> (bilinear between cell centres, NaN where any of the
/// four surrounding cells is NaN or outside the grid).
template <typename T, typename Enable = void>
struct HeightField;

template <typename T, typename = void>
struct is_height_field : std::false_type {};

template <typename T>
struct is_height_field<
    T,
    std::void_t<decltype(HeightField<T>::height(std::declval<const T&>(), Position2{}))>>
    : std::true_type {};

template <typename T>
inline constexpr bool is_height_field_v = is_height_field<T>::value;

template <typename T>
constexpr void require_height_field() {
  static_assert(is_height_field_v<T>,
                "T is not a height field: specialise undergrowth::traits::HeightField<T> with "
                "static height(const T&, const Position2&) -> double "
                "(see undergrowth/traits/height_field.hpp)");
}

/// Ground height [m] at world position `p`; NaN = unknown.
template <typename T>
double height(const T& field, const Position2& p) {
  return HeightField<T>::height(field, p);
}

template <typename Value>
struct HeightField<Grid<Value>> {
  static double height(const Grid<Value>& grid, const Position2& p) { return bilinear(grid, p); }
};

}  // namespace undergrowth::traits
