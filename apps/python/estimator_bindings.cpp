// SPDX-License-Identifier: BSD-3-Clause
// OnlineGroundEstimator, its grid geometry and its learned HeightModel. update() reads numpy
// points in place through StridedPointView and releases the GIL while it works.

#include <string>
#include <utility>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.hpp"
#include "undergrowth/global_ground_map.hpp"
#include "undergrowth/io/height_model_file.hpp"
#include "undergrowth/online_estimator.hpp"

namespace undergrowth::python {
namespace {

using Estimator = OnlineGroundEstimator<>;
using Model = HeightModel<double>;

py::dict result_dict(const UpdateResult& r) {
  py::dict d;
  d["points"] = r.stats.points;
  d["used"] = r.stats.used;
  d["non_finite"] = r.stats.non_finite;
  d["outside_window"] = r.stats.outside_window;
  d["contact_samples"] = r.stats.contact_samples;
  d["model_construction_ms"] = r.model_construction_ms;
  d["histogram_ms"] = r.histogram_ms;
  d["initialisation_ms"] = r.initialisation_ms;
  d["resampling_ms"] = r.resampling_ms;
  d["other_ms"] = r.other_ms;
  d["total_ms"] = r.total_ms;
  return d;
}

py::array_t<double> vector_to_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

void register_estimator(py::module_& m) {
  py::class_<GridGeometry>(m, "GridGeometry", R"doc(
Where a grid lies: origin (world x, y of the outer corner of cell [0, 0]) [m], resolution
(cell side) [m], rows (along y) and cols (along x). Cell [r, c] covers
x in origin[0] + [c, c + 1) * resolution and y in origin[1] + [r, r + 1) * resolution.)doc")
      .def(py::init([](std::pair<double, double> origin, double resolution, int rows, int cols) {
             GridGeometry g;
             g.origin = Position2(origin.first, origin.second);
             g.resolution = resolution;
             g.rows = rows;
             g.cols = cols;
             g.validate();
             return g;
           }),
           py::arg("origin"), py::arg("resolution"), py::arg("rows"), py::arg("cols"))
      .def_property_readonly(
          "origin",
          [](const GridGeometry& g) { return py::make_tuple(g.origin.x(), g.origin.y()); })
      .def_readonly("resolution", &GridGeometry::resolution)
      .def_readonly("rows", &GridGeometry::rows)
      .def_readonly("cols", &GridGeometry::cols)
      .def("__repr__", [](const GridGeometry& g) {
        return "GridGeometry(origin=(" + std::to_string(g.origin.x()) + ", " +
               std::to_string(g.origin.y()) + "), resolution=" + std::to_string(g.resolution) +
               ", rows=" + std::to_string(g.rows) + ", cols=" + std::to_string(g.cols) + ")";
      });

  py::class_<Model>(m, "HeightModel", R"doc(
The learned distribution of observed heights above the true ground (paper 3.1): a histogram
over height offsets, learned from the points the wheels drive over.)doc")
      .def_property_readonly(
          "counts", [](const Model& h) { return vector_to_array(h.counts()); },
          "Histogram counts per bin (a copy)")
      .def_property_readonly(
          "bin_centers",
          [](const Model& h) {
            std::vector<double> c(h.num_bins());
            for (std::size_t b = 0; b < c.size(); ++b) c[b] = h.bin_center(b);
            return vector_to_array(c);
          },
          "Height above the ground of each bin's centre [m]")
      .def_property_readonly("bin_size", &Model::bin_size, "[m]")
      .def_property_readonly("sample_weight", &Model::sample_weight,
                             "Weight of the wheel-contact samples learned so far")
      .def(
          "save",
          [](const Model& h, const std::filesystem::path& file) { io::save_height_model(file, h); },
          py::arg("file"), "Writes the model file `run --warm-start` reads (atomically).")
      .def_static(
          "load",
          [](const std::filesystem::path& file) { return io::load_height_model<double>(file); },
          py::arg("file"), "Reads a model file; RuntimeError naming the file when it is bad.");

  py::class_<Estimator>(m, "OnlineGroundEstimator", R"doc(
The online ground estimator (paper 3): per frame, it learns the height model from the points
under the wheels and re-estimates the ground in a window that follows the vehicle.

OnlineGroundEstimator(vehicle, params=EstimatorParams(), warm_start=None)
  warm_start: a HeightModel to start from (e.g. HeightModel.load(file)).

Not thread-safe: use one estimator from one thread at a time (update() releases the GIL, so
other Python threads keep running meanwhile).)doc")
      .def(py::init([](const VehicleGeometry& vehicle, const EstimatorParams& params,
                       const std::optional<Model>& warm_start) {
             return warm_start ? Estimator(vehicle, params, *warm_start)
                               : Estimator(vehicle, params);
           }),
           py::arg("vehicle"), py::arg_v("params", EstimatorParams{}, "EstimatorParams()"),
           py::arg("warm_start") = py::none())
      .def(
          "update",
          [](Estimator& e, const py::array& points, const py::array& T_world_sensor,
             const py::array& T_world_base, double time) {
            const StridedPointView view = point_view(points);
            const Pose3 ws = pose_from_array(T_world_sensor, "T_world_sensor");
            const Pose3 wb = pose_from_array(T_world_base, "T_world_base");
            UpdateResult r;
            {
              py::gil_scoped_release release;
              r = e.update(view, ws, wb, time);
            }
            return result_dict(r);
          },
          py::arg("points"), py::arg("T_world_sensor"), py::arg("T_world_base"), py::arg("time"),
          R"doc(
One frame. points: in the SENSOR frame [m], an (N, 3) float32/float64 array (any row stride) or
a 1-D structured array with float32 or float64 fields x, y, z among others (a PointCloud2 as
numpy); read in place, not copied. T_world_sensor, T_world_base: 4x4 poses at the frame's time
[s], which must not go backwards. Returns the update's account (points used, outside the window,
non-finite) and stage timings [ms]. Raises ValueError naming the argument on bad shapes, dtypes,
non-finite or non-rigid poses (nothing changes then).)doc")
      .def(
          "update_world",
          [](Estimator& e, const py::array& points, const py::array& T_world_base, double time) {
            const StridedPointView view = point_view(points);
            const Pose3 wb = pose_from_array(T_world_base, "T_world_base");
            UpdateResult r;
            {
              py::gil_scoped_release release;
              r = e.update_world(view, wb, time);
            }
            return result_dict(r);
          },
          py::arg("points"), py::arg("T_world_base"), py::arg("time"),
          "update() for points already in the WORLD frame.")
      .def(
          "height", [](const Estimator& e) { return grid_to_array(e.height()); },
          "Ground height [m] per cell of the window, (rows, cols) float32; NaN = unknown.")
      .def(
          "height_std", [](const Estimator& e) { return grid_to_array(e.height_std()); },
          "Std of the height samples [m] per cell, (rows, cols) float32; NaN = unknown.")
      .def(
          "state", [](const Estimator& e) { return grid_to_array(e.cell_states()); },
          "Cell states, (rows, cols) uint8: 0 unknown, 1 measured, 2 bridged, 3 frozen.")
      .def(
          "observation_count",
          [](const Estimator& e) { return grid_to_array(e.observation_count()); },
          "Points binned per cell, (rows, cols) float32.")
      .def(
          "geometry", [](const Estimator& e) { return e.grid().geometry(); },
          "The window's GridGeometry (it moves with the vehicle).")
      .def_property_readonly("model", &Estimator::model, "The learned HeightModel (a copy).")
      .def_property_readonly("frames", &Estimator::frames, "Updates so far.");

  py::class_<GlobalGroundMap>(m, "GlobalGroundMap", R"doc(
A fixed world-frame raster that collects the estimator's moving window (what `undergrowth run`
writes as ground.tif): GlobalGroundMap(geometry), then paint(estimator) after each update. A map
cell fuses every visit of the window (each stay of the cell in it): the mean of the visits'
heights weighted by their observation counts, the std of that mean (with the share of error the
visits have in common, learned from how far they land from each other), the sum of the counts,
the state of the visit with the most observations.)doc")
      .def(py::init<const GridGeometry&>(), py::arg("geometry"))
      .def(
          "paint", [](GlobalGroundMap& g, const Estimator& e) { g.paint(e); }, py::arg("estimator"),
          "Paints the estimator's current window into the map.")
      .def(
          "height", [](const GlobalGroundMap& g) { return grid_to_array(g.height()); },
          "(rows, cols) float32 [m]; NaN where never painted.")
      .def(
          "height_std",
          [](GlobalGroundMap& g) {
            g.settle();
            return grid_to_array(g.height_std());
          },
          "(rows, cols) float32 [m]; NaN where never painted (settled: with the shared error "
          "learned so far).")
      .def(
          "state", [](const GlobalGroundMap& g) { return grid_to_array(g.state()); },
          "(rows, cols) uint8 cell states (0 unknown, 1 measured, 2 bridged, 3 frozen).")
      .def(
          "observation_count",
          [](const GlobalGroundMap& g) { return grid_to_array(g.observation_count()); },
          "(rows, cols) float32 observations behind each painted value.")
      .def_property_readonly("geometry", &GlobalGroundMap::geometry);
}

}  // namespace undergrowth::python
