# Owner: stereo/VO area. Stereo pairs -> disparity and points; stereo visual odometry.
# KLT (calcOpticalFlowPyrLK) lives in OpenCV's video module.
find_package(OpenCV 4 REQUIRED COMPONENTS video)

add_library(undergrowth_adapters STATIC
  stereo_calibration.cpp
  stereo_dataset.cpp
  stereo_points.cpp
  visual_odometry.cpp)
target_include_directories(undergrowth_adapters PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_adapters
  PUBLIC undergrowth::undergrowth undergrowth_dataset opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_features2d opencv_video yaml-cpp)
undergrowth_target_defaults(undergrowth_adapters)

# The simulator's stereo image renderer (apps/sim/stereo_renderer.cpp, owned by this area) is
# compiled here until the sim area lists it in undergrowth_sim; from then on this target only
# forwards to undergrowth_sim (so nothing is compiled twice).
if(EXISTS "${PROJECT_SOURCE_DIR}/apps/sim/field_simulator.hpp" AND TARGET undergrowth_sim)
  get_target_property(undergrowth_sim_sources undergrowth_sim SOURCES)
  if(undergrowth_sim_sources MATCHES "stereo_renderer\\.cpp")
    add_library(undergrowth_stereo_renderer INTERFACE)
    target_link_libraries(undergrowth_stereo_renderer INTERFACE undergrowth_sim)
  else()
    add_library(undergrowth_stereo_renderer STATIC
      "${PROJECT_SOURCE_DIR}/apps/sim/stereo_renderer.cpp")
    target_link_libraries(undergrowth_stereo_renderer
      PUBLIC undergrowth_sim undergrowth_dataset opencv_core Threads::Threads)
    undergrowth_target_defaults(undergrowth_stereo_renderer)
  endif()
endif()
