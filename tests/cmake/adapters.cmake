# adapters tests: apps/adapters (stereo disparity/points, visual odometry). Owner: stereo/VO area.
# stereo_test needs Debian's opencv-doc (the Middlebury Aloe pair) at run time.
undergrowth_add_test(stereo_test
  apps/stereo_test.cpp)
target_link_libraries(stereo_test PRIVATE undergrowth_adapters opencv_core opencv_imgproc
                                          opencv_imgcodecs opencv_calib3d)
undergrowth_add_test(vo_test
  apps/vo_test.cpp)
target_link_libraries(vo_test PRIVATE undergrowth_adapters undergrowth_dataset opencv_core
                                      opencv_imgproc)
