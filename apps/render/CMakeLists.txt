# Figures (height maps, colour bars, line plots, Figure 5 / 6 compositions) as
# BGR cv::Mat images; OpenCV core + imgproc for drawing only (the caller writes the files).
add_library(undergrowth_render STATIC
  color.cpp
  draw.cpp
  plot.cpp
  figures.cpp)
target_include_directories(undergrowth_render PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_render PUBLIC undergrowth::undergrowth opencv_core opencv_imgproc)
undergrowth_target_defaults(undergrowth_render)
