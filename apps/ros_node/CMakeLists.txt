# The ROS 1 node (docs/ros.md). undergrowth_ros_node_core: the ROS-free part (GroundMapper,
# FrameWorker), unit-tested without ROS; undergrowth_node: the thin ROS layer.
find_package(Threads REQUIRED)
add_library(undergrowth_ros_node_core STATIC ground_mapper.cpp)
target_include_directories(undergrowth_ros_node_core PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_ros_node_core PUBLIC undergrowth::undergrowth Threads::Threads)
undergrowth_target_defaults(undergrowth_ros_node_core)

# tf2_ros (TransformListener) has no usable pkg-config file on Debian 12.
find_library(UNDERGROWTH_TF2_ROS_LIBRARY tf2_ros)
if(NOT UNDERGROWTH_TF2_ROS_LIBRARY)
  message(FATAL_ERROR "undergrowth_node needs libtf2_ros (apt-get install libtf2-ros-dev), or set "
                      "UNDERGROWTH_BUILD_ROS OFF")
endif()
add_executable(undergrowth_node node.cpp ros_messages.cpp transform_source.cpp)
target_link_libraries(undergrowth_node PRIVATE undergrowth_ros_node_core undergrowth_ros
                      undergrowth_cli_config undergrowth_dataset undergrowth::ros1_deps
                      "${UNDERGROWTH_TF2_ROS_LIBRARY}")
undergrowth_target_defaults(undergrowth_node)
if(UNDERGROWTH_INSTALL)  # in the `undergrowth` package, beside the command line
  install(TARGETS undergrowth_node RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
endif()
