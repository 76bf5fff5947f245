// SPDX-License-Identifier: BSD-3-Clause
#include "memory_estimate.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "undergrowth/ground_grid.hpp"

namespace undergrowth::cli {
namespace {

/// Bytes of a GroundGrid of `cols` x `rows` cells at `p`'s other parameters, as constructed.
double grid_bytes(GroundGridParams p, int cols, int rows) {
  p.cols = cols;
  p.rows = rows;
  p.threads = 1;  // per-thread scratch starts empty: the thread count adds no bytes up front
  const GroundGrid<HeightModel<double>> grid(p);
  return static_cast<double>(grid.memory_bytes());
}

double gigabytes(double bytes) {
  return bytes / 1e9;
}

}  // namespace

MemoryEstimate estimate_run_memory(const GroundGridParams& grid,
                                   const GridGeometry& output,
                                   int pixels_per_cell) {
  grid.validate();
  output.validate();
  if (pixels_per_cell < 1) {
    throw std::invalid_argument("estimate_run_memory: pixels_per_cell must be >= 1, got " +
                                std::to_string(pixels_per_cell));
  }
  // Fixed part (the frame ring, per-row tables) and per-cell part from two small grids.
  constexpr int kSmall = 16;
  constexpr int kLarge = 48;
  const double small = grid_bytes(grid, kSmall, kSmall);
  const double large = grid_bytes(grid, kLarge, kLarge);
  const double per_cell = (large - small) / (kLarge * kLarge - kSmall * kSmall);
  const double fixed = std::max(0.0, small - per_cell * kSmall * kSmall);

  MemoryEstimate e;
  e.window_cols = grid.cols;
  e.window_rows = grid.rows;
  e.window_bytes = fixed + per_cell * static_cast<double>(grid.cols) * grid.rows;
  e.output_cols = output.cols;
  e.output_rows = output.rows;
  const double cells = static_cast<double>(output.cols) * output.rows;
  const double pixels = cells * pixels_per_cell * pixels_per_cell;
  e.output_bytes =
      std::max(kRunBytesPerCell * cells, kWriteBytesPerCell * cells + kImageBytesPerPixel * pixels);
  return e;
}

std::optional<std::uint64_t> parse_mem_available(const std::string& meminfo) {
  std::istringstream in(meminfo);
  std::string line;
  while (std::getline(in, line)) {
    static const std::string kKey = "MemAvailable:";
    if (line.rfind(kKey, 0) != 0) continue;
    std::istringstream fields(line.substr(kKey.size()));
    std::string number;
    std::string unit;
    fields >> number >> unit;
    if (number.empty() || number.find_first_not_of("0123456789") != std::string::npos ||
        unit != "kB") {
      return std::nullopt;
    }
    errno = 0;
    const unsigned long long kb = std::strtoull(number.c_str(), nullptr, 10);
    if (errno != 0 || kb > UINT64_MAX / 1024) return std::nullopt;
    return static_cast<std::uint64_t>(kb) * 1024U;
  }
  return std::nullopt;
}

std::optional<std::uint64_t> memory_available() {
  std::ifstream in("/proc/meminfo");
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return parse_mem_available(text.str());
}

void check_run_memory(const MemoryEstimate& e,
                      std::uint64_t available,
                      const std::string& dataset,
                      const std::string& output_what) {
  const auto have = static_cast<double>(available);
  if (e.total_bytes() <= have) return;
  const double window_cells = static_cast<double>(e.window_cols) * e.window_rows;
  const double output_cells = static_cast<double>(e.output_cols) * e.output_rows;
  const std::string window = fmt::format(
      "the estimator's window, {} x {} = {:.3g} cells, needs {:.2f} GB (lower grid.cols x "
      "grid.rows, or raise grid.resolution, in --config)",
      e.window_cols, e.window_rows, window_cells, gigabytes(e.window_bytes));
  const std::string output =
      fmt::format("the output rasters, {} x {} = {:.3g} cells ({}), need {:.2f} GB", e.output_cols,
                  e.output_rows, output_cells, output_what, gigabytes(e.output_bytes));
  const bool window_first = e.window_bytes >= e.output_bytes;
  throw std::runtime_error(fmt::format(
      "out of memory: the run on {} needs at least {:.2f} GB before its first frame, but only "
      "{:.2f} GB are available (MemAvailable in /proc/meminfo): {}; {}",
      dataset, gigabytes(e.total_bytes()), gigabytes(have), window_first ? window : output,
      window_first ? output : window));
}

}  // namespace undergrowth::cli
