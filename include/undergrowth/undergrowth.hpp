// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The whole core (Eigen only): point-source traits, grids, the height model and its
/// wheel-contact builder, the ground grid, the online estimator, the global map, the speed
/// limiter, baselines and metrics. The point-file readers (undergrowth::io) and the OpenCV adaptor
/// (traits/opencv.hpp) are separate.

#include "undergrowth/baselines.hpp"
#include "undergrowth/curvature_speed_limiter.hpp"
#include "undergrowth/global_ground_map.hpp"
#include "undergrowth/grid/grid.hpp"
#include "undergrowth/grid/grid_geometry.hpp"
#include "undergrowth/grid/rolling_window.hpp"
#include "undergrowth/ground_conditional.hpp"
#include "undergrowth/ground_grid.hpp"
#include "undergrowth/ground_grid_params.hpp"
#include "undergrowth/ground_state.hpp"
#include "undergrowth/height_model.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/height_field.hpp"
#include "undergrowth/traits/point_source.hpp"
#include "undergrowth/traits/strided.hpp"
#include "undergrowth/types.hpp"
#include "undergrowth/vehicle.hpp"
#include "undergrowth/wheel_contact_model_builder.hpp"
#include "undergrowth/wheel_paths.hpp"
#include "undergrowth/wheel_track_correction.hpp"
