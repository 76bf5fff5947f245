// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A run's frames (pipeline.hpp, "Frames"): the local frame it works in and the output raster,
/// chosen before any frame is estimated.

#include <cmath>
#include <cstddef>
#include <functional>
#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dataset/dataset.hpp"
#include "local_frame.hpp"
#include "survey.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/io/point_file.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/vehicle.hpp"

namespace undergrowth::cli {

/// Where a run works and what it outputs.
struct RunFrame {
  LocalFrame frame;        ///< The local frame.
  GridGeometry out_local;  ///< The output raster, in the local frame.
  Survey survey;           ///< World-frame datasets: the first pass over the clouds; else empty.
};

/// The local frame and the output raster of a run over `dataset` (pipeline.hpp): x, y at the
/// truth's origin, else at the first pose (so a shifted copy of a dataset is the same run), z at
/// the first pose's contact plane (the ground under the wheels) on the bin lattice. World-frame
/// clouds: x, y at the truth's origin, else at the points' box's corner on the resolution
/// lattice; z at the points' median z on the bin lattice (after a survey pass through
/// `read_cloud`, skipping unreadable frames with `skip_bad`). The raster: the truth's, else the
/// survey's box, else the union of the estimator's windows along the poses
/// (GlobalGroundMap::covering_windows), else (visual odometry) a 100 m square around the start.
/// @throws std::runtime_error naming the dataset when no frame is readable, the clouds hold no
/// finite point, or the raster would be too large.
RunFrame plan_run_frame(const apps::Dataset& dataset,
                        const std::optional<Grid<float>>& truth,
                        const EstimatorParams& params,
                        const VehicleGeometry& vehicle,
                        const std::function<io::PointCloudData(std::size_t)>& read_cloud,
                        bool skip_bad);

}  // namespace undergrowth::cli
