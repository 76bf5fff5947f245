# Field simulator (apps/sim): terrain, vegetation, ray casting, stereo model, vehicle, routes,
# simulated datasets. Owner: simulator area.
undergrowth_add_test(sim_test apps/sim_test.cpp)
target_link_libraries(sim_test PRIVATE undergrowth_sim undergrowth_dataset)
