# Core: traits, grid geometry, rolling window, height model, baselines, metrics, global map,
# the wheel-track correction.
undergrowth_add_test(core_test
  unit/point_source_test.cpp
  unit/grid_geometry_test.cpp
  unit/rolling_window_test.cpp
  unit/baselines_test.cpp
  unit/metrics_test.cpp
  unit/global_ground_map_test.cpp
  unit/wheel_track_correction_test.cpp)
