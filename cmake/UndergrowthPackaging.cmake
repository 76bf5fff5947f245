# Debian packages (CPack DEB, one package per install component), built by scripts/package.sh:
#   libundergrowth-dev   component dev:    headers, the compiled libraries, the CMake package
#   undergrowth          component cli:    /usr/bin/undergrowth
#   python3-undergrowth  component python: the `undergrowth` module in /usr/lib/python3/dist-packages
# Installed under /usr whatever CMAKE_INSTALL_PREFIX the build was configured with. Depends on
# Debian 12 package names: the shared libraries' packages come from dpkg-shlibdeps (dpkg-dev),
# the rest is listed here.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME undergrowth)
set(CPACK_PACKAGE_VENDOR "Undergrowth developers")
set(CPACK_PACKAGE_CONTACT "Undergrowth developers <undergrowth@users.noreply.github.com>")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Ground height hidden under vegetation from point clouds, and safe speeds over it")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_COMPONENTS_ALL dev cli)
if(UNDERGROWTH_BUILD_PYTHON)
  list(APPEND CPACK_COMPONENTS_ALL python)
endif()

set(CPACK_DEBIAN_DEV_PACKAGE_NAME libundergrowth-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4)")
set(CPACK_COMPONENT_DEV_DESCRIPTION
    "Undergrowth C++ library: headers, static libraries and the CMake package (find_package)")

set(CPACK_DEBIAN_CLI_PACKAGE_NAME undergrowth)
set(CPACK_COMPONENT_CLI_DESCRIPTION
    "Undergrowth command line: run the ground estimator on dataset folders, simulate, evaluate")

set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-undergrowth)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS
    "python3 (>= ${UNDERGROWTH_PYTHON_VERSION}), python3 (<< ${UNDERGROWTH_PYTHON_NEXT_VERSION}), python3-numpy")
set(CPACK_COMPONENT_PYTHON_DESCRIPTION "Undergrowth Python module (import undergrowth)")

include(CPack)
