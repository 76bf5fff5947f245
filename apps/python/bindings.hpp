// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The `undergrowth` Python module's parts (one register_* per file) and the numpy conversions
/// they share. Grids go out as 2-D arrays indexed [row, col], row 0 at the grid's minimum y
/// (the world-frame origin corner), col 0 at its minimum x; poses come in as 4x4 arrays.

#include <cstddef>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/traits/strided.hpp"
#include "undergrowth/types.hpp"

namespace undergrowth::python {

namespace py = pybind11;

void register_params(py::module_& m);         // params_bindings.cpp
void register_estimator(py::module_& m);      // estimator_bindings.cpp
void register_dataset(py::module_& m);        // dataset_bindings.cpp
void register_speed_limiter(py::module_& m);  // speed_limiter_bindings.cpp

/// A dict (nested like a YAML file) or YAML text as YAML text for the --config readers; None
/// gives "" (every default). @throws std::invalid_argument naming `what` for another type.
std::string config_text(const py::object& config, const char* what);

/// A 4x4 array (any float dtype, any strides) as a Pose3. Rigidity is the library's to check.
/// @throws std::invalid_argument naming `what` on another shape.
Pose3 pose_from_array(const py::array& a, const char* what);
/// A Pose3 as a new 4x4 float64 array.
py::array_t<double> pose_to_array(const Pose3& pose);

/// A copy of a grid's values as a (rows, cols) array.
template <typename T>
py::array_t<T> grid_to_array(const Grid<T>& grid) {
  py::array_t<T> out(
      {static_cast<py::ssize_t>(grid.rows()), static_cast<py::ssize_t>(grid.cols())});
  std::copy(grid.data.begin(), grid.data.end(), out.mutable_data());
  return out;
}

/// A (rows, cols) float array and a geometry as a Grid<float> (copied).
/// @throws std::invalid_argument when the shape differs from the geometry's.
Grid<float> grid_from_array(const py::array& a, const GridGeometry& geometry, const char* what);

/// A view over `points` without copying: an (N, 3) float32/float64 array with any row stride
/// (the three coordinates of a row within one row's bytes), or a 1-D structured array whose
/// fields x, y, z share one type, float32 or float64 (what a ROS PointCloud2 converts to), at any
/// offsets and itemsize. The caller keeps `points` alive while the view is used.
/// @throws std::invalid_argument naming the problem for any other shape, dtype or layout.
StridedPointView point_view(const py::array& points);

}  // namespace undergrowth::python
