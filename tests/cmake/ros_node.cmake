# The ROS 1 node (apps/ros_node; built when UNDERGROWTH_BUILD_ROS), ctest label `ros`:
# its ROS-free core (GroundMapper against run's pipeline, FrameWorker), and the node in paced mode
# on a simulated bag against `run` on the same bag, and in live mode dropping and counting the
# clouds it cannot keep up with (tests/ros/node_replay_test.sh).
add_executable(ros_node_test ros/ground_mapper_test.cpp ros/frame_worker_test.cpp)
target_include_directories(ros_node_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(ros_node_test PRIVATE undergrowth_ros_node_core undergrowth_cli_run
                      undergrowth_dataset undergrowth::undergrowth undergrowth_test_support
                      undergrowth_test_main)
undergrowth_target_defaults(ros_node_test)
catch_discover_tests(ros_node_test
  TEST_PREFIX "ros_node_test."
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  PROPERTIES LABELS ros ENVIRONMENT "UNDERGROWTH_BUILD_DIR=${PROJECT_BINARY_DIR}")

add_executable(ros_node_replay_check ros/replay_check.cpp)
target_include_directories(ros_node_replay_check PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(ros_node_replay_check PRIVATE undergrowth_ros undergrowth_dataset
                      undergrowth::ros1_deps)
undergrowth_target_defaults(ros_node_replay_check)
add_test(NAME ros.node_replay_equals_run
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/ros/node_replay_test.sh" $<TARGET_FILE:undergrowth_cli>
          $<TARGET_FILE:undergrowth_node> $<TARGET_FILE:ros_node_replay_check>)
set_tests_properties(ros.node_replay_equals_run PROPERTIES LABELS ros TIMEOUT 120)
add_test(NAME ros.node_live_drops_frames_when_behind
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/ros/node_replay_test.sh" $<TARGET_FILE:undergrowth_cli>
          $<TARGET_FILE:undergrowth_node> $<TARGET_FILE:ros_node_replay_check> live)
set_tests_properties(ros.node_live_drops_frames_when_behind PROPERTIES LABELS ros TIMEOUT 120)
