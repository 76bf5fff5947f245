// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The memory `undergrowth run` needs before its first frame, checked against the memory the
/// machine has available, so that a run too large for the machine stops at once with a message
/// naming what is too big, instead of failing in an allocation (or being killed) hours later.
///
/// The estimate covers what the run allocates up front, cell by cell: the estimator's window
/// (measured: the bytes of two small GroundGrids built with the run's parameters, extrapolated
/// linearly in cells) and the output rasters at their peak (the painted maps, the baselines'
/// per-cell lists and maps; or, while writing, the maps and ground.png's pixels). It leaves out
/// what grows
/// with the data (the histograms' entries, the baselines' 4 bytes per observed point, the tracked
/// wheel-contact points), so it is a lower bound: a run needs at least this much.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "undergrowth/global_ground_map.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/ground_grid_params.hpp"

namespace undergrowth::cli {

/// Bytes per output cell held at the end of the run, when the most coexist: the painted height,
/// std, support (float) and state (byte) maps with the global map's visit sums
/// (GlobalGroundMap::fusion_bytes_per_cell()), the baselines' per-cell lists (an empty
/// std::vector<float> each) and their mean, median, minimum and count maps (float).
inline constexpr double kRunBytesPerCell =
    3 * 4 + 1 + static_cast<double>(GlobalGroundMap::fusion_bytes_per_cell()) +
    static_cast<double>(sizeof(std::vector<float>)) + 4 * 4;
/// Bytes per output cell held while the outputs are written (the baselines' lists are gone): the
/// ground, std and four baseline maps (float).
inline constexpr double kWriteBytesPerCell = 6 * 4;
/// Bytes per ground.png pixel, drawn while the outputs are written: the BGR image and its
/// encoded copy (at most about one byte a pixel).
inline constexpr double kImageBytesPerPixel = 4.0;

struct MemoryEstimate {
  int window_cols = 0;        ///< Estimator window, cells along x (grid.cols).
  int window_rows = 0;        ///< ... along y (grid.rows).
  double window_bytes = 0.0;  ///< The estimator's window as constructed [bytes].
  int output_cols = 0;        ///< Output raster, cells along x.
  int output_rows = 0;        ///< ... along y.
  /// The output rasters [bytes]: the larger of cells x kRunBytesPerCell (at the end of the run)
  /// and cells x kWriteBytesPerCell + ground.png's pixels x kImageBytesPerPixel (while writing).
  double output_bytes = 0.0;

  [[nodiscard]] double total_bytes() const { return window_bytes + output_bytes; }
};

/// The estimate for an estimator window of `grid` (its cols x rows, at its other parameters)
/// and an output raster of `output`'s geometry, ground.png drawn at `pixels_per_cell`.
/// @throws std::invalid_argument for invalid parameters or geometry.
[[nodiscard]] MemoryEstimate estimate_run_memory(const GroundGridParams& grid,
                                                 const GridGeometry& output,
                                                 int pixels_per_cell);

/// The value of the `MemAvailable:` line of /proc/meminfo's text, in bytes (the file says kB);
/// empty when there is no such line or it does not parse.
[[nodiscard]] std::optional<std::uint64_t> parse_mem_available(const std::string& meminfo);

/// MemAvailable from /proc/meminfo (Linux) in bytes; empty when it cannot be read.
[[nodiscard]] std::optional<std::uint64_t> memory_available();

/// @throws std::runtime_error when `estimate` needs more than `available` bytes: "out of
/// memory: ..." naming `dataset`, the window's and the output raster's sizes (cells and GB), the
/// GB available, and the keys that shrink each (grid.cols x grid.rows; grid.resolution, or
/// `output_what`, what sets the output raster, e.g. the ground truth's raster).
void check_run_memory(const MemoryEstimate& estimate,
                      std::uint64_t available,
                      const std::string& dataset,
                      const std::string& output_what);

}  // namespace undergrowth::cli
