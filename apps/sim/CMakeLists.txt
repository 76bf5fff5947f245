# Owner: simulator area.
add_library(undergrowth_sim STATIC
  sim.cpp)
target_include_directories(undergrowth_sim PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_sim PUBLIC undergrowth::undergrowth undergrowth_dataset)
undergrowth_target_defaults(undergrowth_sim)
