cmake_minimum_required(VERSION 3.16)
project(undergrowth_consumer LANGUAGES CXX)
find_package(undergrowth 0.1 REQUIRED)

# The README's estimator snippet, compiled as the README shows it: its #include lines go to the
# top of consumer.cpp, the rest into a function body.
set(readme "${CMAKE_CURRENT_SOURCE_DIR}/../../README.md")
if(NOT EXISTS "${readme}")
  message(FATAL_ERROR "consumer: ${readme} not found")
endif()
file(READ "${readme}" readme_text)
string(REGEX MATCH "```cpp\n#include <undergrowth/online_estimator.hpp>[^`]*```" snippet
       "${readme_text}")
if(NOT snippet)
  message(FATAL_ERROR "consumer: the README's estimator snippet (```cpp starting with "
                      "#include <undergrowth/online_estimator.hpp>) was not found")
endif()
string(REGEX REPLACE "^```cpp\n" "" snippet "${snippet}")
string(REGEX REPLACE "```$" "" snippet "${snippet}")
string(REGEX MATCHALL "#include <[^>\n]+>" snippet_includes "${snippet}")
string(REGEX REPLACE "#include <[^>\n]+>\n" "" snippet_body "${snippet}")
string(REPLACE ";" "\n" snippet_includes "${snippet_includes}")
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/readme_snippet_includes.inc" "${snippet_includes}\n")
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/readme_snippet_body.inc" "${snippet_body}")

add_executable(consumer consumer.cpp)
target_include_directories(consumer PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(consumer PRIVATE undergrowth::undergrowth undergrowth::io)

# The headers alone (UNDERGROWTH_HEADER_ONLY, no library linked): builds only if the headers
# still instantiate the default types themselves (linking is the check).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
add_executable(header_only header_only.cpp)
target_compile_definitions(header_only PRIVATE UNDERGROWTH_HEADER_ONLY)
target_compile_features(header_only PRIVATE cxx_std_17)
target_include_directories(header_only PRIVATE
  "$<TARGET_PROPERTY:undergrowth::undergrowth,INTERFACE_INCLUDE_DIRECTORIES>")
target_link_libraries(header_only PRIVATE Eigen3::Eigen Threads::Threads)
