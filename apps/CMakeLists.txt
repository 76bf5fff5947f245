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
# ROS 1 (apps/ros, apps/ros_node): ON when Debian's ROS 1 packages are found (scripts/setup.sh
# installs them). Not with sanitizers (the ROS libraries are not instrumented). Debian lays out
# pluginlib and class_loader, which rosbag/bag.h includes, the ROS 2 way (include/<pkg>/<pkg>/),
# so those folders are added by hand; its rosbag_storage.pc cannot be used (it names a pluginlib.pc
# that does not exist).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(UNDERGROWTH_ROSCPP QUIET IMPORTED_TARGET roscpp tf2)
endif()
find_library(UNDERGROWTH_ROSBAG_STORAGE_LIBRARY rosbag_storage)
find_library(UNDERGROWTH_ROSLZ4_LIBRARY roslz4)
find_path(UNDERGROWTH_ROSBAG_INCLUDE_DIR rosbag/bag.h)
find_path(UNDERGROWTH_PLUGINLIB_INCLUDE_DIR pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
find_path(UNDERGROWTH_CLASS_LOADER_INCLUDE_DIR class_loader/multi_library_class_loader.hpp
          PATH_SUFFIXES class_loader)
find_path(UNDERGROWTH_RCPPUTILS_INCLUDE_DIR rcpputils/shared_library.hpp PATH_SUFFIXES rcpputils)
find_path(UNDERGROWTH_RCUTILS_INCLUDE_DIR rcutils/types.h PATH_SUFFIXES rcutils)
find_path(UNDERGROWTH_AMENT_INDEX_INCLUDE_DIR ament_index_cpp/get_package_prefix.hpp
          PATH_SUFFIXES ament_index_cpp)
find_path(UNDERGROWTH_MSGS_INCLUDE_DIR sensor_msgs/PointCloud2.h)
find_path(UNDERGROWTH_NAV_MSGS_INCLUDE_DIR nav_msgs/Odometry.h)
find_path(UNDERGROWTH_TF2_ROS_INCLUDE_DIR tf2_ros/transform_listener.h)
find_path(UNDERGROWTH_DIAGNOSTIC_MSGS_INCLUDE_DIR diagnostic_msgs/DiagnosticArray.h)
set(undergrowth_ros_parts UNDERGROWTH_ROSCPP_FOUND UNDERGROWTH_ROSBAG_STORAGE_LIBRARY
    UNDERGROWTH_ROSLZ4_LIBRARY UNDERGROWTH_ROSBAG_INCLUDE_DIR UNDERGROWTH_PLUGINLIB_INCLUDE_DIR
    UNDERGROWTH_CLASS_LOADER_INCLUDE_DIR UNDERGROWTH_RCPPUTILS_INCLUDE_DIR
    UNDERGROWTH_RCUTILS_INCLUDE_DIR UNDERGROWTH_AMENT_INDEX_INCLUDE_DIR UNDERGROWTH_MSGS_INCLUDE_DIR
    UNDERGROWTH_NAV_MSGS_INCLUDE_DIR UNDERGROWTH_TF2_ROS_INCLUDE_DIR
    UNDERGROWTH_DIAGNOSTIC_MSGS_INCLUDE_DIR)
set(undergrowth_ros_found ON)
set(undergrowth_ros_missing "")
foreach(part IN LISTS undergrowth_ros_parts)
  if(NOT ${part})
    set(undergrowth_ros_found OFF)
    list(APPEND undergrowth_ros_missing ${part})
  endif()
endforeach()
if(undergrowth_ros_found AND NOT UNDERGROWTH_SANITIZE)
  set(undergrowth_ros_default ON)
else()
  set(undergrowth_ros_default OFF)
endif()
option(UNDERGROWTH_BUILD_ROS "Build ROS 1 bag input/output and the ROS node (apps/ros, apps/ros_node)"
       ${undergrowth_ros_default})
if(UNDERGROWTH_BUILD_ROS)
  if(NOT undergrowth_ros_found)
    message(FATAL_ERROR "UNDERGROWTH_BUILD_ROS needs Debian's ROS 1 packages (missing: "
                        "${undergrowth_ros_missing}; apt-get install ros-base-dev librosbag-dev "
                        "libtf2-ros-dev libsensor-msgs-dev libnav-msgs-dev libstd-msgs-dev "
                        "libtf2-msgs-dev libdiagnostic-msgs-dev python3-rosmaster), or set it OFF")
  endif()
  add_library(undergrowth_ros1_deps INTERFACE)
  add_library(undergrowth::ros1_deps ALIAS undergrowth_ros1_deps)
  target_include_directories(undergrowth_ros1_deps SYSTEM INTERFACE
    "${UNDERGROWTH_ROSBAG_INCLUDE_DIR}" "${UNDERGROWTH_PLUGINLIB_INCLUDE_DIR}"
    "${UNDERGROWTH_CLASS_LOADER_INCLUDE_DIR}" "${UNDERGROWTH_RCPPUTILS_INCLUDE_DIR}"
    "${UNDERGROWTH_RCUTILS_INCLUDE_DIR}" "${UNDERGROWTH_AMENT_INDEX_INCLUDE_DIR}"
    "${UNDERGROWTH_MSGS_INCLUDE_DIR}" "${UNDERGROWTH_NAV_MSGS_INCLUDE_DIR}"
    "${UNDERGROWTH_TF2_ROS_INCLUDE_DIR}")
  target_link_libraries(undergrowth_ros1_deps INTERFACE PkgConfig::UNDERGROWTH_ROSCPP
    "${UNDERGROWTH_ROSBAG_STORAGE_LIBRARY}" "${UNDERGROWTH_ROSLZ4_LIBRARY}")
  add_subdirectory(ros)       # undergrowth_ros: PointCloud2 views, bag input and output
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/ros_node/CMakeLists.txt")
    add_subdirectory(ros_node)  # undergrowth_node
  endif()
endif()
message(STATUS "Undergrowth: ROS 1 bag input/output and node ${UNDERGROWTH_BUILD_ROS}")

add_subdirectory(cli)       # the `undergrowth` executable

# The Python module (apps/python): ON when pybind11 is found (Debian: pybind11-dev python3-dev
# python3-numpy). Not with sanitizers: an instrumented module cannot be imported by python3.
# pybind11 through CMake's FindPython (Python_EXECUTABLE picks the interpreter; the module is
# built for that one).
set(PYBIND11_FINDPYTHON ON)
# Debian's interpreter by default (python3-numpy, python3-pytest and the python3-undergrowth
# package are for it), not whatever python3 comes first on PATH (a pyenv or venv shim).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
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
