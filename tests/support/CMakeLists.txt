# The one test-support target: header-only helpers shared by the tests and the micro-benchmarks
# (namespace undergrowth::testing; included as "support/<name>.hpp"): a temporary directory, the
# synthetic terrain and drives over it, the reference sampler, GroundGrid helpers, LAS and
# world-survey writers. Helpers that write datasets also need undergrowth_dataset (apps/).
add_library(undergrowth_test_support INTERFACE)
target_include_directories(undergrowth_test_support INTERFACE "${PROJECT_SOURCE_DIR}/tests")
# The synthetic terrain and the reference sampler live in apps/bench_support (one copy, shared
# with `undergrowth bench`); tests/support forwards to them.
target_link_libraries(undergrowth_test_support INTERFACE undergrowth::undergrowth
                      undergrowth_bench_scenes)
