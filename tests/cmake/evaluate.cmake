# `undergrowth evaluate` (apps/experiments/evaluate.*): the statistics and the quantile baselines
# (unit tests), and the command's --quick matrix, whose JSON the [quick_json] test case checks.
add_executable(evaluate_test apps/evaluate_test.cpp)
target_include_directories(evaluate_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(evaluate_test PRIVATE undergrowth_evaluate undergrowth::undergrowth
                      undergrowth_test_support undergrowth_test_main yaml-cpp)
undergrowth_target_defaults(evaluate_test)

set(evaluate_json "${CMAKE_CURRENT_BINARY_DIR}/evaluate/quick.json")
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/evaluate")
# About 15 s on 2 cores (2 scenarios x 2 seeds x 64 frames, each run twice).
add_test(NAME evaluate.cli_quick
         COMMAND undergrowth_cli evaluate --quick --json "${evaluate_json}"
         WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
# Label slow: the sanitizer build (-O0) runs it in more than 2 minutes; the Release build runs it.
set_tests_properties(evaluate.cli_quick PROPERTIES FIXTURES_SETUP evaluate_quick TIMEOUT 120
                     LABELS slow)
undergrowth_cli_test(evaluate_rejects_an_unknown_scenario 1
  ARGS evaluate --scenarios stubble,meadow --seeds 1
  STDERR "evaluate: unknown scenario 'meadow' \\(known: stubble, bare")
undergrowth_cli_test(evaluate_rejects_a_scenario_listed_twice 1
  ARGS evaluate --scenarios lawn,stubble,lawn --seeds 1
  STDERR "evaluate: scenario 'lawn' is listed more than once in --scenarios")

catch_discover_tests(evaluate_test
  TEST_SPEC "~[quick_json]"
  TEST_PREFIX "evaluate_test."
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
catch_discover_tests(evaluate_test
  TEST_SPEC "[quick_json]"
  TEST_PREFIX "evaluate_test."
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  PROPERTIES ENVIRONMENT "UNDERGROWTH_EVALUATE_JSON=${evaluate_json}"
             FIXTURES_REQUIRED evaluate_quick LABELS slow)
