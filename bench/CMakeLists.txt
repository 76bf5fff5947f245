# Google Benchmark micro-benchmarks of the sampler's kernels (owner: sampler). Run
# build/<dir>/bench/undergrowth_micro_bench; skipped when the library is not installed.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "undergrowth: Google Benchmark not found, micro-benchmarks skipped")
  return()
endif()
add_executable(undergrowth_micro_bench micro_benchmarks.cpp)
target_link_libraries(undergrowth_micro_bench PRIVATE undergrowth_bench_scenes benchmark::benchmark)
undergrowth_target_defaults(undergrowth_micro_bench)
