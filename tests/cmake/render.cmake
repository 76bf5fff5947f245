# render tests: apps/render (figures).
undergrowth_add_test(render_test
  apps/render_test.cpp)
target_link_libraries(render_test PRIVATE undergrowth_render opencv_core opencv_imgproc
                                          opencv_imgcodecs)
