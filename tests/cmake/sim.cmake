# Field simulator (apps/sim): terrain, vegetation, ray casting, stereo model, vehicle, routes,
# simulated datasets.
undergrowth_add_test(sim_test apps/sim_test.cpp)
target_link_libraries(sim_test PRIVATE undergrowth_sim undergrowth_dataset)

# `undergrowth simulate` smoke and error tests, through undergrowth_cli_test() of
# tests/cmake/apps.cmake (included before this file).
set(sim_cli_dir "${CMAKE_CURRENT_BINARY_DIR}/sim_cli")
file(MAKE_DIRECTORY "${sim_cli_dir}/not_empty")
file(WRITE "${sim_cli_dir}/not_empty/keep.txt" "a file, so the folder is not empty\n")
add_test(NAME cli.simulate_clean COMMAND "${CMAKE_COMMAND}" -E rm -rf "${sim_cli_dir}/out")
set_tests_properties(cli.simulate_clean PROPERTIES FIXTURES_SETUP sim_cli_out)
undergrowth_cli_test(simulate_writes_a_dataset 0
  ARGS simulate "${sim_cli_dir}/out" --seed 3 --frames 2 --ray-step 16 --start-frame 30
  STDOUT "2 frames"
  FILES "${sim_cli_dir}/out/clouds/000001.ply")  # dataset.yaml is written last; `run` reads it
set_tests_properties(cli.simulate_writes_a_dataset PROPERTIES FIXTURES_REQUIRED sim_cli_out)
undergrowth_cli_test(simulate_rejects_an_unknown_scenario 1
  ARGS simulate "${sim_cli_dir}/never" --scenario moss
  STDERR "unknown scenario 'moss' \\(known: stubble, bare, grass, tussock, pasture, mixed, slope, rough, lawn\\)")
undergrowth_cli_test(simulate_refuses_a_non_empty_folder 1
  ARGS simulate "${sim_cli_dir}/not_empty" --frames 1
  STDERR "not_empty: exists and is not empty")
undergrowth_cli_test(simulate_rejects_an_unknown_route 105
  ARGS simulate "${sim_cli_dir}/never" --route nowhere)
