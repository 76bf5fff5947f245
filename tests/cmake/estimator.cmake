# Model construction and the online estimator: height model, wheel-contact model builder,
# OnlineGroundEstimator.
undergrowth_add_test(model_test
  unit/height_model_test.cpp
  unit/wheel_contact_model_builder_test.cpp
  unit/online_estimator_test.cpp)
# GroundGrid (the façade) and its parts: the conditional (Eq. 1-4), the histograms, the cell
# states and bounds, the sampler, and the detail layer (random streams, filters, threads).
undergrowth_add_test(ground_grid_test
  unit/ground_grid_test.cpp
  unit/ground_conditional_test.cpp
  unit/cell_histograms_test.cpp
  unit/cell_states_test.cpp
  unit/ground_sampler_test.cpp
  unit/detail_test.cpp)

# README.md's estimator snippet, compiled and run on a flat field: its #include lines and its
# statements are pasted into tests/unit/readme_snippet.cpp.in. A README without the snippet is a
# configure error, so the README cannot drift from the API unnoticed.
file(READ "${PROJECT_SOURCE_DIR}/README.md" readme)
string(FIND "${readme}" "```cpp\n#include <undergrowth/online_estimator.hpp>" snippet_at)
if(snippet_at EQUAL -1)
  message(FATAL_ERROR "README.md: the estimator snippet (a cpp block starting with "
                      "#include <undergrowth/online_estimator.hpp>) is missing")
endif()
math(EXPR snippet_at "${snippet_at} + 7")
string(SUBSTRING "${readme}" ${snippet_at} -1 snippet)
string(FIND "${snippet}" "```" snippet_end)
string(SUBSTRING "${snippet}" 0 ${snippet_end} snippet)
string(REGEX MATCHALL "#include <[^>\n]+>" README_SNIPPET_INCLUDES "${snippet}")
list(JOIN README_SNIPPET_INCLUDES "\n" README_SNIPPET_INCLUDES)
string(REGEX REPLACE "#include <[^>\n]+>\n?" "" README_SNIPPET_BODY "${snippet}")
configure_file(unit/readme_snippet.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp" @ONLY)
add_executable(readme_snippet_test "${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp")
target_link_libraries(readme_snippet_test PRIVATE undergrowth::undergrowth)
undergrowth_target_defaults(readme_snippet_test)
add_test(NAME readme.estimator_snippet COMMAND readme_snippet_test)
