# Owner: stereo/VO area.
add_library(undergrowth_adapters STATIC
  adapters.cpp)
target_include_directories(undergrowth_adapters PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_adapters
  PUBLIC undergrowth::undergrowth opencv_core
  PRIVATE opencv_imgproc opencv_calib3d opencv_features2d)
undergrowth_target_defaults(undergrowth_adapters)
