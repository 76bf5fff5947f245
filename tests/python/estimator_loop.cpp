// SPDX-License-Identifier: BSD-3-Clause
// The C++ reference for the Python tests: OnlineGroundEstimator over every frame of a dataset, as
// the Python loop does it (points in the sensor frame as read, T_world_sensor = T_world_base *
// T_base_sensor, the pose's time), then the window's height and std written as
//   int32 rows, int32 cols, float32 height[rows * cols], float32 std[rows * cols]
// (row-major, row 0 at min y). Usage: estimator_loop DATASET CONFIG.yaml OUT.bin
// The frames are read first; stdout gets the wall time of the update loop alone
// ("update_loop_ms <ms>"), which scripts/python_speed.py compares with the Python loop.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <exception>
#include <fstream>
#include <vector>

#include "config.hpp"
#include "dataset/dataset.hpp"
#include "undergrowth/online_estimator.hpp"
#include "undergrowth/traits/eigen.hpp"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: estimator_loop DATASET CONFIG.yaml OUT.bin\n");
    return 2;
  }
  try {
    using undergrowth::apps::Dataset;
    const Dataset ds = Dataset::open(argv[1]);
    const undergrowth::EstimatorParams params = undergrowth::cli::read_estimator_config(argv[2]);
    undergrowth::OnlineGroundEstimator<> estimator(ds.description().vehicle, params);
    std::vector<undergrowth::io::PointCloudData> clouds;
    for (std::size_t k = 0; k < ds.num_frames(); ++k) clouds.push_back(ds.load_cloud(k));
    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpu_start = std::clock();
    for (std::size_t k = 0; k < ds.num_frames(); ++k) {
      const undergrowth::apps::TimedPose& pose = ds.poses()[k];
      estimator.update(clouds[k].points, pose.T_world_base * ds.description().sensor.T_base_sensor,
                       pose.T_world_base, pose.timestamp);
    }
    const std::chrono::duration<double, std::milli> loop = std::chrono::steady_clock::now() - start;
    const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - cpu_start) /
                          static_cast<double>(CLOCKS_PER_SEC);
    // Process CPU time (all threads): with threads 1, the loop's work, little disturbed by load.
    std::printf("update_loop_cpu_ms %.3f\n", cpu_ms);
    std::printf("update_loop_ms %.3f\n", loop.count());
    const undergrowth::Grid<float> h = estimator.height(), s = estimator.height_std();
    std::ofstream out(argv[3], std::ios::binary);
    const std::int32_t dims[2] = {h.rows(), h.cols()};
    out.write(reinterpret_cast<const char*>(dims), sizeof dims);
    out.write(reinterpret_cast<const char*>(h.data.data()),
              static_cast<std::streamsize>(h.data.size() * sizeof(float)));
    out.write(reinterpret_cast<const char*>(s.data.data()),
              static_cast<std::streamsize>(s.data.size() * sizeof(float)));
    return out ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "estimator_loop: %s\n", e.what());
    return 1;
  }
}
