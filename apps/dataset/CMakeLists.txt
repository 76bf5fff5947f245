# Dataset folder format v1 (docs/dataset-format.md), rasters, atomic writes.
add_library(undergrowth_dataset STATIC
  atomic_file.cpp
  dataset.cpp
  dataset_stereo.cpp
  geotiff.cpp
  image_file.cpp
  raster.cpp
  yaml_support.cpp)
target_include_directories(undergrowth_dataset PUBLIC "${PROJECT_SOURCE_DIR}/apps")
# OpenCV is PUBLIC because dataset/image_file.hpp includes it; dataset/dataset.hpp does not.
# libpng: image_file.cpp checks PNGs with its silent simplified API before OpenCV decodes them.
find_package(PNG REQUIRED)
# GeoTIFF output (geotiff.cpp): libtiff and libgeotiff (Debian: libtiff-dev libgeotiff-dev).
find_package(TIFF REQUIRED)
find_path(GEOTIFF_INCLUDE_DIR xtiffio.h PATH_SUFFIXES geotiff)
find_library(GEOTIFF_LIBRARY geotiff)
if(NOT GEOTIFF_INCLUDE_DIR OR NOT GEOTIFF_LIBRARY)
  message(FATAL_ERROR "libgeotiff not found (Debian: apt-get install libgeotiff-dev)")
endif()
target_link_libraries(undergrowth_dataset
  PUBLIC undergrowth::undergrowth undergrowth::io opencv_core opencv_imgcodecs
  PRIVATE yaml-cpp PNG::PNG TIFF::TIFF "${GEOTIFF_LIBRARY}")
target_include_directories(undergrowth_dataset SYSTEM PRIVATE "${GEOTIFF_INCLUDE_DIR}")
undergrowth_target_defaults(undergrowth_dataset)
