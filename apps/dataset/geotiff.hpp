// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Georeferenced rasters: the float32 / uint8 single-channel TIFF layout of raster.hpp (row r of
/// the file = grid row r, row 0 at the minimum y) with GeoTIFF tags a GIS reads (libtiff +
/// libgeotiff):
/// - ModelTransformationTag mapping pixel corner (col i, row j) to world
///   (x0 + i * resolution, y0 + j * resolution): positive y spacing, since our row 0 is the
///   minimum y (a tie point + pixel scale would state the opposite and show the map flipped);
/// - GTRasterTypeGeoKey = PixelIsArea; with an EPSG code, GTModelTypeGeoKey = Projected and
///   ProjectedCSTypeGeoKey = the code; without one, only the transformation (the local frame);
/// - GDAL_NODATA = "nan" for float rasters.
/// The files stay readable by read_raster_tif() and by any TIFF reader.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "undergrowth/grid/grid.hpp"

namespace undergrowth::apps {

/// Where a grid lies in the georeferenced frame.
struct GeoReference {
  /// Added to the grid's own origin: world x, y of the grid's frame origin [m] (a run's local
  /// frame origin; zero when the grid is already in world coordinates).
  Eigen::Vector2d frame_origin = Eigen::Vector2d::Zero();
  /// EPSG code of a projected CRS (e.g. 32632, UTM 32N); none: no CRS keys.
  std::optional<int> epsg;
};

/// Parses "EPSG:<code>" (case-insensitive prefix), code 1024..32766 (GeoTIFF's range for EPSG
/// projected CRS codes). @throws std::invalid_argument naming `what` and the accepted form.
int parse_epsg(const std::string& text, const std::string& what);

/// Writes `grid` as a georeferenced float32 TIFF, atomically. @throws std::runtime_error naming
/// `file`; std::invalid_argument for an empty grid or a size mismatch.
void write_geotiff(const std::filesystem::path& file,
                   const Grid<float>& grid,
                   const GeoReference& geo);

/// The same for an 8-bit unsigned raster (cell states).
void write_geotiff(const std::filesystem::path& file,
                   const Grid<std::uint8_t>& grid,
                   const GeoReference& geo);

}  // namespace undergrowth::apps
