// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Rasters on disk (docs/dataset-format.md, "Raster convention"): float32 single-channel TIFF, NaN
/// = unknown, row r of the image = grid row r (y grows with the row index, x with the column), and
/// the geometry (origin, resolution) kept beside it in YAML: `origin: [x0, y0]`, `resolution`,
/// `rows`, `cols` -- the same keys as dataset.yaml's ground_truth block. Category layers (the
/// cell states, ground_state.tif) are 8-bit unsigned single-channel TIFFs of the same layout.

#include <cstdint>
#include <filesystem>

#include <Eigen/Core>

#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"

namespace undergrowth::apps {

/// Writes `grid` as a float32 single-channel TIFF, atomically, NaN preserved.
/// @throws std::invalid_argument for an empty grid; std::runtime_error naming `file`.
void write_raster_tif(const std::filesystem::path& file, const Grid<float>& grid);

/// Writes `grid` as an 8-bit unsigned single-channel TIFF (row r = grid row r), atomically.
/// @throws std::invalid_argument for an empty grid; std::runtime_error naming `file`.
void write_raster_tif(const std::filesystem::path& file, const Grid<std::uint8_t>& grid);

/// Reads a float32 single-channel TIFF as a grid with the given geometry (rows and cols from the
/// image). @throws std::runtime_error naming `file`: missing, unreadable, or not single-channel
/// float32 (the message says what it is, e.g. "3-channel 8-bit unsigned").
Grid<float> read_raster_tif(const std::filesystem::path& file,
                            const Eigen::Vector2d& origin,
                            double resolution);

/// Reads an 8-bit unsigned single-channel TIFF as a grid with the given geometry (rows and cols
/// from the image). @throws std::runtime_error naming `file`, as read_raster_tif().
Grid<std::uint8_t> read_raster_u8_tif(const std::filesystem::path& file,
                                      const Eigen::Vector2d& origin,
                                      double resolution);

/// Writes `origin: [x0, y0]`, `resolution`, `rows`, `cols` (full double precision), atomically.
void write_grid_yaml(const std::filesystem::path& file, const GridGeometry& geometry);

/// Reads what write_grid_yaml() writes. @throws std::runtime_error naming the file and the key.
GridGeometry read_grid_yaml(const std::filesystem::path& file);

}  // namespace undergrowth::apps
