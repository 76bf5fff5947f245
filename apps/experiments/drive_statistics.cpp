// SPDX-License-Identifier: BSD-3-Clause
#include "experiments/drive_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>

namespace undergrowth::experiments {

AccelerationStats acceleration_stats(const DriveRun& run,
                                     const std::vector<std::pair<double, double>>& stretches) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<double, double>> values;  // (|a|, weight)
  AccelerationStats st;
  st.min_speed = std::numeric_limits<double>::infinity();
  double sum_sq = 0.0;
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const DriveSample& p = run.samples[i];
    bool in = stretches.empty();
    for (const auto& [s0, s1] : stretches) in = in || (p.distance >= s0 && p.distance <= s1);
    if (!in) continue;
    const double w = p.distance - run.samples[i - 1].distance;
    const double a = std::abs(p.acceleration);
    values.emplace_back(a, w);
    st.peak = std::max(st.peak, a);
    st.distance += w;
    st.time += p.time - run.samples[i - 1].time;
    st.min_speed = std::min(st.min_speed, p.speed);
    sum_sq += w * a * a;
  }
  if (values.empty()) return {nan, nan, nan, 0.0, 0.0, nan};
  st.rms = st.distance > 0.0 ? std::sqrt(sum_sq / st.distance) : nan;
  std::sort(values.begin(), values.end());
  const double target = 0.95 * st.distance;
  double cumulative = 0.0;
  st.p95 = values.back().first;
  for (const auto& [a, w] : values) {
    cumulative += w;
    if (cumulative >= target) {
      st.p95 = a;
      break;
    }
  }
  return st;
}

double reduction_percent(double value, double reference) {
  return 100.0 * (1.0 - value / reference);
}

DecimatedRun decimate(const DriveRun& run, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) {
    throw std::invalid_argument("decimate: spacing must be finite and > 0");
  }
  DecimatedRun out;
  long bin = -1;
  double speed_sum = 0.0;
  std::size_t count = 0;
  const auto flush = [&]() {
    if (count > 0) out.speed.push_back(speed_sum / static_cast<double>(count));
  };
  for (std::size_t i = 1; i < run.samples.size(); ++i) {
    const DriveSample& p = run.samples[i];
    const auto b = static_cast<long>(std::floor(p.distance / spacing));
    if (b != bin) {
      flush();
      bin = b;
      speed_sum = 0.0;
      count = 0;
      out.distance.push_back((static_cast<double>(b) + 0.5) * spacing);
      out.time.push_back(p.time);
      out.command.push_back(p.command);
      out.acceleration.push_back(p.acceleration);
      out.max_abs_acceleration.push_back(std::abs(p.acceleration));
    }
    speed_sum += p.speed;
    ++count;
    out.command.back() = std::min(out.command.back(), p.command);
    if (std::abs(p.acceleration) > out.max_abs_acceleration.back()) {
      out.max_abs_acceleration.back() = std::abs(p.acceleration);
      out.acceleration.back() = p.acceleration;
    }
  }
  flush();
  return out;
}

}  // namespace undergrowth::experiments
