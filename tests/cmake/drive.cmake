# `undergrowth drive`: the closed-loop speed-control experiment (paper 4.2), compiled in
# undergrowth_experiments (apps/experiments) over the simulator.
undergrowth_add_test(drive_test apps/drive_test.cpp)
target_link_libraries(drive_test PRIVATE undergrowth_experiments)

# The command rejects bad options before doing any work: CLI11's range checks (exit code != 0)
# and the experiment's own validation (exit 1).
add_test(NAME drive.cli_rejects_zero_speed
         COMMAND undergrowth_cli drive --out "${CMAKE_CURRENT_BINARY_DIR}/drive_bad" --speed 0)
add_test(NAME drive.cli_rejects_unknown_speed_above_planner
         COMMAND undergrowth_cli drive --out "${CMAKE_CURRENT_BINARY_DIR}/drive_bad" --speed 2
                 --unknown-speed 3)
add_test(NAME drive.cli_requires_out COMMAND undergrowth_cli drive)
set_tests_properties(drive.cli_rejects_zero_speed drive.cli_rejects_unknown_speed_above_planner
                     drive.cli_requires_out PROPERTIES WILL_FAIL TRUE)
