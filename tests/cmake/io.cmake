# io: point-file readers/writers (undergrowth::io) and, with the apps, dataset folders.
undergrowth_add_test(io_test
  unit/point_file_test.cpp)
target_link_libraries(io_test PRIVATE undergrowth::io)
target_compile_definitions(io_test PRIVATE
  UNDERGROWTH_IO_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data/io")
