# ROS 1 bags (apps/ros; built when UNDERGROWTH_BUILD_ROS): the library test and `run` on a
# simulated bag against `run` on the same simulated folder without its ground truth.
undergrowth_add_test(ros_bag_test apps/ros_bag_test.cpp)
target_link_libraries(ros_bag_test PRIVATE undergrowth_ros)

add_test(NAME cli.run_on_a_bag_equals_run_on_the_folder
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/apps/bag_vs_folder.sh" $<TARGET_FILE:undergrowth_cli>
          "${CMAKE_CURRENT_BINARY_DIR}/cli/bag_vs_folder")
set_tests_properties(cli.run_on_a_bag_equals_run_on_the_folder PROPERTIES LABELS ros TIMEOUT 300)

# Bad bag input: the flags and messages of docs/ros.md.
undergrowth_cli_test(run_bag_flag_with_a_folder_is_an_error 1
  ARGS run "${tiny}" --out "${cli_dir}/bag_flag" --cloud-topic /points
  STDERR "--cloud-topic: only for ROS bag input")
undergrowth_cli_test(run_not_a_bag_is_an_error 1
  ARGS run "${tiny}/dataset.yaml" --out "${cli_dir}/not_bag"
  STDERR "dataset.yaml: not a dataset folder, nor a ROS bag")
