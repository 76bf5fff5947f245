# Google Benchmark micro-benchmarks of the sampler's kernels (owner: sampler). Run
# build/<dir>/bench/undergrowth_micro_bench; skipped when the library is not installed.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "undergrowth: Google Benchmark not found, micro-benchmarks skipped")
  return()
endif()
add_executable(undergrowth_micro_bench micro_benchmarks.cpp)
if(NOT TARGET undergrowth_test_support)  # the tests may be off
  add_subdirectory("${PROJECT_SOURCE_DIR}/tests/support" "${PROJECT_BINARY_DIR}/tests/support")
endif()
target_link_libraries(undergrowth_micro_bench PRIVATE undergrowth::undergrowth undergrowth_test_support
                      benchmark::benchmark)
undergrowth_target_defaults(undergrowth_micro_bench)
