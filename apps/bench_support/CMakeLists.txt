# undergrowth_bench_scenes (header-only, the core alone): the synthetic field and the slow
# reference sampler, one copy shared by `undergrowth bench`, the micro-benchmarks and the tests.
add_library(undergrowth_bench_scenes INTERFACE)
target_include_directories(undergrowth_bench_scenes INTERFACE "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_bench_scenes INTERFACE undergrowth::undergrowth)

# undergrowth_bench_support: what `undergrowth bench` measures (bench_suite.hpp), through
# OnlineGroundEstimator's stage loop (scene_runner.hpp).
if(UNDERGROWTH_BUILD_APPS)
  add_library(undergrowth_bench_support STATIC bench_suite.cpp scene_runner.cpp)
  target_link_libraries(undergrowth_bench_support PUBLIC undergrowth_bench_scenes)
  undergrowth_target_defaults(undergrowth_bench_support)
endif()
