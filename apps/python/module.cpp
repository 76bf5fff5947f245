// SPDX-License-Identifier: BSD-3-Clause
// `import undergrowth`: the estimator, its parameters, the speed limiter, the dataset reader and
// the metrics, with numpy in and out. C++ exceptions arrive as Python exceptions carrying the
// C++ message (std::invalid_argument -> ValueError, std::runtime_error -> RuntimeError).

#include <algorithm>

#include <Eigen/Geometry>

#include "bindings.hpp"
#include "undergrowth/version.hpp"

namespace undergrowth::python {

Pose3 pose_from_array(const py::array& a, const char* what) {
  const py::array_t<double, py::array::forcecast> m(a);
  if (m.ndim() != 2 || m.shape(0) != 4 || m.shape(1) != 4) {
    throw std::invalid_argument(std::string(what) + ": expected a 4x4 array");
  }
  const auto r = m.unchecked<2>();
  Pose3 pose;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) pose.matrix()(i, j) = r(i, j);
  }
  return pose;
}

py::array_t<double> pose_to_array(const Pose3& pose) {
  py::array_t<double> out({4, 4});
  auto w = out.mutable_unchecked<2>();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) w(i, j) = pose.matrix()(i, j);
  }
  return out;
}

Grid<float> grid_from_array(const py::array& a, const GridGeometry& geometry, const char* what) {
  const py::array_t<float, py::array::forcecast | py::array::c_style> m(a);
  if (m.ndim() != 2 || m.shape(0) != geometry.rows || m.shape(1) != geometry.cols) {
    throw std::invalid_argument(std::string(what) + ": expected a (" +
                                std::to_string(geometry.rows) + ", " +
                                std::to_string(geometry.cols) + ") array (rows, cols)");
  }
  Grid<float> grid(geometry);
  std::copy(m.data(), m.data() + m.size(), grid.data.begin());
  return grid;
}

namespace {

FieldType field_type(const py::dtype& d, const std::string& what) {
  if (d.kind() == 'f' && d.itemsize() == 4) return FieldType::kFloat32;
  if (d.kind() == 'f' && d.itemsize() == 8) return FieldType::kFloat64;
  throw std::invalid_argument(what + ": expected float32 or float64, got dtype " +
                              py::str(py::handle(d)).cast<std::string>());
}

}  // namespace

StridedPointView point_view(const py::array& points) {
  const py::dtype d = points.dtype();
  if (d.attr("names").is_none()) {  // a plain (N, 3) array
    if (points.ndim() != 2 || points.shape(1) != 3) {
      throw std::invalid_argument(
          "points: expected an (N, 3) array or a structured array with "
          "fields x, y, z");
    }
    const FieldType type = field_type(d, "points");
    const py::ssize_t row = points.strides(0), col = points.strides(1);
    const auto width = static_cast<py::ssize_t>(d.itemsize());
    if (points.shape(0) > 1 && row <= 0) {
      throw std::invalid_argument("points: rows must be at increasing addresses (row stride " +
                                  std::to_string(row) + " bytes); pass a copy");
    }
    if (col < 0 || 2 * col + width > std::max(row, 3 * width)) {
      throw std::invalid_argument(
          "points: each row's x, y, z must lie within the row's bytes (column stride " +
          std::to_string(col) + ", row stride " + std::to_string(row) +
          " bytes; a column-major array is not); pass numpy.ascontiguousarray(points)");
    }
    const auto stride = static_cast<std::size_t>(points.shape(0) > 1 ? row : 3 * width);
    return make_strided_view(points.data(), static_cast<std::size_t>(points.shape(0)),
                             std::max(stride, static_cast<std::size_t>(3 * width)), 0,
                             static_cast<std::size_t>(col), static_cast<std::size_t>(2 * col),
                             type);
  }
  if (points.ndim() != 1) {
    throw std::invalid_argument("points: a structured array must be 1-D");
  }
  const py::dict fields = d.attr("fields");
  std::size_t offset[3] = {0, 0, 0};
  FieldType type = FieldType::kFloat32;
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (!fields.contains(names[k])) {
      throw std::invalid_argument(std::string("points: the structured array has no field '") +
                                  names[k] + "'");
    }
    const py::tuple f = fields[names[k]];
    const FieldType t = field_type(f[0].cast<py::dtype>(), std::string("points.") + names[k]);
    if (k > 0 && t != type) {
      throw std::invalid_argument("points: fields x, y and z must have the same type");
    }
    type = t;
    offset[k] = f[1].cast<std::size_t>();
  }
  const py::ssize_t stride = points.strides(0);
  if (points.shape(0) > 1 && stride <= 0) {
    throw std::invalid_argument("points: records must be at increasing addresses; pass a copy");
  }
  return make_strided_view(points.data(), static_cast<std::size_t>(points.shape(0)),
                           points.shape(0) > 1 ? static_cast<std::size_t>(stride)
                                               : static_cast<std::size_t>(d.itemsize()),
                           offset[0], offset[1], offset[2], type);
}

}  // namespace undergrowth::python

PYBIND11_MODULE(undergrowth, m) {
  m.doc() =
      "Undergrowth: the ground height hidden under vegetation, from point clouds, and safe "
      "speeds over it (Ross et al., 'Finding the ground hidden in the grass', ACRA 2015).\n\n"
      "Grids are 2-D numpy arrays indexed [row, col]: row 0 at the grid's minimum y, col 0 at its "
      "minimum x (geometry() gives origin, resolution, rows, cols). Heights are NaN where "
      "unknown. Poses are 4x4 arrays T_<to>_<from>, in metres.";
  m.attr("__version__") = UNDERGROWTH_VERSION_STRING;
  undergrowth::python::register_params(m);
  undergrowth::python::register_estimator(m);
  undergrowth::python::register_dataset(m);
  undergrowth::python::register_speed_limiter(m);
}
