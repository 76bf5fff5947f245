# Dataset folder format v1 (docs/dataset-format.md), rasters, atomic writes.
add_library(undergrowth_dataset STATIC
  atomic_file.cpp
  dataset.cpp
  dataset_stereo.cpp
  image_file.cpp
  raster.cpp
  yaml_support.cpp)
target_include_directories(undergrowth_dataset PUBLIC "${PROJECT_SOURCE_DIR}/apps")
# OpenCV is PUBLIC because dataset/image_file.hpp includes it; dataset/dataset.hpp does not.
# libpng: image_file.cpp checks PNGs with its silent simplified API before OpenCV decodes them.
find_package(PNG REQUIRED)
target_link_libraries(undergrowth_dataset
  PUBLIC undergrowth::undergrowth undergrowth::io opencv_core opencv_imgcodecs
  PRIVATE yaml-cpp PNG::PNG)
undergrowth_target_defaults(undergrowth_dataset)
