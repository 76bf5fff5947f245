find_package(Catch2 2.13 REQUIRED)
include(Catch)

# Catch2 v2's implementation is compiled exactly once, here. Debian's prebuilt
# Catch2WithMain lacks benchmarking support, so we build our own main.
add_library(undergrowth_test_main STATIC main.cpp)
target_link_libraries(undergrowth_test_main PUBLIC Catch2::Catch2)
target_compile_definitions(undergrowth_test_main PUBLIC CATCH_CONFIG_ENABLE_BENCHMARKING)
target_compile_features(undergrowth_test_main PUBLIC cxx_std_17)

# The helpers every test may use (tests/support, "support/<name>.hpp").
if(NOT TARGET undergrowth_test_support)
  add_subdirectory(support)
endif()

# undergrowth_add_test(<name> <sources>...): one executable per area; each TEST_CASE becomes its
# own ctest entry "<name>.<test case name>". Tests run from the source root (to open data/...).
# "-w NoTests": an entry whose name matches no test case fails instead of passing empty (a ';'
# in a test case's name splits it in ctest's list, so such names are not allowed).
function(undergrowth_add_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE undergrowth::undergrowth undergrowth_test_support
                        undergrowth_test_main)
  undergrowth_target_defaults(${name})
  catch_discover_tests(${name}
    TEST_PREFIX "${name}."
    EXTRA_ARGS -w NoTests
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
    PROPERTIES ENVIRONMENT "UNDERGROWTH_BUILD_DIR=${PROJECT_BINARY_DIR}")
endfunction()

# One fragment per area (a missing fragment is a configure error).
include(cmake/core.cmake)
include(cmake/io.cmake)
include(cmake/estimator.cmake)
include(cmake/limiter.cmake)
if(UNDERGROWTH_BUILD_APPS)
  foreach(area apps sim render adapters bench)
    include(cmake/${area}.cmake)
  endforeach()
  if(UNDERGROWTH_BUILD_PYTHON)
    include(cmake/python.cmake)
  endif()
  if(UNDERGROWTH_BUILD_ROS)
    include(cmake/ros.cmake)
    if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/cmake/ros_node.cmake")
      include(cmake/ros_node.cmake)
    endif()
  endif()
endif()

# Every public header must compile on its own, and twice in one binary (a header function
# missing `inline` then fails to link with "multiple definition").
# (UNDERGROWTH_BUILD_HEADER_CHECK: 74 translation units; CI checks them once, with gcc.)
if(UNDERGROWTH_BUILD_HEADER_CHECK)
  file(GLOB_RECURSE UNDERGROWTH_PUBLIC_HEADERS CONFIGURE_DEPENDS
       RELATIVE "${PROJECT_SOURCE_DIR}/include" "${PROJECT_SOURCE_DIR}/include/undergrowth/*.hpp")
  list(FILTER UNDERGROWTH_PUBLIC_HEADERS EXCLUDE REGEX "traits/opencv\\.hpp$")  # needs OpenCV
  set(header_tus "")
  foreach(header IN LISTS UNDERGROWTH_PUBLIC_HEADERS)
    string(MAKE_C_IDENTIFIER "${header}" tu_name)
    foreach(copy a b)
      set(tu "${CMAKE_CURRENT_BINARY_DIR}/headers/${tu_name}_${copy}.cpp")
      file(CONFIGURE OUTPUT "${tu}" CONTENT "#include \"${header}\"\n#include \"${header}\"\n")
      list(APPEND header_tus "${tu}")
    endforeach()
  endforeach()
  file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/headers/main.cpp"
       CONTENT "int main() { return 0; }\n")
  add_executable(undergrowth_header_check ${header_tus} "${CMAKE_CURRENT_BINARY_DIR}/headers/main.cpp")
  target_link_libraries(undergrowth_header_check PRIVATE undergrowth::undergrowth undergrowth::io)
  undergrowth_target_defaults(undergrowth_header_check)
  add_test(NAME headers.self_contained COMMAND undergrowth_header_check)
endif()

# Consumer test: configure, build and run a small outside project against the build tree's
# undergrowthConfig.cmake.
set(consumer_options "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
    "-Dundergrowth_DIR=${PROJECT_BINARY_DIR}" "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}")
if(UNDERGROWTH_SANITIZE)
  # undergrowth_io is compiled with the sanitizers here, so the consumer must link their runtimes.
  list(APPEND consumer_options "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${UNDERGROWTH_SANITIZE}")
endif()
add_test(NAME package.find_package
  COMMAND "${CMAKE_CTEST_COMMAND}" --build-and-test
          "${CMAKE_CURRENT_SOURCE_DIR}/package" "${CMAKE_CURRENT_BINARY_DIR}/package"
          --build-generator "${CMAKE_GENERATOR}"
          --build-options ${consumer_options}
          --test-command consumer)

if(UNDERGROWTH_BUILD_APPS)
  include(cmake/drive.cmake)
  include(cmake/evaluate.cmake)
endif()
