// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth score-stereo DATASET [--stride N] [--vo-poses FILE] [--vo-frames FIRST LAST]`:
// the image front end against the truth of a dataset written by `simulate --images` (SGBM as
// `run` configures it against disparity_true/; a `run --vo` trajectory against poses_true.txt).

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "adapters/rendered_dataset_score.hpp"
#include "commands.hpp"

namespace undergrowth::cli {

void add_score_stereo_command(CLI::App& app) {
  struct Options {
    std::string dataset;
    std::size_t stride = 1;
    std::string vo_poses;
    std::vector<std::size_t> vo_frames;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "score-stereo",
      "Score SGBM disparity (and a visual-odometry trajectory) on a 'simulate --images' dataset");
  cmd->add_option("dataset", o->dataset, "Dataset folder written by 'simulate --images'")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--stride", o->stride, "Score every N-th frame's disparity")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  cmd->add_option("--vo-poses", o->vo_poses, "TUM trajectory to score (run --vo's poses_vo.txt)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--vo-frames", o->vo_frames, "Score the trajectory over frames FIRST LAST only")
      ->expected(2)
      ->needs("--vo-poses");
  cmd->callback([o]() {
    apps::RenderedScoreOptions options;
    options.stride = o->stride;
    options.vo_poses = o->vo_poses;
    if (o->vo_frames.size() == 2) {
      options.vo_first = o->vo_frames[0];
      options.vo_last = o->vo_frames[1];
    }
    const apps::RenderedScore s = apps::score_rendered_dataset(o->dataset, options);
    fmt::print(
        "{}: {} of {} frames scored, {}x{} px, SGBM d in [{}, {}): density {:.1f} %, "
        "bad (> 3 px) {:.1f} %, median |error| {:.2f} px\n",
        o->dataset, s.disparity.pairs(), s.frames, s.width, s.height, s.min_disparity,
        s.max_disparity, 100.0 * s.disparity.density(), 100.0 * s.disparity.bad3_rate(),
        s.disparity.median_abs_error());
    if (!s.drift) return;
    const apps::OdometryDrift& d = *s.drift;
    fmt::print("VO over {:.1f} m (frames {}-{}): end point {:.2f} % of distance, {:.3f} deg/m; ",
               d.distance, s.drift_first, s.drift_last, 100.0 * d.end_translation,
               d.end_rotation_deg_per_m);
    if (d.segments == 0) {
      fmt::print("no 10 m stretch (the drive is shorter)\n");
    } else {
      fmt::print("over {} 10 m stretches: {:.2f} %, {:.3f} deg/m\n", d.segments,
                 100.0 * d.segment_translation, d.segment_rotation_deg_per_m);
    }
  });
}

}  // namespace undergrowth::cli
