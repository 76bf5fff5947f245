// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Scores the image front end on a dataset written by `undergrowth simulate --images`: the stereo
/// matcher `run` uses against disparity_true/, and optionally a visual-odometry trajectory
/// (`run --vo`'s poses_vo.txt) against poses_true.txt. What `undergrowth score-stereo` prints.

#include <cstddef>
#include <filesystem>
#include <limits>
#include <optional>

#include "adapters/disparity_score.hpp"
#include "adapters/odometry_drift.hpp"

namespace undergrowth::apps {

struct RenderedScoreOptions {
  std::size_t stride = 1;  ///< Score every stride-th frame's disparity; >= 1.
  /// A TUM trajectory of the dataset's frames (poses_vo.txt) to score; empty: none.
  std::filesystem::path vo_poses;
  std::size_t vo_first = 0;  ///< Score the trajectory over frames vo_first..vo_last only.
  std::size_t vo_last = std::numeric_limits<std::size_t>::max();  ///< Inclusive; clipped.
  double segment_length = 10.0;                                   ///< Drift stretches [m].
};

struct RenderedScore {
  std::size_t frames = 0;  ///< Frames in the dataset.
  int width = 0;           ///< Rectified image size [px].
  int height = 0;
  int min_disparity = 0;  ///< SGBM's search [min, max) [px].
  int max_disparity = 0;
  DisparityScore disparity;
  std::optional<OdometryDrift> drift;  ///< Set when options.vo_poses was given.
  std::size_t drift_first = 0;         ///< Frames the drift covers (inclusive).
  std::size_t drift_last = 0;
};

/// @throws std::runtime_error naming the file: not a stereo dataset, a missing or unreadable
/// disparity_true/ image or trajectory, a trajectory whose pose count differs from the truth's;
/// std::invalid_argument on stride 0 or an empty frame range.
RenderedScore score_rendered_dataset(const std::filesystem::path& dataset,
                                     const RenderedScoreOptions& options = {});

}  // namespace undergrowth::apps
