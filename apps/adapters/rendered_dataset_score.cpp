// SPDX-License-Identifier: BSD-3-Clause
#include "adapters/rendered_dataset_score.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "adapters/stereo_calibration.hpp"
#include "adapters/stereo_dataset.hpp"
#include "adapters/stereo_points.hpp"
#include "dataset/dataset.hpp"
#include "dataset/image_file.hpp"

namespace undergrowth::apps {
namespace fs = std::filesystem;

namespace {

std::vector<Eigen::Isometry3d> base_poses(const std::vector<TimedPose>& poses) {
  std::vector<Eigen::Isometry3d> out;
  out.reserve(poses.size());
  for (const TimedPose& p : poses) out.push_back(p.T_world_base);
  return out;
}

}  // namespace

RenderedScore score_rendered_dataset(const fs::path& dir, const RenderedScoreOptions& options) {
  if (options.stride == 0)
    throw std::invalid_argument("score_rendered_dataset: stride must be >= 1");
  DatasetOpenOptions open;
  open.require_poses = false;
  const Dataset dataset = Dataset::open(dir, open);
  if (!dataset.is_stereo() || !dataset.description().sensor.stereo) {
    throw std::runtime_error((dir / "dataset.yaml").string() +
                             ": not a stereo dataset (score-stereo needs the left/ and right/ "
                             "images and disparity_true/ that 'simulate --images' writes)");
  }
  const RectifiedStereo rig = rectified_stereo(*dataset.description().sensor.stereo);
  const StereoParams stereo = stereo_params_for(rig);
  const StereoMatcher matcher(StereoRectifier(rig), stereo);

  RenderedScore score;
  score.frames = dataset.num_frames();
  score.width = rig.width;
  score.height = rig.height;
  score.min_disparity = stereo.sgbm.min_disparity;
  score.max_disparity = stereo.sgbm.min_disparity + stereo.sgbm.num_disparities;
  for (std::size_t k = 0; k < dataset.num_frames(); k += options.stride) {
    const fs::path truth =
        dir / "disparity_true" / (fs::path(dataset.frame_names()[k]).stem().string() + ".tif");
    if (!fs::exists(truth)) {
      throw std::runtime_error(truth.string() +
                               ": missing (the true disparity of a rendered pair; only datasets "
                               "written by 'simulate --images' have it)");
    }
    score.disparity.add(matcher, read_image(truth), read_image(dataset.left_path(k)),
                        read_image(dataset.right_path(k)));
  }

  if (options.vo_poses.empty()) return score;
  const fs::path truth_file = dir / "poses_true.txt";
  if (!fs::exists(truth_file)) {
    throw std::runtime_error(truth_file.string() + ": missing (the true trajectory)");
  }
  const std::vector<TimedPose> truth = read_tum_poses(truth_file);
  const std::vector<TimedPose> vo = read_tum_poses(options.vo_poses);
  if (vo.size() != truth.size()) {
    throw std::runtime_error(options.vo_poses.string() + ": " + std::to_string(vo.size()) +
                             " poses, but " + truth_file.string() + " has " +
                             std::to_string(truth.size()));
  }
  const std::size_t last = std::min(options.vo_last, truth.size() - 1);
  if (options.vo_first >= last) {
    throw std::invalid_argument("score_rendered_dataset: the trajectory range " +
                                std::to_string(options.vo_first) + ".." + std::to_string(last) +
                                " holds fewer than 2 frames");
  }
  const auto b = static_cast<std::ptrdiff_t>(options.vo_first);
  const auto e = static_cast<std::ptrdiff_t>(last) + 1;
  const std::vector<Eigen::Isometry3d> all_truth = base_poses(truth), all_vo = base_poses(vo);
  score.drift = odometry_drift({all_truth.begin() + b, all_truth.begin() + e},
                               {all_vo.begin() + b, all_vo.begin() + e}, options.segment_length);
  score.drift_first = options.vo_first;
  score.drift_last = last;
  return score;
}

}  // namespace undergrowth::apps
