# Owner: dataset/I/O area. Dataset folder format v1 (design.md section 3), rasters, atomic writes.
add_library(undergrowth_dataset STATIC
  dataset.cpp)
target_include_directories(undergrowth_dataset PUBLIC "${PROJECT_SOURCE_DIR}/apps")
target_link_libraries(undergrowth_dataset
  PUBLIC undergrowth::undergrowth undergrowth::io
  PRIVATE yaml-cpp opencv_core opencv_imgcodecs)
undergrowth_target_defaults(undergrowth_dataset)
