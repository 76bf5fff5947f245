// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The stereo front end of `undergrowth run` for dataset folders of sensor type `stereo`
/// (docs/dataset-format.md: rectified left/ and right/ images, the `stereo` block): each frame's
/// images become points in the sensor (left camera) frame and, when the dataset has no poses,
/// visual odometry supplies T_world_base.

#include <cstddef>
#include <optional>

#include <Eigen/Geometry>

#include "adapters/stereo_calibration.hpp"
#include "adapters/stereo_points.hpp"
#include "adapters/visual_odometry.hpp"
#include "dataset/dataset.hpp"

namespace undergrowth::apps {

/// StereoParams whose SGBM search covers depths [min_depth, max_depth] [m] for `rig`
/// (d = fx * baseline / z), other fields at their defaults. For the design rig (600 px, 0.75 m)
/// and the default depths this gives the SgbmParams defaults (disparities [16, 240)). The search
/// is clipped to the image width.
/// @throws std::invalid_argument unless 0 < min_depth < max_depth.
StereoParams stereo_params_for(const RectifiedStereo& rig,
                               double min_depth = 1.875,
                               double max_depth = 28.0);

/// Drops points far below the vehicle's wheel plane (the base frame's z = 0 plane, z up): a
/// point is dropped when z_base < -(margin + tan(max_grade_deg) * horizontal distance from the
/// base origin). The vehicle stands on the terrain it sees ahead, so the ground within stereo
/// range does not fall away from the wheel plane by more than a steep grade; a stereo point
/// below that bound lies under opaque ground, i.e. a wrong match (too small a disparity).
/// Measured on rendered stubble (200-frame drive): SGBM matched near-field soil at 2.3 m
/// (true disparity 200 px) to 56 px, points 4 m under the ground, a -3.9 m pit in the map;
/// the bound removes those and no point within 0.1 m of the true ground.
struct BelowGroundFilter {
  double margin = 0.5;          ///< Allowance at the vehicle for ruts, furrows, roll [m]. >= 0.
  double max_grade_deg = 15.0;  ///< Steepest drop relative to the wheel plane [deg]; in (0, 90).
  bool enabled = true;

  /// @throws std::invalid_argument naming the offending field.
  void validate() const;
};

/// One frame of the front end.
struct StereoFrame {
  StereoPoints stereo;  ///< Points in the SENSOR (left camera) frame, disparity, rectified image.
  /// Base pose: the dataset's pose when it has poses.txt, else visual odometry's
  /// (T_world_base0 * T_base_sensor * T_cam0_camk * T_base_sensor^-1).
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::optional<VoFrame> vo;            ///< Set when visual odometry ran on this frame.
  std::size_t points_below_ground = 0;  ///< Points BelowGroundFilter dropped.
};

/// Reads frame k's left/ and right/ images and computes its points (and pose). Holds a reference
/// to the dataset, which must outlive it. Not thread-safe.
class StereoFrontEnd {
 public:
  /// `use_vo`: estimate poses by visual odometry (required when the dataset has no poses;
  /// optional otherwise, e.g. to compare against poses.txt). T_world_base0 is VO's pose of
  /// frame 0: the dataset's first pose when it has poses, else `T_world_base0`.
  /// @throws std::invalid_argument for a points dataset, bad params, or no poses without VO.
  StereoFrontEnd(const Dataset& dataset,
                 const StereoParams& params,
                 const VoParams& vo_params = {},
                 bool use_vo = false,
                 const Eigen::Isometry3d& T_world_base0 = Eigen::Isometry3d::Identity(),
                 const BelowGroundFilter& below_ground = {});

  /// Processes frame k: points (BelowGroundFilter applied; the disparity the VO reads is not
  /// filtered) and pose. With VO, frames must come in order 0, 1, 2, ... (skipping a frame that
  /// failed to load is allowed: VO then treats the gap as motion between the frames it saw).
  /// @throws std::runtime_error naming the image file when it cannot be read or does not fit
  /// the calibration; std::out_of_range for k past the last frame; std::logic_error for a k
  /// not after the last one processed when VO runs.
  StereoFrame process(std::size_t k);

  [[nodiscard]] const StereoMatcher& matcher() const noexcept { return matcher_; }
  /// The visual odometry (its frames, fallback count); nullopt without VO.
  [[nodiscard]] const std::optional<StereoVisualOdometry>& vo() const noexcept { return vo_; }

 private:
  const Dataset& dataset_;
  StereoMatcher matcher_;
  std::optional<StereoVisualOdometry> vo_;
  Eigen::Isometry3d T_base_sensor_;
  Eigen::Isometry3d T_world_base0_;
  BelowGroundFilter below_ground_;
  std::optional<std::size_t> last_vo_frame_;
};

}  // namespace undergrowth::apps
