# adapters tests: apps/adapters (stereo disparity/points, visual odometry).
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
undergrowth_add_test(stereo_renderer_test
  apps/stereo_renderer_test.cpp)
target_link_libraries(stereo_renderer_test PRIVATE undergrowth_sim undergrowth_adapters opencv_core
                                                   opencv_imgproc)
# `simulate --images` datasets (apps/sim simulate_dataset with ImageOptions) and the adapter's
# disparity against their rendered truth.
undergrowth_add_test(sim_images_test
  apps/sim_images_test.cpp)
target_link_libraries(sim_images_test PRIVATE undergrowth_sim undergrowth_adapters
                                              undergrowth_dataset opencv_core opencv_imgcodecs)

# `undergrowth simulate --images` then `undergrowth run` (poses.txt) and `run --vo` on it, through
# undergrowth_cli_test() of tests/cmake/apps.cmake (included before this file). Quarter
# resolution, one ray per pixel: seconds even under sanitizers.
set(images_cli_dir "${CMAKE_CURRENT_BINARY_DIR}/images_cli")
add_test(NAME cli.simulate_images_clean COMMAND "${CMAKE_COMMAND}" -E rm -rf "${images_cli_dir}")
set_tests_properties(cli.simulate_images_clean PROPERTIES FIXTURES_SETUP images_cli_clean)
undergrowth_cli_test(simulate_images_writes_a_stereo_dataset 0
  ARGS simulate "${images_cli_dir}/ds" --images --image-downscale 4 --supersample 1 --frames 4
       --start-frame 30 --seed 3 --threads 2
  STDOUT "4 frames, 240 x 150 stereo pairs"
  FILES "${images_cli_dir}/ds/dataset.yaml" "${images_cli_dir}/ds/left/000003.png"
        "${images_cli_dir}/ds/right/000003.png" "${images_cli_dir}/ds/disparity_true/000003.tif"
        "${images_cli_dir}/ds/poses_true.txt" "${images_cli_dir}/ds/ground_truth.tif"
  ABSENT "${images_cli_dir}/ds/clouds")
set_tests_properties(cli.simulate_images_writes_a_stereo_dataset PROPERTIES
  FIXTURES_REQUIRED images_cli_clean FIXTURES_SETUP images_cli_ds)
undergrowth_cli_test(run_on_simulated_images 0
  ARGS run "${images_cli_dir}/ds" --out "${images_cli_dir}/run" --seed 3 --threads 1
  STDOUT "proposed"
  FILES "${images_cli_dir}/run/ground.tif" "${images_cli_dir}/run/metrics.json"
  ABSENT "${images_cli_dir}/run/poses_vo.txt")
set_tests_properties(cli.run_on_simulated_images PROPERTIES FIXTURES_REQUIRED images_cli_ds)
undergrowth_cli_test(run_vo_on_simulated_images 0
  ARGS run "${images_cli_dir}/ds" --out "${images_cli_dir}/run_vo" --vo --seed 3 --threads 1
  STDOUT "visual odometry over 4 frames"
  FILES "${images_cli_dir}/run_vo/ground.tif" "${images_cli_dir}/run_vo/metrics.json"
        "${images_cli_dir}/run_vo/poses_vo.txt")
set_tests_properties(cli.run_vo_on_simulated_images PROPERTIES FIXTURES_REQUIRED images_cli_ds
                                                             FIXTURES_SETUP images_cli_vo)
# `score-stereo`: SGBM against disparity_true/ and the --vo trajectory against poses_true.txt.
undergrowth_cli_test(score_stereo_on_simulated_images 0
  ARGS score-stereo "${images_cli_dir}/ds" --vo-poses "${images_cli_dir}/run_vo/poses_vo.txt"
  STDOUT "4 of 4 frames scored, 240x150 px, SGBM d in \\[[0-9]+, [0-9]+\\): density [0-9.]+ %.*VO over [0-9.]+ m \\(frames 0-3\\)")
set_tests_properties(cli.score_stereo_on_simulated_images PROPERTIES
  FIXTURES_REQUIRED "images_cli_ds;images_cli_vo")
file(WRITE "${images_cli_dir}_two_poses.txt" "0 0 0 0 0 0 0 1\n0.1 0.2 0 0 0 0 0 1\n")
undergrowth_cli_test(score_stereo_rejects_a_trajectory_of_other_frames 1
  ARGS score-stereo "${images_cli_dir}/ds" --vo-poses "${images_cli_dir}_two_poses.txt"
  STDERR "_two_poses\\.txt: 2 poses, but .*poses_true\\.txt has 4")
set_tests_properties(cli.score_stereo_rejects_a_trajectory_of_other_frames PROPERTIES
  FIXTURES_REQUIRED images_cli_ds)
undergrowth_cli_test(score_stereo_rejects_a_points_dataset 1
  ARGS score-stereo "${PROJECT_SOURCE_DIR}/data/tiny_stubble"
  STDERR "tiny_stubble/dataset\\.yaml: not a stereo dataset")
# --config's stereo section reaches the front end: nothing lies within 0.6 m of the camera, so
# nothing is estimated and the run stops (exit 1) saying so.
file(WRITE "${images_cli_dir}_near_only.yaml" "stereo:\n  max_range: 0.6\n")
undergrowth_cli_test(run_stereo_settings_from_config 1
  ARGS run "${images_cli_dir}/ds" --out "${images_cli_dir}/run_near" --threads 1
       --config "${images_cli_dir}_near_only.yaml"
  STDERR "nothing estimated: .* in any of the 4 frames read \\(0 points")
set_tests_properties(cli.run_stereo_settings_from_config PROPERTIES FIXTURES_REQUIRED images_cli_ds)
undergrowth_cli_test(simulate_image_options_need_images 107
  ARGS simulate "${images_cli_dir}/never" --supersample 1)
if(DEFINED sim_cli_dir)  # tests/cmake/sim.cmake's non-empty folder
  undergrowth_cli_test(simulate_images_refuses_a_non_empty_folder 1
    ARGS simulate "${sim_cli_dir}/not_empty" --images --frames 1
    STDERR "not_empty: exists and is not empty"
    ABSENT "${sim_cli_dir}/not_empty/dataset.yaml" "${sim_cli_dir}/not_empty/left")
endif()
