# libFuzzer harnesses (docs/fuzzing.md): one executable fuzz_<h> per tests/fuzz/<h>.cpp, with its
# seed corpus in corpus/<h>/ and its dictionary in <h>.dict. clang only.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "UNDERGROWTH_BUILD_FUZZERS needs clang (libFuzzer); the C++ compiler is "
                      "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}. Configure with "
                      "-DCMAKE_CXX_COMPILER=clang++-14, or set UNDERGROWTH_BUILD_FUZZERS=OFF.")
endif()
if(NOT UNDERGROWTH_BUILD_APPS)
  message(FATAL_ERROR "UNDERGROWTH_BUILD_FUZZERS needs UNDERGROWTH_BUILD_APPS=ON (the dataset, "
                      "raster, image and --config readers live in apps/)")
endif()

# Coverage feedback from inside the readers: instrument the libraries that hold them. The
# instrumentation's callbacks come with the sanitizer runtimes, so every executable linking these
# libraries must link a sanitizer (UNDERGROWTH_SANITIZE), as .ci/run's build/asan does.
if(NOT UNDERGROWTH_SANITIZE MATCHES "address")
  message(FATAL_ERROR "UNDERGROWTH_BUILD_FUZZERS needs UNDERGROWTH_SANITIZE to include 'address' "
                      "(e.g. -DUNDERGROWTH_SANITIZE=address,undefined)")
endif()
foreach(lib undergrowth_io undergrowth_dataset undergrowth_cli_config)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

set(UNDERGROWTH_FUZZERS ply pcd kitti xyz las tum dataset_yaml config raster image)
foreach(h IN LISTS UNDERGROWTH_FUZZERS)
  add_executable(fuzz_${h} ${h}.cpp)
  target_include_directories(fuzz_${h} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(fuzz_${h} PRIVATE undergrowth::undergrowth undergrowth::io
                                          undergrowth_dataset undergrowth_cli_config)
  undergrowth_target_defaults(fuzz_${h})
  target_compile_options(fuzz_${h} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer,address,undefined)
  # ctest replays the seed corpus once (each file, no fuzzing); scripts/fuzz.sh fuzzes.
  file(GLOB seeds CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h}/*")
  add_test(NAME fuzz.${h}.seeds COMMAND fuzz_${h} ${seeds})
endforeach()
add_custom_target(fuzzers)
list(TRANSFORM UNDERGROWTH_FUZZERS PREPEND fuzz_ OUTPUT_VARIABLE fuzz_targets)
add_dependencies(fuzzers ${fuzz_targets})
