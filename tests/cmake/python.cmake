# The Python module (apps/python): pytest over tests/python, with the built module on PYTHONPATH
# and the C++ reference loop (estimator_loop) that the bit-identity test compares against.
add_executable(estimator_loop python/estimator_loop.cpp)
target_link_libraries(estimator_loop PRIVATE undergrowth::undergrowth undergrowth_dataset
                                             undergrowth_cli_config)
undergrowth_target_defaults(estimator_loop)
add_test(NAME python.pytest
         COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                 "${CMAKE_CURRENT_SOURCE_DIR}/python")
set_tests_properties(python.pytest PROPERTIES
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:undergrowth_python>;UNDERGROWTH_ESTIMATOR_LOOP=$<TARGET_FILE:estimator_loop>;UNDERGROWTH_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg")
