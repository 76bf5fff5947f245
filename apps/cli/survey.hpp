// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The first pass of a world-frame run (pipeline.hpp): where the clouds' points are, and the
/// estimator window that covers a raster of a given size.

#include <cstddef>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "dataset/dataset.hpp"
#include "undergrowth/io/point_file.hpp"

namespace undergrowth::cli {

/// What the first pass over a world-frame dataset's clouds found.
struct Survey {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;  ///< Box of the finite points, world x, y [m].
  std::size_t finite = 0;    ///< Finite points.
  double median_z = 0.0;     ///< Median of their world z, to z_bin [m].
  double z_bin = 0.01;       ///< Resolution of median_z [m]: 1 cm, coarser for huge z ranges.
  std::map<std::size_t, std::string> unreadable;  ///< Frame -> error (--skip-bad-frames).
};

/// Reads every cloud of `dataset` once through `read_cloud(k)` (one in memory at a time): the box
/// of the finite points and the median of their z, from a sparse histogram of 1 cm bins, merged
/// pairwise (bins twice as wide) whenever it holds more than 65536 bins, so its memory stays
/// bounded whatever the data. With `skip_bad`, a frame that fails to read is recorded in
/// Survey::unreadable; otherwise its exception propagates.
Survey survey_clouds(const apps::Dataset& dataset,
                     const std::function<io::PointCloudData(std::size_t)>& read_cloud,
                     bool skip_bad);

/// The estimator's window for a world-frame run: cells of `resolution` covering a raster of
/// `width` x `height` [m] (cols, rows). `what` names the raster in the message.
/// @throws std::runtime_error beyond GroundGridParams' cell-count bound.
std::pair<int, int> survey_window(double width,
                                  double height,
                                  double resolution,
                                  const std::string& what);

}  // namespace undergrowth::cli
