// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Wheel-terrain contact for the vertical dynamics (quarter_car.hpp): the road height a rigid
/// wheel sees when it stands on the simulated field's exact terrain.

namespace undergrowth::sim {

class Field;

/// Road height [m] for a quarter-car whose wheel (radius r, contact patch width w) stands at world
/// (x, y) heading `yaw`: the height of the lowest wheel-centre position that clears the ground,
/// minus r -- the rigid-wheel envelope max_d [h(x + d) + sqrt(r^2 - d^2)] - r over |d| <= r along
/// the heading, h the highest of 5 points across the patch width (Field::vehicle()). On
/// flat ground it is the ground; a wheel spanning a rut narrower than its diameter does not drop
/// to the rut's bottom. Sampled every r / 12 along the heading (25 x 5 Field::ground_height
/// calls). r <= 0: Field::contact_height (the contact patch's mean height).
[[nodiscard]] double wheel_road_height(
    const Field& field, double x, double y, double yaw, double radius);

}  // namespace undergrowth::sim
