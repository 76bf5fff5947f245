// SPDX-License-Identifier: BSD-3-Clause
// CurvatureSpeedLimiter (paper 3.3, Eq. 5-6) on a path given as an array and a height map given
// as an array plus its GridGeometry.

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "config.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/traits/height_field.hpp"

namespace undergrowth::python {
namespace {

// (M, 2) x, y (heading along the path: towards the next point, the last one keeps the previous)
// or (M, 3) x, y, yaw [m, m, rad].
std::vector<PathPose> path_from(const py::array& a) {
  const py::array_t<double, py::array::forcecast> p(a);
  if (p.ndim() != 2 || (p.shape(1) != 2 && p.shape(1) != 3) || p.shape(0) < 1) {
    throw std::invalid_argument("path: expected an (M, 2) array of x, y or (M, 3) of x, y, yaw");
  }
  const auto r = p.unchecked<2>();
  std::vector<PathPose> path(static_cast<std::size_t>(p.shape(0)));
  for (py::ssize_t i = 0; i < p.shape(0); ++i) {
    path[static_cast<std::size_t>(i)].position = Position2(r(i, 0), r(i, 1));
  }
  if (p.shape(1) == 3) {
    for (py::ssize_t i = 0; i < p.shape(0); ++i) path[static_cast<std::size_t>(i)].yaw = r(i, 2);
    return path;
  }
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Position2 d = path[i + 1].position - path[i].position;
    path[i].yaw = d.norm() > 0.0 ? std::atan2(d.y(), d.x()) : (i > 0 ? path[i - 1].yaw : 0.0);
  }
  if (path.size() > 1) path.back().yaw = path[path.size() - 2].yaw;
  return path;
}

py::array_t<double> to_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

py::array_t<double> to_array(const Eigen::MatrixXd& m) {
  py::array_t<double> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto w = out.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
  }
  return out;
}

py::dict result_dict(const SpeedLimitResult& r) {
  py::dict d;
  d["command"] = r.command;
  d["window"] = r.window;
  d["s"] = to_array(r.s);
  d["x"] = to_array(r.x);
  d["y"] = to_array(r.y);
  d["yaw"] = to_array(r.yaw);
  d["v_max"] = to_array(r.v_max);
  d["profile"] = to_array(r.profile);
  d["wheel_height"] = to_array(r.wheel_height);
  d["wheel_curvature"] = to_array(r.wheel_curvature);
  d["wheel_v_max"] = to_array(r.wheel_v_max);
  py::array_t<int> limiting(static_cast<py::ssize_t>(r.limiting_wheel.size()));
  std::copy(r.limiting_wheel.begin(), r.limiting_wheel.end(), limiting.mutable_data());
  d["limiting_wheel"] = limiting;
  return d;
}

}  // namespace

void register_speed_limiter(py::module_& m) {
  py::class_<CurvatureSpeedLimiter>(m, "CurvatureSpeedLimiter", R"doc(
Speed limits from the ground's vertical curvature under each wheel (paper 3.3, Eq. 5-6).

CurvatureSpeedLimiter(vehicle, params=None)
  params: a dict or YAML text with SpeedLimiterParams' keys (a_max, v_cap, accel, decel, ds,
  smoothing_length, min_smoothing_length, unknown_speed, use_uncertainty, uncertainty_k);
  unknown keys and values out of range raise RuntimeError naming the key.)doc")
      .def(py::init([](const VehicleGeometry& vehicle, const py::object& params) {
             return CurvatureSpeedLimiter(
                 cli::read_speed_limiter_text(config_text(params, "CurvatureSpeedLimiter"),
                                              "speed limiter params"),
                 vehicle);
           }),
           py::arg("vehicle"), py::arg("params") = py::none())
      .def(
          "limit",
          [](const CurvatureSpeedLimiter& l, const py::array& path, const py::array& height,
             const GridGeometry& geometry, double planner_speed, const py::object& height_std,
             std::optional<double> current_speed) {
            const std::vector<PathPose> poses = path_from(path);
            const Grid<float> ground = grid_from_array(height, geometry, "height");
            std::optional<Grid<float>> sigma;
            if (!height_std.is_none()) {
              sigma = grid_from_array(height_std.cast<py::array>(), geometry, "height_std");
            }
            SpeedLimitResult r;
            {
              py::gil_scoped_release release;
              r = sigma ? l.limit(poses, ground, *sigma, planner_speed, current_speed)
                        : l.limit(poses, ground, planner_speed, current_speed);
            }
            return result_dict(r);
          },
          py::arg("path"), py::arg("height"), py::arg("geometry"), py::arg("planner_speed"),
          py::arg("height_std") = py::none(), py::arg("current_speed") = py::none(),
          R"doc(
Speed profile along `path` ((M, 2) x, y, heading along the path, or (M, 3) x, y, yaw; its first
pose is the vehicle's) over the height map `height` ((rows, cols), NaN unknown) of `geometry`,
never above planner_speed [m/s]. height_std (same shape) lowers speeds on uncertain ground when
use_uncertainty is set. Returns a dict: command (the speed to command now), profile and v_max
per path sample, s, x, y, yaw, and per-wheel (samples, wheels) arrays wheel_height,
wheel_curvature, wheel_v_max; limiting_wheel (-1 where the cap applies).)doc");
}

}  // namespace undergrowth::python
