# limiter tests (traversability: curvature speed limits; the simulator's quarter-car).
undergrowth_add_test(limiter_test
  unit/curvature_speed_limiter_test.cpp)

if(UNDERGROWTH_BUILD_APPS)
  # quarter_car.hpp is header-only (Eigen + the core's types): no sim library needed.
  undergrowth_add_test(quarter_car_test
    apps/quarter_car_test.cpp)
  target_include_directories(quarter_car_test PRIVATE "${PROJECT_SOURCE_DIR}/apps")
endif()
