// SPDX-License-Identifier: BSD-3-Clause
// `run`'s memory limits: the memory estimate (apps/cli/memory_estimate) against the bytes a
// window really holds and a run's measured peak, MemAvailable parsing, the check's message and
// its place before the first frame, and ground.png drawn at a fitted scale for a large raster.

#include "memory_estimate.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "dataset/dataset.hpp"
#include "dataset/raster.hpp"
#include "pipeline.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/ground_grid.hpp"

namespace fs = std::filesystem;
namespace apps = undergrowth::apps;
namespace cli = undergrowth::cli;
using undergrowth::GridGeometry;

namespace {

const fs::path kTiny = "data/tiny_stubble";

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A "VmXXX:" line of /proc/self/status in bytes (0 when unreadable).
double status_bytes(const std::string& key) {
  const std::string text = read_text("/proc/self/status");
  const std::size_t at = text.find(key + ":");
  if (at == std::string::npos) return 0.0;
  return 1024.0 * std::stod(text.substr(at + key.size() + 1));
}

/// ground.png's width and height, from its IHDR chunk.
std::pair<std::uint32_t, std::uint32_t> png_size(const fs::path& file) {
  const std::string b = read_text(file);
  REQUIRE(b.size() >= 24);
  REQUIRE(b.compare(12, 4, "IHDR") == 0);
  const auto be32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = (v << 8U) | static_cast<unsigned char>(b[at + i]);
    return v;
  };
  return {be32(16), be32(20)};
}

GridGeometry geometry(int cols, int rows, double resolution = 0.1) {
  GridGeometry g;
  g.cols = cols;
  g.rows = rows;
  g.resolution = resolution;
  return g;
}

}  // namespace

TEST_CASE("MemAvailable is read from /proc/meminfo's text in bytes", "[limits][memory]") {
  CHECK(cli::parse_mem_available("MemTotal:       24000000 kB\nMemFree:  100 kB\n"
                                 "MemAvailable:   21893972 kB\nBuffers: 5 kB\n") ==
        std::optional<std::uint64_t>(21893972ULL * 1024));
  CHECK_FALSE(cli::parse_mem_available("MemTotal: 24000000 kB\nMemFree: 100 kB\n"));
  CHECK_FALSE(cli::parse_mem_available("MemAvailable: lots kB\n"));
  CHECK_FALSE(cli::parse_mem_available("MemAvailable: 12 MB\n"));
  CHECK_FALSE(cli::parse_mem_available("MemAvailable: 99999999999999999999999 kB\n"));
  // On Linux the real file parses (elsewhere the check is skipped).
  if (fs::exists("/proc/meminfo")) {
    const std::optional<std::uint64_t> now = cli::memory_available();
    REQUIRE(now);
    CHECK(*now > 0);
  }
}

TEST_CASE("The window estimate matches a GroundGrid of that size", "[limits][memory]") {
  undergrowth::GroundGridParams p;
  p.cols = 1000;
  p.rows = 800;
  const cli::MemoryEstimate e = cli::estimate_run_memory(p, geometry(10, 10), 6);
  const double rss_before = status_bytes("VmRSS");
  const undergrowth::GroundGrid<undergrowth::HeightModel<double>> grid(p);
  const double rss_growth = status_bytes("VmRSS") - rss_before;
  const auto held = static_cast<double>(grid.memory_bytes());
  INFO("estimate " << e.window_bytes << " B (" << e.window_bytes / 8e5 << " B a cell), grid "
                   << held << " B, RSS growth " << rss_growth << " B");
  // Extrapolated from two small grids: the same bytes as the grid's own count, to 1 %.
  CHECK(e.window_bytes == Approx(held).epsilon(0.01));
  // ... and what the process really took for it, within a factor of 1.5 either way.
  if (rss_before > 0.0) {
    CHECK(rss_growth > e.window_bytes / 1.5);
    CHECK(rss_growth < e.window_bytes * 1.5);
  }
}

TEST_CASE("The output estimate counts the rasters' bytes per cell and ground.png's pixels",
          "[limits][memory]") {
  undergrowth::GroundGridParams p;
  const cli::MemoryEstimate e = cli::estimate_run_memory(p, geometry(2000, 1000), 2);
  CHECK(e.output_cols == 2000);
  CHECK(e.output_rows == 1000);
  // 53 bytes a cell at the end of the run and the global map's visit sums (more than 24 + 4 px
  // x 4 bytes while writing).
  const double run_bytes =
      53.0 + static_cast<double>(undergrowth::GlobalGroundMap::fusion_bytes_per_cell());
  CHECK(cli::kRunBytesPerCell == run_bytes);
  CHECK(e.output_bytes == Approx(2e6 * run_bytes));
  // At 12 px a cell ground.png dominates: 24 + 144 px x 4 bytes a cell.
  const cli::MemoryEstimate e12 = cli::estimate_run_memory(p, geometry(2000, 1000), 12);
  CHECK(e12.output_bytes == Approx(2e6 * (24.0 + 144 * 4.0)));
  CHECK(e.total_bytes() == Approx(e.window_bytes + e.output_bytes));
  CHECK_THROWS_AS(cli::estimate_run_memory(p, geometry(-1, 3), 2), std::invalid_argument);
  p.cols = 0;
  CHECK_THROWS_AS(cli::estimate_run_memory(p, geometry(10, 10), 2), std::invalid_argument);
}

TEST_CASE("The memory check names what is too big, the sizes and the keys", "[limits][memory]") {
  undergrowth::GroundGridParams p;
  p.cols = 6000;
  p.rows = 6000;
  const cli::MemoryEstimate e = cli::estimate_run_memory(p, geometry(100, 100), 6);
  CHECK_NOTHROW(cli::check_run_memory(e, static_cast<std::uint64_t>(e.total_bytes()) + 1, "DS",
                                      "the ground truth's raster"));
  try {
    cli::check_run_memory(e, 2'000'000'000ULL, "data/x", "the ground truth's raster");
    FAIL("no exception");
  } catch (const std::runtime_error& error) {
    const std::string m = error.what();
    INFO(m);
    CHECK(m.rfind("out of memory: the run on data/x needs at least ", 0) == 0);
    CHECK(m.find("only 2.00 GB are available (MemAvailable") != std::string::npos);
    // The window is the larger part, so it comes first: its cells, its GB, its keys.
    CHECK(m.find("the estimator's window, 6000 x 6000 = 3.6e+07 cells, needs") <
          m.find("the output rasters, 100 x 100 = 1e+04 cells (the ground truth's raster)"));
    CHECK(m.find("grid.cols x grid.rows") != std::string::npos);
    CHECK(m.find("grid.resolution") != std::string::npos);
  }
}

TEST_CASE("run stops before its first frame when the estimate exceeds the memory available",
          "[limits][memory][pipeline]") {
  const apps::Dataset tiny = apps::Dataset::open(kTiny);
  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  std::size_t frames_read = 0;
  options.read_cloud = [&](const apps::Dataset& d, std::size_t k) {
    ++frames_read;
    return d.load_cloud(k);
  };
  options.memory_available = 1'000'000;  // 1 MB
  try {
    (void)cli::run_pipeline(tiny, options);
    FAIL("no exception");
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    INFO(m);
    CHECK(m.rfind("out of memory: the run on " + kTiny.string() + " needs at least ", 0) == 0);
    CHECK(m.find("only 0.00 GB are available") != std::string::npos);
    // tiny_stubble's truth is 100 x 100 cells; the default window 100 x 100 too.
    CHECK(m.find("the output rasters, 100 x 100 = 1e+04 cells (the ground truth's raster: crop "
                 "it, or coarsen its resolution)") != std::string::npos);
    CHECK(m.find("the estimator's window, 100 x 100 = 1e+04 cells") != std::string::npos);
  }
  CHECK(frames_read == 0);
  // With enough memory the same run goes through.
  options.memory_available = 8'000'000'000ULL;
  const cli::PipelineResult r = cli::run_pipeline(tiny, options);
  CHECK(frames_read == 20);
  CHECK(r.frames == 20);
}

TEST_CASE("A 2000 x 2000-cell truth gives a ground.png within 4800 px, in the estimated memory",
          "[limits][memory][pipeline]") {
  // tiny_stubble with a ground truth of 2000 x 2000 cells at 0.1 m (200 m x 200 m around its
  // drive): a plane at the tiny truth's mean height.
  const undergrowth::testing::TempDir tmp;
  const fs::path dir = tmp / "big_truth";
  fs::copy(kTiny, dir, fs::copy_options::recursive);
  apps::DatasetDescription d = apps::read_dataset_yaml(dir / "dataset.yaml");
  const undergrowth::Grid<float> small = apps::read_raster_tif(
      dir / d.ground_truth->file, d.ground_truth->origin, d.ground_truth->resolution);
  double sum = 0.0;
  for (const float v : small.data) sum += static_cast<double>(v);
  GridGeometry g = geometry(2000, 2000);
  g.origin = Eigen::Vector2d(-95.0, -95.0);
  const undergrowth::Grid<float> big(
      g, static_cast<float>(sum / static_cast<double>(small.data.size())));
  d.ground_truth->origin = g.origin;
  apps::write_raster_tif(dir / d.ground_truth->file, big);
  apps::write_dataset_yaml(dir / "dataset.yaml", d);

  cli::PipelineOptions options;
  options.params.grid.seed = 3;
  // The estimate the run checks: the default window and the 2000 x 2000 raster at 2 px a cell.
  const cli::MemoryEstimate e = cli::estimate_run_memory(options.params.grid, g, 2);
  // Peak resident memory of the run and its outputs, from a reset high-water mark (Linux 4.0+).
  std::ofstream reset("/proc/self/clear_refs");
  reset << "5" << std::flush;
  const double rss_before = status_bytes("VmRSS");
  const bool peak_reset = reset.good() && rss_before > 0.0 &&
                          status_bytes("VmHWM") < 1.05 * rss_before + 4e6;  // it did reset
  const cli::PipelineResult r = cli::run_pipeline(apps::Dataset::open(dir), options);
  const fs::path out = tmp / "out";
  cli::write_run_outputs(out, r);
  const double peak_growth = status_bytes("VmHWM") - rss_before;

  CHECK(r.ground.geometry.cols == 2000);
  CHECK(r.ground.geometry.rows == 2000);
  const auto [width, height] = png_size(out / "ground.png");
  INFO("ground.png " << width << " x " << height << " px");
  CHECK(width <= 4800U);
  CHECK(height <= 4800U);
  CHECK(width >= 4000U);  // 2 px a cell: the map itself is 4000 px wide
  INFO("estimate " << e.total_bytes() / 1e6 << " MB, measured peak growth " << peak_growth / 1e6
                   << " MB");
  if (peak_reset) {
    // A lower bound by design (the data's share is left out), but most of the peak here
    // (gcc 12 Release: 214 MB estimated, 268-304 MB measured).
    CHECK(peak_growth > e.total_bytes());
    if (!kAddressSanitizer) {  // its quarantine keeps up to 256 MB of freed memory resident
      CHECK(peak_growth < 2.0 * e.total_bytes());
    }
  }
}
