cmake_minimum_required(VERSION 3.16...3.25)
project(undergrowth VERSION 0.1.0 LANGUAGES CXX)

# Top-level build, or pulled in by add_subdirectory/FetchContent?
if(NOT DEFINED UNDERGROWTH_MASTER_PROJECT)
  set(UNDERGROWTH_MASTER_PROJECT OFF)
  if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
    set(UNDERGROWTH_MASTER_PROJECT ON)
  endif()
endif()

option(UNDERGROWTH_BUILD_TESTS "Build the unit tests" ${UNDERGROWTH_MASTER_PROJECT})
option(UNDERGROWTH_BUILD_APPS "Build the CLI, simulator and stereo/VO adapters (OpenCV, fmt, CLI11, yaml-cpp)" ${UNDERGROWTH_MASTER_PROJECT})
option(UNDERGROWTH_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ${UNDERGROWTH_MASTER_PROJECT})
option(UNDERGROWTH_INSTALL "Generate install rules" ${UNDERGROWTH_MASTER_PROJECT})
option(UNDERGROWTH_WERROR "Treat compiler warnings as errors" OFF)
option(UNDERGROWTH_BUILD_HEADER_CHECK "With the tests: compile every public header on its own (tests/CMakeLists.txt)" ON)
option(UNDERGROWTH_BUILD_FUZZERS "Build the libFuzzer harnesses in tests/fuzz (clang only; docs/fuzzing.md)" OFF)
set(UNDERGROWTH_SANITIZE "" CACHE STRING "Sanitizers for our own targets, e.g. 'address,undefined'")

if(UNDERGROWTH_MASTER_PROJECT AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
if(UNDERGROWTH_MASTER_PROJECT)
  # Explicit -std=c++17 (not gnu++17): clang-tidy-14 would otherwise parse as C++14.
  set(CMAKE_CXX_STANDARD 17 CACHE STRING "C++ standard for our own targets (17 or 20)")
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

include(GNUInstallDirs)
include(cmake/UndergrowthCompileOptions.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

configure_file(cmake/version.hpp.in "${PROJECT_BINARY_DIR}/include/undergrowth/version.hpp" @ONLY)

# ---- undergrowth::undergrowth: the core (Eigen + the C++ thread library) ---------------------
# Header-mostly: the templates live in include/undergrowth; the default types (HeightModel<double>,
# its WheelContactModelBuilder, GroundGrid<>, OnlineGroundEstimator<> and its update() for the
# shipped point sources) are compiled here once and declared extern in the headers (unless a user
# defines UNDERGROWTH_HEADER_ONLY); other Model or Source types are instantiated from the headers.
add_library(undergrowth
  src/core/ground_grid.cpp
  src/core/height_model.cpp
  src/core/online_estimator.cpp
  src/core/online_estimator_update.cpp)
add_library(undergrowth::undergrowth ALIAS undergrowth)
set_target_properties(undergrowth PROPERTIES
  EXPORT_NAME undergrowth
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  POSITION_INDEPENDENT_CODE ON)
target_compile_features(undergrowth PUBLIC cxx_std_17)
target_include_directories(undergrowth PUBLIC
  "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
  "$<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(undergrowth PUBLIC Eigen3::Eigen Threads::Threads)
undergrowth_target_defaults(undergrowth)

# ---- undergrowth::io: the few non-template parts (point files, height-model files, atomic output)
add_library(undergrowth_io
  src/io/atomic_file.cpp
  src/io/height_model_file.cpp
  src/io/io_support.cpp
  src/io/las_reader.cpp
  src/io/pcd_reader.cpp
  src/io/ply_reader.cpp
  src/io/point_file.cpp)
add_library(undergrowth::io ALIAS undergrowth_io)
set_target_properties(undergrowth_io PROPERTIES
  EXPORT_NAME io
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  POSITION_INDEPENDENT_CODE ON)
target_link_libraries(undergrowth_io PUBLIC undergrowth::undergrowth)
undergrowth_target_defaults(undergrowth_io)

# The synthetic scenes and reference sampler (tests, micro-benchmarks) and the bench's measurements.
if(UNDERGROWTH_BUILD_APPS OR UNDERGROWTH_BUILD_TESTS OR UNDERGROWTH_BUILD_BENCHMARKS)
  add_subdirectory(apps/bench_support)
endif()
if(UNDERGROWTH_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(UNDERGROWTH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UNDERGROWTH_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---- packaging ------------------------------------------------------------------------------
# Build-tree export: a sibling project can use undergrowth without installing.
export(TARGETS undergrowth undergrowth_io NAMESPACE undergrowth::
       FILE "${PROJECT_BINARY_DIR}/undergrowthTargets.cmake")
include(CMakePackageConfigHelpers)
set(UNDERGROWTH_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/undergrowth"
    CACHE STRING "Install directory for undergrowthConfig.cmake")
configure_package_config_file(cmake/undergrowthConfig.cmake.in
  "${PROJECT_BINARY_DIR}/undergrowthConfig.cmake"
  INSTALL_DESTINATION ${UNDERGROWTH_INSTALL_CMAKEDIR})
# 0.x: minor bumps may break the API, so only same-minor is compatible.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/undergrowthConfigVersion.cmake"
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMinorVersion)

if(UNDERGROWTH_INSTALL)
  install(TARGETS undergrowth undergrowth_io EXPORT undergrowthTargets
    ARCHIVE  DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
    LIBRARY  DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
    RUNTIME  DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT dev
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY include/ "${PROJECT_BINARY_DIR}/include/"
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev
          FILES_MATCHING PATTERN "*.hpp")
  install(EXPORT undergrowthTargets NAMESPACE undergrowth:: DESTINATION ${UNDERGROWTH_INSTALL_CMAKEDIR}
          COMPONENT dev)
  install(FILES "${PROJECT_BINARY_DIR}/undergrowthConfig.cmake"
                "${PROJECT_BINARY_DIR}/undergrowthConfigVersion.cmake"
          DESTINATION ${UNDERGROWTH_INSTALL_CMAKEDIR} COMPONENT dev)
  install(DIRECTORY docs DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT dev)  # README.md links docs/
  install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT dev)
  include(cmake/UndergrowthPackaging.cmake)  # Debian packages (scripts/package.sh)
endif()
if(UNDERGROWTH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
