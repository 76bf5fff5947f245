# adapters tests: apps/adapters (stereo disparity/points, visual odometry). Owner: stereo/VO area.
# stereo_test needs Debian's opencv-doc (the Middlebury Aloe pair) at run time.
# The test-support renderer (apps/stereo_scene.cpp) is compiled optimised in every build type so
# that the tests stay fast under Debug + sanitizers (it is still instrumented).
set_source_files_properties(apps/stereo_scene.cpp PROPERTIES
  COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-O2>")
undergrowth_add_test(stereo_test
  apps/stereo_test.cpp
  apps/stereo_scene.cpp)
target_link_libraries(stereo_test PRIVATE undergrowth_adapters opencv_core opencv_imgproc
                                          opencv_imgcodecs opencv_calib3d)
undergrowth_add_test(vo_test
  apps/vo_test.cpp
  apps/stereo_scene.cpp)
target_link_libraries(vo_test PRIVATE undergrowth_adapters undergrowth_dataset opencv_core
                                      opencv_imgproc opencv_imgcodecs)
if(TARGET undergrowth_stereo_renderer)
  undergrowth_add_test(stereo_renderer_test
    apps/stereo_renderer_test.cpp)
  target_link_libraries(stereo_renderer_test PRIVATE undergrowth_stereo_renderer
                                                     undergrowth_adapters opencv_core
                                                     opencv_imgproc)
endif()
