# CLI smoke and bad-input tests: run the `undergrowth` executable on data/tiny_stubble and on
# broken copies of it made at configure time, checking exit codes, messages and outputs.
# The opt-in OpenCV point-source adaptor (the caller links OpenCV).
undergrowth_add_test(opencv_traits_test apps/opencv_point_image_test.cpp)
target_link_libraries(opencv_traits_test PRIVATE undergrowth_adapters)  # brings OpenCV core

# The --config reader, printer and docs/config.md against the field lists.
undergrowth_add_test(config_test apps/config_test.cpp)
find_package(CLI11 2 REQUIRED)  # for --seed (apps/cli/seed_flag.hpp)
target_link_libraries(config_test PRIVATE undergrowth_cli_config CLI11::CLI11)

set(cli_dir "${CMAKE_CURRENT_BINARY_DIR}/cli")
set(expect "${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_cli.cmake")
set(tiny "${PROJECT_SOURCE_DIR}/data/tiny_stubble")

# undergrowth_cli_test(<name> <expected rc> ARGS <cli args...> [STDERR re] [STDOUT re]
#                      [FILES f...] [ABSENT f...])
function(undergrowth_cli_test name rc)
  cmake_parse_arguments(T "" "STDERR;STDOUT" "ARGS;FILES;ABSENT" ${ARGN})
  set(defs -DEXPECT_RC=${rc})
  if(DEFINED T_STDERR)
    list(APPEND defs "-DEXPECT_STDERR=${T_STDERR}")
  endif()
  if(DEFINED T_STDOUT)
    list(APPEND defs "-DEXPECT_STDOUT=${T_STDOUT}")
  endif()
  # File lists travel as one argument joined by '|' (a ';' would split the argument).
  string(REPLACE ";" "|" files "${T_FILES}")
  string(REPLACE ";" "|" absent "${T_ABSENT}")
  add_test(NAME cli.${name}
    COMMAND "${CMAKE_COMMAND}" ${defs} "-DEXPECT_FILES=${files}" "-DABSENT_FILES=${absent}"
            -P "${expect}" -- $<TARGET_FILE:undergrowth_cli> ${T_ARGS}
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
endfunction()

undergrowth_cli_test(version 0 ARGS --version STDOUT "0\\.1\\.0")
undergrowth_cli_test(help 0 ARGS --help STDOUT "run")
undergrowth_cli_test(run_without_arguments_is_a_flag_error 106 ARGS run)
undergrowth_cli_test(unknown_flag_is_a_flag_error 109 ARGS run "${PROJECT_SOURCE_DIR}" --out "${cli_dir}/x" --bogus)
undergrowth_cli_test(config_prints_defaults 0 ARGS config STDOUT "lambda_g: ")

file(MAKE_DIRECTORY "${cli_dir}")
file(WRITE "${cli_dir}/unknown_key.yaml" "grid:\n  lambda_gg: 3\n")
undergrowth_cli_test(config_rejects_unknown_keys 1 ARGS config --config "${cli_dir}/unknown_key.yaml"
                     STDERR "unknown_key\\.yaml: unknown key 'grid\\.lambda_gg'")
file(WRITE "${cli_dir}/bad_type.yaml" "grid:\n  sigma_g: wide\n")
undergrowth_cli_test(config_rejects_bad_values 1 ARGS config --config "${cli_dir}/bad_type.yaml"
                     STDERR "bad_type\\.yaml: grid\\.sigma_g: expected a finite number")
# The stereo front-end section: printed with the defaults, typos and invalid settings rejected.
undergrowth_cli_test(config_prints_the_stereo_section 0 ARGS config
                     STDOUT "stereo:.*min_range: 0\\.5.*max_range: 20.*below_ground_max_grade_deg: 15")
file(WRITE "${cli_dir}/stereo_typo.yaml" "stereo:\n  max_rnage: 7\n")
undergrowth_cli_test(config_rejects_unknown_stereo_keys 1
                     ARGS config --config "${cli_dir}/stereo_typo.yaml"
                     STDERR "stereo_typo\\.yaml: unknown key 'stereo\\.max_rnage'")
file(WRITE "${cli_dir}/stereo_bad_range.yaml" "stereo:\n  min_range: 2\n  max_range: 1\n")
undergrowth_cli_test(config_rejects_invalid_stereo_settings 1
                     ARGS config --config "${cli_dir}/stereo_bad_range.yaml"
                     STDERR "stereo_bad_range\\.yaml: StereoParams: max_range must be")

# One field list: the keys that were missing, exact integers, fixed bounds, model.bin_size, and
# sequences or mappings where a name or a value belongs.
file(WRITE "${cli_dir}/new_keys.yaml"
     "grid_anchor: [2.5, -1]\nbuilder:\n  forget_when_stationary: true\n  stationary_distance: 0.02\n")
undergrowth_cli_test(config_reads_every_listed_key 0 ARGS config --config "${cli_dir}/new_keys.yaml"
                     STDOUT "grid_anchor: \\[2\\.5, -1\\].*forget_when_stationary: true.*stationary_distance: 0\\.02")
file(WRITE "${cli_dir}/big_rows.yaml" "grid:\n  rows: 4294967297\n")
undergrowth_cli_test(config_rejects_integers_that_do_not_fit 1
                     ARGS config --config "${cli_dir}/big_rows.yaml"
                     STDERR "big_rows\\.yaml: grid\\.rows: expected an integer in \\[1, 100000\\], got '4294967297'")
file(WRITE "${cli_dir}/big_horizon.yaml" "grid:\n  horizon_frames: 2000000000\n")
undergrowth_cli_test(config_rejects_sizes_no_run_could_handle 1
                     ARGS config --config "${cli_dir}/big_horizon.yaml"
                     STDERR "big_horizon\\.yaml: grid\\.horizon_frames: expected an integer in \\[0, 10000\\]")
file(WRITE "${cli_dir}/many_cells.yaml" "grid:\n  cols: 10000\n  rows: 10000\n")
undergrowth_cli_test(config_rejects_too_many_cells 1 ARGS config --config "${cli_dir}/many_cells.yaml"
                     STDERR "many_cells\\.yaml: grid: GroundGridParams\\.cols \\* rows must be <= 4e7")
file(WRITE "${cli_dir}/max_seed.yaml" "builder:\n  seed: 18446744073709551615\n")
undergrowth_cli_test(config_accepts_the_largest_seed 0 ARGS config --config "${cli_dir}/max_seed.yaml"
                     STDOUT "seed: 18446744073709551615")
file(WRITE "${cli_dir}/negative_seed.yaml" "grid:\n  seed: -1\n")
undergrowth_cli_test(config_rejects_a_negative_seed 1 ARGS config --config "${cli_dir}/negative_seed.yaml"
                     STDERR "negative_seed\\.yaml: grid\\.seed: expected an integer in \\[0, 18446744073709551615\\]")
file(WRITE "${cli_dir}/bin_size.yaml" "model:\n  bin_size: 0.02\n")
undergrowth_cli_test(config_sets_model_bin_size 0 ARGS config --config "${cli_dir}/bin_size.yaml"
                     STDOUT "model:\n  bin_size: 0\\.02\n")
file(WRITE "${cli_dir}/sequence_key.yaml" "[rows, cols]: 3\n")
undergrowth_cli_test(config_names_the_file_for_a_sequence_key 1
                     ARGS config --config "${cli_dir}/sequence_key.yaml"
                     STDERR "sequence_key\\.yaml: expected parameter names as keys, got a sequence")
file(WRITE "${cli_dir}/mapping_value.yaml" "grid:\n  rows: {a: 1}\n")
undergrowth_cli_test(config_names_the_key_for_a_mapping_value 1
                     ARGS config --config "${cli_dir}/mapping_value.yaml"
                     STDERR "mapping_value\\.yaml: grid\\.rows: expected an integer in \\[1, 100000\\], got a mapping")
undergrowth_cli_test(config_prints_the_reference 0 ARGS config --markdown
                     STDOUT "\\| `forget_when_stationary` \\|")
# --seed: exactly 0 .. 2^64-1 (CLI11 alone takes -1 and overflows as 2^64-1).
undergrowth_cli_test(run_rejects_a_negative_seed 105
                     ARGS run "${tiny}" --out "${cli_dir}/seed_negative" --seed -1
                     STDERR "--seed: expected an integer in \\[0, 18446744073709551615\\], got '-1'"
                     ABSENT "${cli_dir}/seed_negative")
undergrowth_cli_test(run_rejects_a_seed_over_2_64 105
                     ARGS run "${tiny}" --out "${cli_dir}/seed_over" --seed 18446744073709551616
                     STDERR "--seed: expected an integer" ABSENT "${cli_dir}/seed_over")
undergrowth_cli_test(simulate_rejects_a_huge_seed 105
                     ARGS simulate "${cli_dir}/seed_sim" --seed 99999999999999999999
                     STDERR "--seed: expected an integer" ABSENT "${cli_dir}/seed_sim")

if(NOT EXISTS "${tiny}/dataset.yaml")
  message(FATAL_ERROR "tests: ${tiny}/dataset.yaml is missing (the CLI tests run on it)")
endif()

set(run_out "${cli_dir}/run_tiny")
file(REMOVE_RECURSE "${run_out}")
undergrowth_cli_test(run_tiny_dataset_writes_every_output 0
  ARGS run "${tiny}" --out "${run_out}" --seed 3
  STDOUT "proposed"
  FILES "${run_out}/ground.tif" "${run_out}/ground_std.tif" "${run_out}/ground_state.tif"
        "${run_out}/baseline_mean.tif"
        "${run_out}/baseline_median.tif" "${run_out}/baseline_min.tif" "${run_out}/ground.yaml"
        "${run_out}/ground.png" "${run_out}/timing.json" "${run_out}/metrics.json"
        "${run_out}/height_model.txt" "${run_out}/summary.json")

undergrowth_cli_test(run_accepts_the_largest_seed 0
  ARGS run "${tiny}" --out "${cli_dir}/seed_max" --seed 18446744073709551615 --quiet
  FILES "${cli_dir}/seed_max/ground.tif")

# An allocation that fails reaches main() as std::bad_alloc: one message in words, exit 1. The
# address space is capped at 800 MB (the tiny run needs ~75 MB; a 3.6e7-cell grid needs GBs).
# Not under the sanitizers: ASan reserves terabytes of address space up front.
if(NOT UNDERGROWTH_SANITIZE)
  file(WRITE "${cli_dir}/big_grid.yaml" "grid:\n  cols: 6000\n  rows: 6000\n")
  add_test(NAME cli.run_reports_running_out_of_memory_in_words
    COMMAND "${CMAKE_COMMAND}" -DEXPECT_RC=1
            "-DEXPECT_STDERR=^undergrowth: error: out of memory: .*grid\\.cols x grid\\.rows"
            -P "${expect}" -- sh -c "ulimit -v 800000 && exec \"$0\" \"$@\""
            $<TARGET_FILE:undergrowth_cli> run "${tiny}" --out "${cli_dir}/oom"
            --config "${cli_dir}/big_grid.yaml" --quiet
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
endif()

# Broken copies of the tiny dataset, one problem each.
function(broken_copy name)
  set(dir "${cli_dir}/broken_${name}")
  file(REMOVE_RECURSE "${dir}")
  file(COPY "${tiny}/" DESTINATION "${dir}")
  set(broken "${dir}" PARENT_SCOPE)
endfunction()

broken_copy(poses)
file(READ "${broken}/poses.txt" text)
string(REGEX REPLACE "[^\n]*\n$" "" text "${text}")  # drop the last pose line
file(WRITE "${broken}/poses.txt" "${text}")
undergrowth_cli_test(run_rejects_pose_count_mismatch 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "poses\\.txt.*poses but.*frames" ABSENT "${broken}_out/ground.tif")

broken_copy(yaml)
file(READ "${broken}/dataset.yaml" text)
string(REGEX REPLACE "format: [^\n]*" "format: undergrowth-dataset/9" text "${text}")
file(WRITE "${broken}/dataset.yaml" "${text}")
undergrowth_cli_test(run_rejects_unknown_format 1
  ARGS run "${broken}" --out "${broken}_out" STDERR "dataset\\.yaml")

broken_copy(frame)
file(GLOB clouds "${broken}/clouds/*.ply")
list(GET clouds 2 victim)
file(READ "${victim}" head LIMIT 300)
file(WRITE "${victim}" "${head}")
get_filename_component(victim_name "${victim}" NAME)
undergrowth_cli_test(run_stops_on_a_truncated_frame 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "${victim_name}" ABSENT "${broken}_out/ground.tif" "${broken}_out/metrics.json")
undergrowth_cli_test(run_skips_a_truncated_frame_when_asked 0
  ARGS run "${broken}" --out "${broken}_skip" --skip-bad-frames STDOUT "1 skipped"
  FILES "${broken}_skip/ground.tif")

# Untrusted input: one clear message (ours, first on stderr) and exit 1, never a crash.
set(images "${CMAKE_CURRENT_SOURCE_DIR}/data/images")
# The 135-byte file (128 zero bytes, "DICM", 3 bytes) that made cv::imread abort in the DICOM
# decoder, as the ground truth: refused by its magic bytes.
broken_copy(dicom_truth)
configure_file("${images}/dicom_preamble.bin" "${broken}/ground_truth.tif" COPYONLY)
undergrowth_cli_test(run_rejects_a_ground_truth_that_is_not_tiff 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "^undergrowth: error: [^:]*broken_dicom_truth/ground_truth\\.tif: not a TIFF image \\(it is DICOM"
  ABSENT "${broken}_out/ground.tif")

# A one-frame stereo dataset whose left/ and right/ images are given per test.
function(stereo_copy name image)
  set(dir "${cli_dir}/stereo_${name}")
  file(REMOVE_RECURSE "${dir}")
  file(WRITE "${dir}/dataset.yaml"
       "format: undergrowth-dataset/1\nvehicle:\n  wheels: [[1.9, 0.62], [1.9, -0.62], [0.0, 0.62], "
       "[0.0, -0.62]]\n  wheel_width: 0.25\n  contact_length: 0.15\nsensor:\n  type: stereo\n"
       "  T_base_sensor: [0, 0, 1, 1.2,  -1, 0, 0, 0.1,  0, -1, 0, 1.5,  0, 0, 0, 1]\n  stereo:\n"
       "    width: 960\n    height: 600\n    fx: 600.0\n    fy: 600.0\n    cx: 480.0\n"
       "    cy: 300.0\n    baseline: 0.75\n")
  file(WRITE "${dir}/poses.txt" "0 0 0 0 0 0 0 1\n")
  configure_file("${image}" "${dir}/left/000000.png" COPYONLY)
  configure_file("${image}" "${dir}/right/000000.png" COPYONLY)
  set(stereo "${dir}" PARENT_SCOPE)
endfunction()
stereo_copy(dicom "${images}/dicom_preamble.bin")
undergrowth_cli_test(run_rejects_a_stereo_image_that_is_not_png_pnm_or_tiff 1
  ARGS run "${stereo}" --out "${stereo}_out"
  STDERR "^undergrowth: error: [^:]*stereo_dicom/left/000000\\.png: not a PNG, PNM or TIFF image"
  ABSENT "${stereo}_out/ground.tif")
# A truncated PNG: libpng's own "libpng error: ..." line used to come first.
stereo_copy(truncated_png "${images}/truncated.png")
undergrowth_cli_test(run_reports_a_corrupt_png_in_one_message 1
  ARGS run "${stereo}" --out "${stereo}_out"
  STDERR "^undergrowth: error: [^:]*stereo_truncated_png/left/000000\\.png: cannot read PNG image \\("
  ABSENT "${stereo}_out/ground.tif")

# --skip-bad-frames with no readable frame at all: an error, not all-NaN maps.
broken_copy(all_frames)
file(GLOB clouds "${broken}/clouds/*.ply")
foreach(cloud IN LISTS clouds)
  file(WRITE "${cloud}" "ply\nformat ascii 1.0\n")
endforeach()
undergrowth_cli_test(run_with_skip_bad_frames_fails_when_no_frame_is_readable 1
  ARGS run "${broken}" --out "${broken}_out" --skip-bad-frames
  STDERR "^undergrowth: error: [^:]*broken_all_frames: no readable frame \\(all 20 skipped; the first: [^:]*000000\\.ply: "
  ABSENT "${broken}_out/ground.tif")

# dataset.yaml: ground_truth.file may not leave the dataset folder; keys may not repeat.
broken_copy(truth_outside)
file(READ "${broken}/dataset.yaml" text)
string(REPLACE "file: ground_truth.tif" "file: ../../../../../../../../etc/passwd" text "${text}")
file(WRITE "${broken}/dataset.yaml" "${text}")
undergrowth_cli_test(run_rejects_a_ground_truth_outside_the_dataset 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "dataset\\.yaml: ground_truth\\.file: '\\.\\./[./]*etc/passwd' resolves to /etc/passwd, outside the dataset folder")
broken_copy(duplicate_key)
file(APPEND "${broken}/dataset.yaml" "sensor:\n  type: stereo\n")
undergrowth_cli_test(run_rejects_a_duplicate_key_in_dataset_yaml 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "dataset\\.yaml: sensor: duplicate key")

# --out is checked before the run starts; a run that estimates nothing stops with exit 1.
file(WRITE "${cli_dir}/out_is_a_file" "not a folder\n")
undergrowth_cli_test(run_rejects_an_out_that_is_a_file 1
  ARGS run "${tiny}" --out "${cli_dir}/out_is_a_file"
  STDERR "out_is_a_file: the output folder exists and is not a directory")
undergrowth_cli_test(run_rejects_an_out_it_cannot_create 1
  ARGS run "${tiny}" --out "${cli_dir}/out_is_a_file/sub"
  STDERR "sub: cannot create the output folder")
broken_copy(far_truth)
file(READ "${broken}/dataset.yaml" text)
string(REGEX REPLACE "origin: \\[0\\.0, 0\\.0\\]" "origin: [10000.0, 10000.0]" text "${text}")
file(WRITE "${broken}/dataset.yaml" "${text}")
undergrowth_cli_test(run_stops_when_no_point_falls_on_the_truth 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "broken_far_truth: nothing estimated: no point fell inside the output raster \\(x .10000"
  ABSENT "${broken}_out/ground.tif" "${broken}_out/summary.json")
# A pose the estimator rejects names poses.txt, the frame and the problem.
broken_copy(time)
file(READ "${broken}/poses.txt" text)
string(REGEX REPLACE "\n1\\.6 " "\n9.6 " text "${text}")  # frame 0 at 9.6 s, frame 1 at 1.7 s
file(WRITE "${broken}/poses.txt" "${text}")
undergrowth_cli_test(run_rejects_time_going_backwards 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "poses\\.txt: frame 1 \\(000001\\.ply\\): .*time went backwards"
  ABSENT "${broken}_out/summary.json")
# Warnings go to stderr (and summary.json): tiny_stubble's one pass covers 37 % of its truth.
undergrowth_cli_test(run_warns_about_low_truth_coverage 0
  ARGS run "${tiny}" --out "${cli_dir}/run_tiny_warn" --quiet
  STDERR "warning: only 37\\.2 % of the ground truth's 10000 cells got an estimate"
  FILES "${cli_dir}/run_tiny_warn/summary.json")
# A base frame 0.3 m above the ground the sensor sees (T_base_sensor's z 1.55 -> 1.25 m: the
# points, and the ground, 0.3 m lower under the same poses; the mode's 1 cm bin lies within 2 cm
# of -0.3 m) is warned about; with vehicle.contact_height: -0.3 it is not
# (FAIL_REGULAR_EXPRESSION: no such line in the output).
broken_copy(base_link)
file(READ "${broken}/dataset.yaml" text)
string(REPLACE "-0.25881904510252074, 1.55," "-0.25881904510252074, 1.25," raised "${text}")
if(raised STREQUAL text)
  message(FATAL_ERROR "tests: the base_link copy did not change T_base_sensor")
endif()
file(WRITE "${broken}/dataset.yaml" "${raised}")
undergrowth_cli_test(run_warns_when_the_base_frame_is_above_the_ground 0
  ARGS run "${broken}" --out "${broken}_out" --quiet
  STDERR "warning: the learned height model's mode sits -(2[89][0-9]|3[0-9][0-9]) mm from the wheels' contact plane.*origin above the ground.*vehicle\.contact_height"
  FILES "${broken}_out/summary.json")
broken_copy(base_link_height)
string(REPLACE "  contact_length: 0.15\n" "  contact_length: 0.15\n  contact_height: -0.3\n" keyed "${raised}")
if(keyed STREQUAL raised)
  message(FATAL_ERROR "tests: the base_link_height copy did not get contact_height")
endif()
file(WRITE "${broken}/dataset.yaml" "${keyed}")
add_test(NAME cli.run_with_contact_height_does_not_warn_about_the_mode
  COMMAND $<TARGET_FILE:undergrowth_cli> run "${broken}" --out "${broken}_out" --quiet
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
set_tests_properties(cli.run_with_contact_height_does_not_warn_about_the_mode PROPERTIES
  FAIL_REGULAR_EXPRESSION "mode sits;error")
# --warm-start-weight needs --warm-start; both are checked before the run.
undergrowth_cli_test(run_warm_start_weight_needs_warm_start 107
  ARGS run "${tiny}" --out "${cli_dir}/wsw_alone" --warm-start-weight 500
  STDERR "--warm-start-weight requires --warm-start" ABSENT "${cli_dir}/wsw_alone")
undergrowth_cli_test(run_warm_start_weight_caps_the_loaded_model 0
  ARGS run "${tiny}" --out "${cli_dir}/wsw" --quiet
       --warm-start "${PROJECT_SOURCE_DIR}/tests/data/models/stubble_150_frames.txt"
       --warm-start-weight 500
  FILES "${cli_dir}/wsw/summary.json")
# A re-run into an old folder removes the old run's outputs (its manifest's, and known names).
set(old_out "${cli_dir}/run_into_old")
add_test(NAME cli.run_into_old_setup COMMAND "${CMAKE_COMMAND}"
  -DDIR=${old_out} -P "${CMAKE_CURRENT_SOURCE_DIR}/apps/old_run_folder.cmake")
set_tests_properties(cli.run_into_old_setup PROPERTIES FIXTURES_SETUP run_into_old)
undergrowth_cli_test(run_into_an_old_folder_removes_its_outputs 0
  ARGS run "${tiny}" --out "${old_out}" STDOUT "removed 3 files of an earlier run"
  FILES "${old_out}/summary.json" "${old_out}/notes.txt"
  ABSENT "${old_out}/poses_vo.txt" "${old_out}/layer_of_a_newer_version.tif")
set_tests_properties(cli.run_into_an_old_folder_removes_its_outputs PROPERTIES
  FIXTURES_REQUIRED run_into_old)

# World-frame clouds (sensor.frame world, no poses.txt): a survey of a tilted plane with 1 cm
# noise (tests/support/world_survey.hpp) in one and in two .xyz files, with the plane as truth.
# The map rests on the prior model, which sits ~15 mm below bare points (RMSE 19 mm measured,
# the per-cell median's 5.7 mm): RMSE < 25 mm. Georeferenced origins need a reader that returns
# one (float .xyz/.ply cannot hold 5.4e6 m); run_pipeline_test covers them with such clouds.
add_executable(make_world_survey apps/make_world_survey.cpp)
target_link_libraries(make_world_survey PRIVATE undergrowth_test_support)
target_link_libraries(make_world_survey PRIVATE undergrowth_dataset)
undergrowth_target_defaults(make_world_survey)
set(world_dir "${cli_dir}/world_survey")
add_test(NAME cli.run_world_setup COMMAND make_world_survey "${world_dir}")
set_tests_properties(cli.run_world_setup PROPERTIES FIXTURES_SETUP world_survey)
foreach(parts one two)
  undergrowth_cli_test(run_world_frame_survey_in_${parts}_files 0
    ARGS run "${world_dir}/${parts}" --out "${world_dir}/${parts}_out" --seed 3
    STDERR "undergrowth: warning: clouds in the world frame: no trajectory, the height model is the prior model \\(no wheel contact\\)"
    STDOUT "proposed +-[0-9]+\\.[0-9] +(1?[0-9]|2[0-4])\\.[0-9] "
    FILES "${world_dir}/${parts}_out/metrics.json" "${world_dir}/${parts}_out/ground.tif"
          "${world_dir}/${parts}_out/ground.yaml" "${world_dir}/${parts}_out/summary.json")
  set_tests_properties(cli.run_world_frame_survey_in_${parts}_files PROPERTIES
    FIXTURES_REQUIRED world_survey)
endforeach()
# A world-frame dataset with a trajectory is contradictory: exit 1, naming poses.txt.
set(world_poses "${cli_dir}/world_with_poses")
file(REMOVE_RECURSE "${world_poses}")
file(WRITE "${world_poses}/dataset.yaml"
     "format: undergrowth-dataset/1\nsensor:\n  type: points\n  frame: world\n")
file(WRITE "${world_poses}/clouds/a.xyz" "0 0 0\n1 1 0\n")
file(WRITE "${world_poses}/poses.txt" "0 0 0 0 0 0 0 1\n")
undergrowth_cli_test(run_rejects_poses_for_world_frame_clouds 1
  ARGS run "${world_poses}" --out "${world_poses}_out"
  STDERR "poses\\.txt: present, but dataset\\.yaml says sensor\\.frame: world"
  ABSENT "${world_poses}_out/ground.tif")

# The `run` pipeline at library level (georeferenced and off-lattice copies of tiny_stubble,
# the run's warnings, summary.json, the output folder): the CLI's pipeline sources compiled in.
find_package(fmt 9 REQUIRED)
find_package(yaml-cpp REQUIRED)
set(cli_src "${PROJECT_SOURCE_DIR}/apps/cli")
undergrowth_add_test(run_pipeline_test apps/run_pipeline_test.cpp apps/outlier_robustness_test.cpp
  apps/speed_limits_on_estimates_test.cpp)
target_include_directories(run_pipeline_test PRIVATE "${cli_src}")
target_link_libraries(run_pipeline_test PRIVATE undergrowth_cli_run undergrowth_dataset undergrowth_adapters
  undergrowth_render undergrowth_sim fmt::fmt yaml-cpp)

if(UNDERGROWTH_INSTALL)
  # The package installs the documentation: README.md and docs/ (whose paths README.md links).
  set(doc_prefix "${cli_dir}/install_docs")
  set(doc_dir "${doc_prefix}/${CMAKE_INSTALL_DOCDIR}")
  add_test(NAME package.install_docs_clean COMMAND "${CMAKE_COMMAND}" -E rm -rf "${doc_prefix}")
  set_tests_properties(package.install_docs_clean PROPERTIES FIXTURES_SETUP install_docs)
  add_test(NAME package.installs_the_docs
    COMMAND "${CMAKE_COMMAND}" -DEXPECT_RC=0
            "-DEXPECT_FILES=${doc_dir}/README.md|${doc_dir}/docs/outputs.md|${doc_dir}/docs/dataset-format.md|${doc_dir}/docs/config.md"
            -DABSENT_FILES= -P "${expect}"
            -- "${CMAKE_COMMAND}" --install "${PROJECT_BINARY_DIR}" --prefix "${doc_prefix}")
  set_tests_properties(package.installs_the_docs PROPERTIES FIXTURES_REQUIRED install_docs)
endif()

# Memory checks and LAS clouds in dataset folders: the memory estimate (apps/cli/memory_estimate)
# and the pipeline on .las copies of tiny_stubble and of a world-frame survey, in the pipeline
# test's executable (which compiles the CLI's pipeline sources).
target_sources(run_pipeline_test PRIVATE apps/memory_estimate_test.cpp apps/las_dataset_test.cpp)
# `run` on .las frames (tests/support/las_writer.hpp): a truncated frame and a .laz frame each
# stop the run with exit 1 and one message that starts with the frame's path.
add_executable(make_las_datasets apps/make_las_datasets.cpp)
target_link_libraries(make_las_datasets PRIVATE undergrowth_test_support)
target_link_libraries(make_las_datasets PRIVATE undergrowth::io)
undergrowth_target_defaults(make_las_datasets)
set(las_dir "${cli_dir}/las")
add_test(NAME cli.run_las_setup COMMAND make_las_datasets "${tiny}" "${las_dir}")
set_tests_properties(cli.run_las_setup PROPERTIES FIXTURES_SETUP las_datasets)
undergrowth_cli_test(run_reads_las_frames 0
  ARGS run "${las_dir}/tiny_las" --out "${las_dir}/tiny_las_out" --seed 3
  STDOUT "run: 20 frames \\(0 skipped\\).*proposed" FILES "${las_dir}/tiny_las_out/summary.json")
undergrowth_cli_test(run_stops_on_a_truncated_las_frame 1
  ARGS run "${las_dir}/truncated" --out "${las_dir}/truncated_out"
  STDERR "^undergrowth: error: [^\n]*truncated/clouds/000002\\.las: [^\n]*\n$"
  ABSENT "${las_dir}/truncated_out/summary.json")
undergrowth_cli_test(run_rejects_a_laz_frame 1
  ARGS run "${las_dir}/laz" --out "${las_dir}/laz_out"
  STDERR "^undergrowth: error: [^\n]*laz/clouds/000002\\.laz: compressed LAS \\(LAZ\\) is not supported[^\n]*\n$"
  ABSENT "${las_dir}/laz_out/summary.json")
set_tests_properties(cli.run_reads_las_frames cli.run_stops_on_a_truncated_las_frame
                     cli.run_rejects_a_laz_frame PROPERTIES FIXTURES_REQUIRED las_datasets)

# GeoTIFF output, read back by GDAL's tools (gdal-bin) as a GIS would: the EPSG code of --crs or
# of dataset.yaml's crs, a positive y pixel size, ground.yaml's extent, and a value sampled at a
# world position equal to the pixel ground.yaml puts there (tests/apps/geotiff_check.py).
find_program(UNDERGROWTH_GDALINFO gdalinfo)
find_package(Python 3 QUIET COMPONENTS Interpreter)
if(NOT UNDERGROWTH_GDALINFO OR NOT Python_Interpreter_FOUND)
  message(FATAL_ERROR "The GeoTIFF tests need gdalinfo and python3 (Debian: apt-get install "
                      "gdal-bin python3)")
endif()
undergrowth_cli_test(run_writes_geotiff_with_the_crs_flag 0
  ARGS run "${tiny}" --out "${cli_dir}/geo_flag" --crs EPSG:32632 --quiet
  FILES "${cli_dir}/geo_flag/ground.tif")
set_tests_properties(cli.run_writes_geotiff_with_the_crs_flag PROPERTIES FIXTURES_SETUP geo_flag)
add_test(NAME cli.geotiff_read_by_gdal_with_the_crs_flag
         COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/apps/geotiff_check.py"
                 "${cli_dir}/geo_flag" 32632)
set_tests_properties(cli.geotiff_read_by_gdal_with_the_crs_flag PROPERTIES
  FIXTURES_REQUIRED geo_flag)
broken_copy(crs_key)  # not broken: the tiny dataset with a crs key
file(APPEND "${broken}/dataset.yaml" "crs: EPSG:2193\n")
undergrowth_cli_test(run_writes_geotiff_with_the_dataset_crs 0
  ARGS run "${broken}" --out "${broken}_out" --quiet FILES "${broken}_out/ground.tif")
set_tests_properties(cli.run_writes_geotiff_with_the_dataset_crs PROPERTIES
  FIXTURES_SETUP geo_key)
add_test(NAME cli.geotiff_read_by_gdal_with_the_dataset_crs
         COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/apps/geotiff_check.py"
                 "${broken}_out" 2193)
set_tests_properties(cli.geotiff_read_by_gdal_with_the_dataset_crs PROPERTIES
  FIXTURES_REQUIRED geo_key)
undergrowth_cli_test(run_rejects_a_bad_crs_flag 1
  ARGS run "${tiny}" --out "${cli_dir}/geo_bad" --crs UTM32N
  STDERR "--crs: expected a CRS as EPSG:<code>.*got 'UTM32N'" ABSENT "${cli_dir}/geo_bad")
broken_copy(crs)
file(APPEND "${broken}/dataset.yaml" "crs: UTM 32N\n")
undergrowth_cli_test(run_rejects_a_bad_crs_key 1
  ARGS run "${broken}" --out "${broken}_out"
  STDERR "dataset\\.yaml.*crs.*expected a projected CRS as EPSG:<code>")
