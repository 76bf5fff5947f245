// SPDX-License-Identifier: BSD-3-Clause
#include "sim/wheel_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/field_simulator.hpp"

namespace undergrowth::sim {

double wheel_road_height(const Field& field, double x, double y, double yaw, double radius) {
  if (radius <= 0.0) return field.contact_height(x, y, yaw);
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  const double width = field.vehicle().wheel_width;
  constexpr int kAlong = 12;
  double best = -std::numeric_limits<double>::infinity();
  for (int i = -kAlong; i <= kAlong; ++i) {
    const double d = radius * static_cast<double>(i) / kAlong;
    const double lift = std::sqrt(std::max(0.0, radius * radius - d * d)) - radius;
    for (int j = -2; j <= 2; ++j) {
      const double across = 0.25 * width * static_cast<double>(j);
      best = std::max(best,
                      field.ground_height(x + c * d - s * across, y + s * d + c * across) + lift);
    }
  }
  return best;
}

}  // namespace undergrowth::sim
