# io: point-file readers/writers, height-model files and atomic output (undergrowth::io) and,
# with the apps, dataset folders.
undergrowth_add_test(io_test
  unit/point_file_test.cpp
  unit/las_reader_test.cpp
  unit/height_model_file_test.cpp
  unit/atomic_file_test.cpp)
target_link_libraries(io_test PRIVATE undergrowth::io)
target_compile_definitions(io_test PRIVATE
  UNDERGROWTH_IO_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data/io")

if(UNDERGROWTH_BUILD_APPS)
  # Dataset folders (apps/dataset): format v1 reading/writing, rasters, atomic output, JSON.
  undergrowth_add_test(dataset_test
    apps/dataset_test.cpp)
  target_link_libraries(dataset_test PRIVATE undergrowth_dataset opencv_core opencv_imgcodecs)
endif()
