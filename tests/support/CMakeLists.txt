# The one test-support target: header-only helpers shared by the tests and the micro-benchmarks
# (namespace undergrowth::testing; included as "support/<name>.hpp"): a temporary directory, the
# synthetic terrain and drives over it, the reference sampler, GroundGrid helpers, LAS and
# world-survey writers. Helpers that write datasets also need undergrowth_dataset (apps/).
add_library(undergrowth_test_support INTERFACE)
target_include_directories(undergrowth_test_support INTERFACE "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(undergrowth_test_support INTERFACE undergrowth::undergrowth)
