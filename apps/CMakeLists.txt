# Everything that touches OpenCV, fmt, CLI11, yaml-cpp or dataset layouts. Nothing here is part of
# the exported package interface.
find_package(fmt 9 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d)

add_subdirectory(dataset)   # undergrowth_dataset: dataset folders, rasters, atomic output
add_subdirectory(render)    # undergrowth_render: maps and figures
add_subdirectory(sim)       # undergrowth_sim: the field simulator
add_subdirectory(adapters)  # undergrowth_adapters: stereo and visual-odometry front ends
add_subdirectory(experiments)  # undergrowth_experiments: the paper's experiments on the simulator
add_subdirectory(cli)       # the `undergrowth` executable

# The Python module (apps/python): ON when pybind11 is found (Debian: pybind11-dev python3-dev
# python3-numpy). Not with sanitizers: an instrumented module cannot be imported by python3.
# pybind11 through CMake's FindPython (Python_EXECUTABLE picks the interpreter; the module is
# built for that one).
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(pybind11_FOUND AND NOT UNDERGROWTH_SANITIZE)
  set(undergrowth_python_default ON)
else()
  set(undergrowth_python_default OFF)
endif()
option(UNDERGROWTH_BUILD_PYTHON "Build the Python module (pybind11)" ${undergrowth_python_default})
if(UNDERGROWTH_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "UNDERGROWTH_BUILD_PYTHON needs pybind11 (Debian: apt-get install "
                        "pybind11-dev python3-dev python3-numpy), or set it OFF")
  endif()
  add_subdirectory(python)  # undergrowth_python: `import undergrowth`
  # For the python3-undergrowth package's Depends (cmake/UndergrowthPackaging.cmake).
  math(EXPR next_minor "${Python_VERSION_MINOR} + 1")
  set(UNDERGROWTH_PYTHON_VERSION "${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}" CACHE INTERNAL
      "Python version the module is built for")
  set(UNDERGROWTH_PYTHON_NEXT_VERSION "${Python_VERSION_MAJOR}.${next_minor}" CACHE INTERNAL
      "The next Python minor version (the module does not load there)")
endif()
message(STATUS "Undergrowth: Python module ${UNDERGROWTH_BUILD_PYTHON}")
