// SPDX-License-Identifier: BSD-3-Clause
// EstimatorParams from a dict or YAML text (through the --config reader: one field list, one
// parser), VehicleGeometry and example_vehicle().

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "config.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::python {
namespace {

// A Python scalar as a YAML flow scalar. Strings are double-quoted with escapes, so a value
// never turns into YAML syntax.
std::string yaml_scalar(const py::handle& v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
  if (py::isinstance<py::float_>(v)) {
    const double d = v.cast<double>();
    if (std::isnan(d)) return ".nan";
    if (std::isinf(d)) return d > 0 ? ".inf" : "-.inf";
    return py::repr(v).cast<std::string>();
  }
  if (py::isinstance<py::str>(v)) {
    std::string out = "\"";
    for (const char c : v.cast<std::string>()) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out + "\"";
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out = "[";
    bool first = true;
    for (const py::handle& item : v) {
      out += (first ? "" : ", ") + yaml_scalar(item, key);
      first = false;
    }
    return out + "]";
  }
  throw std::invalid_argument("config: " + key + ": unsupported value type " +
                              py::str(py::type::of(v)).cast<std::string>());
}

// A nested dict as the YAML mapping --config reads (sections as nested dicts).
void dict_to_yaml(const py::dict& d,
                  const std::string& indent,
                  const std::string& path,
                  std::ostringstream& out) {
  for (const auto& [k, v] : d) {
    if (!py::isinstance<py::str>(k)) {
      throw std::invalid_argument("config: keys must be strings, got " +
                                  py::repr(k).cast<std::string>());
    }
    const std::string key = k.cast<std::string>();
    const std::string full = path.empty() ? key : path + "." + key;
    if (py::isinstance<py::dict>(v)) {
      out << indent << '"' << key << "\":\n";
      dict_to_yaml(v.cast<py::dict>(), indent + "  ", full, out);
    } else {
      out << indent << '"' << key << "\": " << yaml_scalar(v, full) << "\n";
    }
  }
}

}  // namespace

std::string config_text(const py::object& config, const char* what) {
  if (config.is_none()) return "";
  if (py::isinstance<py::str>(config)) return config.cast<std::string>();
  if (py::isinstance<py::dict>(config)) {
    std::ostringstream yaml;
    dict_to_yaml(config.cast<py::dict>(), "", "", yaml);
    return yaml.str();
  }
  throw std::invalid_argument(std::string(what) + ": config must be a dict, a YAML string or None");
}

namespace {

EstimatorParams params_from(const py::object& config) {
  return cli::read_run_config_text(config_text(config, "EstimatorParams"), "config").estimator;
}

VehicleGeometry vehicle_from(const py::object& wheels,
                             double wheel_width,
                             double contact_length,
                             double contact_height) {
  const py::array_t<double, py::array::forcecast> w(wheels);
  if (w.ndim() != 2 || w.shape(1) != 2) {
    throw std::invalid_argument(
        "VehicleGeometry: wheels must be a (K, 2) array of base-frame x, y");
  }
  VehicleGeometry v;
  v.wheels.clear();
  const auto r = w.unchecked<2>();
  for (py::ssize_t i = 0; i < w.shape(0); ++i) v.wheels.emplace_back(r(i, 0), r(i, 1));
  v.wheel_width = wheel_width;
  v.contact_length = contact_length;
  v.contact_height = contact_height;
  v.validate();
  return v;
}

}  // namespace

void register_params(py::module_& m) {
  py::class_<EstimatorParams>(m, "EstimatorParams", R"doc(
The estimator's parameters: every key of `undergrowth run --config FILE`, nested like that file
(top-level keys, and the sections `model`, `builder` and `grid`); docs/config.md lists them all.

EstimatorParams()                     the defaults
EstimatorParams({"grid": {"sigma_g": 0.05}, "seed": 3})
EstimatorParams("grid:\n  sigma_g: 0.05\n")   YAML text, as in a --config file

Unknown keys, wrong types and values out of range raise RuntimeError naming the key.
The `stereo` section of a --config file is accepted and ignored here (it configures `run`'s
image front end).)doc")
      .def(py::init(&params_from), py::arg("config") = py::none())
      .def(
          "yaml", [](const EstimatorParams& p) { return cli::estimator_config_yaml(p); },
          "The parameters as YAML that EstimatorParams() and --config read back.")
      .def("__repr__", [](const EstimatorParams& p) {
        return "EstimatorParams(\"\"\"\n" + cli::estimator_config_yaml(p) + "\"\"\")";
      });

  py::class_<VehicleGeometry>(m, "VehicleGeometry", R"doc(
Where the vehicle's wheels touch the ground, in the base frame (x forward, y left, z up) [m].

VehicleGeometry(wheels, wheel_width=0.25, contact_length=0.15, contact_height=0.0)
  wheels: (K, 2) array-like of each wheel's contact point x, y
  contact_height: base-frame z of the wheels' contact plane (-0.3 for a base 0.3 m up)
Raises ValueError on empty or non-finite wheels and non-positive sizes.)doc")
      .def(py::init(&vehicle_from), py::arg("wheels"), py::arg("wheel_width") = 0.25,
           py::arg("contact_length") = 0.15, py::arg("contact_height") = 0.0)
      .def_property_readonly(
          "wheels",
          [](const VehicleGeometry& v) {
            py::array_t<double> out({static_cast<py::ssize_t>(v.wheels.size()), py::ssize_t{2}});
            auto w = out.mutable_unchecked<2>();
            for (std::size_t i = 0; i < v.wheels.size(); ++i) {
              const auto k = static_cast<py::ssize_t>(i);
              w(k, 0) = v.wheels[i].x();
              w(k, 1) = v.wheels[i].y();
            }
            return out;
          },
          "(K, 2) array of the wheels' contact points [m]")
      .def_readonly("wheel_width", &VehicleGeometry::wheel_width, "[m]")
      .def_readonly("contact_length", &VehicleGeometry::contact_length, "[m]")
      .def_readonly("contact_height", &VehicleGeometry::contact_height, "[m]")
      .def("__repr__", [](const VehicleGeometry& v) {
        return "VehicleGeometry(" + std::to_string(v.wheels.size()) +
               " wheels, wheel_width=" + std::to_string(v.wheel_width) +
               ", contact_length=" + std::to_string(v.contact_length) +
               ", contact_height=" + std::to_string(v.contact_height) + ")";
      });

  m.def("example_vehicle", &example_vehicle,
        "The dataset format's example vehicle: four wheels, 1.9 m wheelbase, 1.24 m track, base "
        "origin on the rear axle.");
}

}  // namespace undergrowth::python
