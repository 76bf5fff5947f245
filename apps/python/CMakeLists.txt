# `import undergrowth`: the Python module (pybind11 and numpy from Debian: pybind11-dev,
# python3-numpy). Built into the build tree as apps/python/undergrowth.cpython-*.so; installed
# into UNDERGROWTH_PYTHON_INSTALL_DIR. The static libraries it links are compiled
# position-independent for it.
pybind11_add_module(undergrowth_python MODULE
  module.cpp
  params_bindings.cpp
  estimator_bindings.cpp
  dataset_bindings.cpp
  speed_limiter_bindings.cpp)
set_target_properties(undergrowth_python PROPERTIES OUTPUT_NAME undergrowth)
target_link_libraries(undergrowth_python PRIVATE
  undergrowth::undergrowth undergrowth::io undergrowth_dataset undergrowth_cli_config)
undergrowth_target_defaults(undergrowth_python)
foreach(lib undergrowth_io undergrowth_dataset undergrowth_cli_config undergrowth_adapters)
  set_property(TARGET ${lib} PROPERTY POSITION_INDEPENDENT_CODE ON)
endforeach()
# Debian's path for distribution modules (the python3-undergrowth package installs there).
set(UNDERGROWTH_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where `install` puts the Python module, relative to the install prefix")
if(UNDERGROWTH_INSTALL)
  install(TARGETS undergrowth_python LIBRARY DESTINATION "${UNDERGROWTH_PYTHON_INSTALL_DIR}"
          COMPONENT python)
endif()
