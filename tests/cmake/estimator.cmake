# estimator tests: registered here by the owner of this area.
# Model construction and the online estimator (owner: model): height model, wheel-contact model
# builder, OnlineGroundEstimator.
undergrowth_add_test(model_test
  unit/height_model_test.cpp
  unit/wheel_contact_model_builder_test.cpp
  unit/online_estimator_test.cpp)
# GroundGrid and its Metropolis-within-Gibbs sampler (owner: sampler).
undergrowth_add_test(ground_grid_test
  unit/ground_grid_test.cpp)
