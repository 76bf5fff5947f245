# The `undergrowth` command. Each subcommand lives in its own file and registers itself through
# commands.hpp; main.cpp only parses and maps errors to exit codes.
# The --config reader, printer and docs/config.md generator (also linked by tests/apps/config_test).
add_library(undergrowth_cli_config STATIC config.cpp config_doc.cpp)
target_include_directories(undergrowth_cli_config PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(undergrowth_cli_config PUBLIC undergrowth::undergrowth undergrowth_adapters
                      fmt::fmt PRIVATE yaml-cpp)
undergrowth_target_defaults(undergrowth_cli_config)

# The `run` pipeline and its outputs (also linked by tests/apps/run_pipeline_test).
add_library(undergrowth_cli_run STATIC
  output_folder.cpp
  memory_estimate.cpp
  pipeline.cpp
  run_frame.cpp
  run_outputs.cpp
  run_reports.cpp
  run_summary.cpp
  run_warnings.cpp
  sha256.cpp
  survey.cpp)
target_include_directories(undergrowth_cli_run PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(undergrowth_cli_run PUBLIC
  undergrowth_cli_config undergrowth::undergrowth undergrowth::io undergrowth_dataset
  undergrowth_adapters undergrowth_render fmt::fmt)
undergrowth_target_defaults(undergrowth_cli_run)

add_executable(undergrowth_cli
  main.cpp
  config_command.cpp
  run_command.cpp
  simulate_command.cpp
  demo_command.cpp
  drive_command.cpp
  bench_command.cpp
  score_stereo_command.cpp
  evaluate_command.cpp)
set_target_properties(undergrowth_cli PROPERTIES OUTPUT_NAME undergrowth)
target_include_directories(undergrowth_cli PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(undergrowth_cli PRIVATE
  undergrowth_cli_run undergrowth_cli_config undergrowth::undergrowth undergrowth::io undergrowth_dataset undergrowth_sim undergrowth_experiments undergrowth_evaluate
  undergrowth_bench_support
  undergrowth_adapters undergrowth_render
  fmt::fmt CLI11::CLI11 yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
undergrowth_target_defaults(undergrowth_cli)
if(UNDERGROWTH_BUILD_ROS)  # run on a bag, simulate --bag
  target_link_libraries(undergrowth_cli PRIVATE undergrowth_ros)
  target_compile_definitions(undergrowth_cli PRIVATE UNDERGROWTH_HAVE_ROS)
endif()
if(UNDERGROWTH_INSTALL)
  install(TARGETS undergrowth_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
endif()
