# ROS 1 (Debian 12's ros-base-dev, librosbag-dev, libtf2-ros-dev, message packages): the thin layer
# between ROS messages and the library (docs/ros.md). undergrowth_ros: PointCloud2 views, bag files
# as input (BagDataset) and output (write_bag). The node is in apps/ros_node.
add_library(undergrowth_ros STATIC
  bag_dataset.cpp
  bag_writer.cpp
  point_cloud2.cpp)
target_include_directories(undergrowth_ros PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_ros PUBLIC undergrowth::undergrowth undergrowth::io
                      undergrowth_dataset undergrowth::ros1_deps PRIVATE fmt::fmt)
undergrowth_target_defaults(undergrowth_ros)
