// SPDX-License-Identifier: BSD-3-Clause
// The dataset folder reader (docs/dataset-format.md), the per-cell baselines and the metrics,
// so that a notebook can do what `undergrowth run` does.

#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.hpp"
#include "dataset/dataset.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::python {
namespace {

py::dict frame_dict(const apps::Dataset& d, std::size_t k) {
  if (k >= d.num_frames())
    throw py::index_error("Dataset: frame " + std::to_string(k) + " of " +
                          std::to_string(d.num_frames()));
  if (d.is_stereo()) {
    throw std::invalid_argument(d.root().string() +
                                ": a stereo dataset; its frames are image pairs (left/, right/), "
                                "which this module does not match");
  }
  const io::PointCloudData cloud = d.load_cloud(k);
  py::array_t<float> points({static_cast<py::ssize_t>(cloud.points.size()), py::ssize_t{3}});
  auto w = points.mutable_unchecked<2>();
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    for (int j = 0; j < 3; ++j) w(static_cast<py::ssize_t>(i), j) = cloud.points[i][j];
  }
  py::dict f;
  f["points"] = points;
  f["origin"] = py::make_tuple(cloud.origin.x(), cloud.origin.y(), cloud.origin.z());
  f["dropped_non_finite"] = cloud.dropped_non_finite;
  if (!d.is_world_frame()) {
    const apps::TimedPose& p = d.poses()[k];
    f["time"] = p.timestamp;
    f["T_world_base"] = pose_to_array(p.T_world_base);
    f["T_world_sensor"] = pose_to_array(p.T_world_base * d.description().sensor.T_base_sensor);
  }
  return f;
}

std::vector<bool> mask_from(const py::array& a, std::size_t size) {
  const py::array_t<bool, py::array::forcecast | py::array::c_style> m(a);
  if (static_cast<std::size_t>(m.size()) != size) {
    throw std::invalid_argument("mask: expected " + std::to_string(size) + " cells, got " +
                                std::to_string(m.size()));
  }
  return std::vector<bool>(m.data(), m.data() + m.size());
}

std::vector<float> values_of(const py::array& a) {
  const py::array_t<float, py::array::forcecast | py::array::c_style> m(a);
  return std::vector<float>(m.data(), m.data() + m.size());
}

}  // namespace

void register_dataset(py::module_& m) {
  py::class_<apps::Dataset>(m, "Dataset", R"doc(
A dataset folder (docs/dataset-format.md): dataset.yaml, poses.txt, clouds/ and an optional
ground_truth.tif. Dataset(path) reads and checks the description and the poses (RuntimeError
naming the file on bad input); frames are read when asked for.

len(ds) frames; ds[k] is a dict: points ((N, 3) float32, the cloud's frame: sensor, or world for
a world-frame survey, minus origin), origin (added to every point, zero except for LAS),
time [s], T_world_base and T_world_sensor (4x4; absent for a world-frame survey).)doc")
      .def(py::init([](const std::filesystem::path& path) { return apps::Dataset::open(path); }),
           py::arg("path"))
      .def("__len__", &apps::Dataset::num_frames)
      .def("__getitem__", &frame_dict, py::arg("k"))
      .def_property_readonly(
          "vehicle", [](const apps::Dataset& d) { return d.description().vehicle; },
          "The VehicleGeometry of dataset.yaml.")
      .def_property_readonly(
          "T_base_sensor",
          [](const apps::Dataset& d) {
            return pose_to_array(d.description().sensor.T_base_sensor);
          },
          "Sensor frame -> base frame, 4x4.")
      .def_property_readonly("is_world_frame", &apps::Dataset::is_world_frame)
      .def_property_readonly("root", &apps::Dataset::root)
      .def(
          "ground_truth",
          [](const apps::Dataset& d) -> py::object {
            const std::optional<Grid<float>> truth = d.load_ground_truth();
            if (!truth) return py::none();
            return py::make_tuple(grid_to_array(*truth), truth->geometry);
          },
          "(heights (rows, cols) float32 with NaN = unknown, GridGeometry), or None.");

  py::class_<BaselineAccumulator>(m, "BaselineAccumulator", R"doc(
The per-cell baselines of the paper's Table 1 (mean, median, minimum of the observed heights) on
a fixed world-frame grid. insert() takes WORLD-frame points (an (N, 3) array or a structured
array with x, y, z); maps() returns a dict of (rows, cols) float32 arrays: mean, median,
minimum, the low quantiles q10 and q25 (NaN = no observation) and count.)doc")
      .def(py::init<const GridGeometry&>(), py::arg("geometry"))
      .def(
          "insert",
          [](BaselineAccumulator& b, const py::array& points) {
            return b.insert(point_view(points));
          },
          py::arg("points"), "Adds points; returns how many fell inside the grid.")
      .def("maps", [](const BaselineAccumulator& b) {
        const BaselineMaps maps = b.maps();
        py::dict d;
        d["mean"] = grid_to_array(maps.mean);
        d["median"] = grid_to_array(maps.median);
        d["minimum"] = grid_to_array(maps.minimum);
        d["q10"] = grid_to_array(maps.q10);
        d["q25"] = grid_to_array(maps.q25);
        d["count"] = grid_to_array(maps.count);
        return d;
      });

  m.def(
      "common_cells",
      [](const py::array& truth, const std::vector<py::array>& maps) {
        // The library's common_cells() on grids of the truth's shape (the geometry is irrelevant).
        const py::buffer_info info = truth.request();
        if (info.ndim != 2) throw std::invalid_argument("common_cells: truth must be 2-D");
        GridGeometry g;
        g.rows = static_cast<int>(info.shape[0]);
        g.cols = static_cast<int>(info.shape[1]);
        Grid<float> t(g);
        t.data = values_of(truth);
        std::vector<Grid<float>> grids(maps.size(), Grid<float>(g));
        std::vector<const Grid<float>*> pointers;
        for (std::size_t k = 0; k < maps.size(); ++k) {
          grids[k].data = values_of(maps[k]);
          pointers.push_back(&grids[k]);
        }
        const std::vector<bool> mask = common_cells(t, pointers);
        py::array_t<bool> out({info.shape[0], info.shape[1]});
        std::copy(mask.begin(), mask.end(), out.mutable_data());
        return out;
      },
      py::arg("truth"), py::arg("maps"),
      "The common cell set of the evaluation protocol: cells where the truth and every map are "
      "finite (a bool array of the truth's shape).");
  m.def(
      "error_metrics",
      [](const py::array& estimate, const py::array& truth, const py::array& mask) {
        const std::vector<float> e = values_of(estimate), t = values_of(truth);
        const ErrorMetrics r = error_metrics(e, t, mask_from(mask, t.size()));
        py::dict d;
        d["mean_error"] = r.mean_error;
        d["rmse"] = r.rmse;
        d["p95_abs_error"] = r.p95_abs_error;
        d["cells"] = r.cells;
        return d;
      },
      py::arg("estimate"), py::arg("truth"), py::arg("mask"),
      "ME, RMSE and P95 of |estimate - truth| [m] over the cells where mask is true (every "
      "masked cell must be finite in both: ValueError otherwise).");
}

}  // namespace undergrowth::python
