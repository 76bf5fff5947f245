// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/raster.hpp"

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "dataset/atomic_file.hpp"
#include "dataset/image_file.hpp"
#include "dataset/yaml_support.hpp"

namespace undergrowth::apps {

namespace {

/// The image header over `grid`'s row-major storage (image row r = grid row r), after checking
/// that the grid can be written. imencode only reads it.
template <typename T>
cv::Mat raster_image(const std::filesystem::path& file, const Grid<T>& grid, int type) {
  grid.geometry.validate();
  if (grid.rows() == 0 || grid.cols() == 0) {
    throw std::invalid_argument(file.string() + ": cannot write an empty raster (" +
                                std::to_string(grid.rows()) + " x " + std::to_string(grid.cols()) +
                                ")");
  }
  if (grid.data.size() != grid.geometry.size()) {
    throw std::invalid_argument(file.string() + ": grid data size does not match its geometry");
  }
  return cv::Mat(grid.rows(), grid.cols(), type, const_cast<T*>(grid.data.data()));
}

/// Reads a single-channel TIFF of OpenCV type `type` (`what` names it in the message) into a
/// grid with the given geometry.
template <typename T>
Grid<T> read_raster(const std::filesystem::path& file,
                    const Eigen::Vector2d& origin,
                    double resolution,
                    int type,
                    const char* what) {
  const cv::Mat image = read_image(file, cv::IMREAD_UNCHANGED, kTiffImage);
  if (image.type() != type) {
    throw std::runtime_error(file.string() + ": expected a single-channel " + what +
                             " raster, got " + describe_mat_type(image.type()));
  }
  GridGeometry geometry;
  geometry.origin = origin;
  geometry.resolution = resolution;
  geometry.rows = image.rows;
  geometry.cols = image.cols;
  try {
    geometry.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  Grid<T> grid(geometry);
  for (int r = 0; r < image.rows; ++r) {
    std::memcpy(&grid(r, 0), image.ptr<T>(r), sizeof(T) * static_cast<std::size_t>(image.cols));
  }
  return grid;
}

}  // namespace

void write_raster_tif(const std::filesystem::path& file, const Grid<float>& grid) {
  write_image_atomically(file, raster_image(file, grid, CV_32FC1), ".tif");
}

void write_raster_tif(const std::filesystem::path& file, const Grid<std::uint8_t>& grid) {
  write_image_atomically(file, raster_image(file, grid, CV_8UC1), ".tif");
}

Grid<float> read_raster_tif(const std::filesystem::path& file,
                            const Eigen::Vector2d& origin,
                            double resolution) {
  return read_raster<float>(file, origin, resolution, CV_32FC1, "32-bit float");
}

Grid<std::uint8_t> read_raster_u8_tif(const std::filesystem::path& file,
                                      const Eigen::Vector2d& origin,
                                      double resolution) {
  return read_raster<std::uint8_t>(file, origin, resolution, CV_8UC1, "8-bit unsigned");
}

void write_grid_yaml(const std::filesystem::path& file, const GridGeometry& geometry) {
  geometry.validate();
  const std::string text = "origin: [" + yaml_number(geometry.origin.x()) + ", " +
                           yaml_number(geometry.origin.y()) +
                           "]\nresolution: " + yaml_number(geometry.resolution) +
                           "\nrows: " + std::to_string(geometry.rows) +
                           "\ncols: " + std::to_string(geometry.cols) + "\n";
  write_text_atomically(file, text);
}

GridGeometry read_grid_yaml(const std::filesystem::path& file) {
  const YamlDocument doc(file);
  const YAML::Node& root = doc.root();
  GridGeometry geometry;
  geometry.origin = doc.vector2(doc.require(root, "origin", ""), "origin");
  geometry.resolution = doc.positive_number(doc.require(root, "resolution", ""), "resolution");
  geometry.rows = doc.non_negative_int(doc.require(root, "rows", ""), "rows");
  geometry.cols = doc.non_negative_int(doc.require(root, "cols", ""), "cols");
  return geometry;
}

}  // namespace undergrowth::apps
