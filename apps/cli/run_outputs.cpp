// SPDX-License-Identifier: BSD-3-Clause
#include "run_outputs.hpp"

#include <algorithm>

#include "dataset/atomic_file.hpp"
#include "dataset/geotiff.hpp"
#include "dataset/image_file.hpp"
#include "dataset/raster.hpp"
#include "render/render.hpp"
#include "run_reports.hpp"
#include "run_summary.hpp"
#include "undergrowth/io/height_model_file.hpp"

namespace undergrowth::cli {

std::vector<std::string> write_run_outputs(const std::filesystem::path& out,
                                           const PipelineResult& result) {
  std::filesystem::create_directories(out);
  std::vector<std::string> written;
  const auto wrote = [&](const char* name) {
    written.emplace_back(name);
  };
  // GeoTIFF: the rasters' geometry is already in the world frame (full precision origin).
  apps::GeoReference geo;
  geo.epsg = result.crs_epsg;
  apps::write_geotiff(out / "ground.tif", result.ground, geo);
  wrote("ground.tif");
  apps::write_geotiff(out / "ground_std.tif", result.ground_std, geo);
  wrote("ground_std.tif");
  apps::write_geotiff(out / "ground_state.tif", result.ground_state, geo);
  wrote("ground_state.tif");
  apps::write_geotiff(out / "baseline_mean.tif", result.baselines.mean, geo);
  wrote("baseline_mean.tif");
  apps::write_geotiff(out / "baseline_median.tif", result.baselines.median, geo);
  wrote("baseline_median.tif");
  apps::write_geotiff(out / "baseline_min.tif", result.baselines.minimum, geo);
  wrote("baseline_min.tif");
  apps::write_grid_yaml(out / "ground.yaml", result.ground.geometry);
  wrote("ground.yaml");
  const render::ColorScale scale =
      render::robust_scale({&result.ground}, 1.0, 99.0, "ground height [m]");
  render::MapStyle style;
  style.title = "Estimated ground height (undergrowth)";
  // 6 px per cell, fewer for large maps: the longer side stays within 4800 px (one pixel per
  // cell beyond), so a large raster costs a bounded image, not gigabytes.
  style.pixels_per_cell =
      std::min(style.pixels_per_cell, render::fit_pixels_per_cell(result.ground.geometry, 4800));
  apps::write_png_atomically(out / "ground.png",
                             render::draw_height_map(result.ground, scale, style));
  wrote("ground.png");
  apps::write_text_atomically(out / "timing.json", timing_json(result.timings));
  wrote("timing.json");
  io::save_height_model(out / "height_model.txt", result.model);
  wrote("height_model.txt");
  if (result.truth) {
    apps::write_text_atomically(out / "metrics.json", metrics_json(result));
    wrote("metrics.json");
  }
  if (!result.vo_poses.empty()) {
    apps::write_tum_poses(out / "poses_vo.txt", result.vo_poses);
    wrote("poses_vo.txt");
  }
  write_run_summary(out, result, written);
  written.emplace_back(kSummaryFile);
  return written;
}

}  // namespace undergrowth::cli
