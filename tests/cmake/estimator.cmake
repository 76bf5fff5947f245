# Model construction and the online estimator: height model, wheel-contact model builder,
# OnlineGroundEstimator.
undergrowth_add_test(model_test
  unit/height_model_test.cpp
  unit/wheel_contact_model_builder_test.cpp
  unit/wheel_checked_error_test.cpp
  unit/online_estimator_test.cpp)
# GroundGrid (the façade) and its parts: the conditional (Eq. 1-4), the histograms, the cell
# states and bounds, the sampler, and the detail layer (random streams, filters, threads).
undergrowth_add_test(ground_grid_test
  unit/ground_grid_test.cpp
  unit/ground_conditional_test.cpp
  unit/cell_histograms_test.cpp
  unit/cell_states_test.cpp
  unit/ground_sampler_test.cpp
  unit/detail_test.cpp)
# The synthetic field and the reference sampler (tests/support forwards to them).
target_link_libraries(ground_grid_test PRIVATE undergrowth_bench_scenes)
