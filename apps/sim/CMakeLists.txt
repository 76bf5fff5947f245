# The field simulator: terrain, vegetation, vehicle and its wheel-terrain contact, stereo sensor,
# routes, the rendered stereo images of the field (stereo_renderer, OpenCV), and writing simulated
# datasets (format v1) through undergrowth_dataset.
add_library(undergrowth_sim STATIC
  terrain.cpp
  vegetation.cpp
  routes.cpp
  field_simulator.cpp
  wheel_contact.cpp
  stereo_renderer.cpp
  simulate_dataset.cpp)
target_include_directories(undergrowth_sim PUBLIC "${PROJECT_SOURCE_DIR}/apps")
# opencv_core is PUBLIC: sim/stereo_renderer.hpp returns cv::Mat.
target_link_libraries(undergrowth_sim
  PUBLIC undergrowth::undergrowth undergrowth_dataset opencv_core Threads::Threads)
undergrowth_target_defaults(undergrowth_sim)
