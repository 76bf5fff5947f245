# The experiments of the paper run on the simulator: the closed-loop speed-control drive
# (paper 4.2 / 5.2, Figure 6), its median baseline map, hazards and statistics.
add_library(undergrowth_experiments STATIC
  drive_params.cpp
  online_median_map.cpp
  drive_run.cpp
  hazards.cpp
  drive_statistics.cpp
  drive_experiment.cpp)
target_include_directories(undergrowth_experiments PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_experiments PUBLIC undergrowth::undergrowth undergrowth_sim)
undergrowth_target_defaults(undergrowth_experiments)

# `undergrowth evaluate`: the accuracy benchmark over a scenario matrix (simulate, run the
# pipeline twice, score every method; docs/evaluate.md). Apart from the library above: it runs the
# `run` pipeline (apps/cli's undergrowth_cli_run).
add_library(undergrowth_evaluate STATIC evaluate.cpp evaluation_targets.cpp)
target_include_directories(undergrowth_evaluate PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_evaluate PUBLIC undergrowth::undergrowth undergrowth_sim
                      undergrowth_cli_run undergrowth_dataset fmt::fmt)
undergrowth_target_defaults(undergrowth_evaluate)
