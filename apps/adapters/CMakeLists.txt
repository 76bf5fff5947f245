# Stereo pairs -> disparity and points; stereo visual odometry.
# KLT (calcOpticalFlowPyrLK) lives in OpenCV's video module.
find_package(OpenCV 4 REQUIRED COMPONENTS video)

add_library(undergrowth_adapters STATIC
  stereo_calibration.cpp
  stereo_dataset.cpp
  stereo_points.cpp
  visual_odometry.cpp
  disparity_score.cpp
  odometry_drift.cpp
  rendered_dataset_score.cpp)
target_include_directories(undergrowth_adapters PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_adapters
  PUBLIC undergrowth::undergrowth undergrowth_dataset opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_features2d opencv_video yaml-cpp)
undergrowth_target_defaults(undergrowth_adapters)
