# The package as a user finds it: tests/package/consumer (the README's "Use" snippet) configured,
# built and run against (a) the install tree, (b) the build tree, (c) add_subdirectory of the
# source tree and (d) pkg-config, in this build's configuration (run.cmake does each way; the
# consumer only is compiled, except under add_subdirectory, which builds the library again).
find_program(GMAPP_PKG_CONFIG NAMES pkg-config pkgconf)
set(_work ${CMAKE_CURRENT_BINARY_DIR})
set(_pkg_args
  -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DBINARY_DIR=${PROJECT_BINARY_DIR}
  -DWORK_DIR=${_work}
  -DPREFIX=${_work}/prefix
  -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
  -DGENERATOR=${CMAKE_GENERATOR}
  -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
  -DBUILD_TYPE=$<CONFIG>
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DCUDA_COMPILER=${CMAKE_CUDA_COMPILER}
  -DCUDA_ARCHITECTURES=${CMAKE_CUDA_ARCHITECTURES}
  -DCCACHE=${GMAPP_CCACHE}
  -DPKG_CONFIG=${GMAPP_PKG_CONFIG}
  -DWITH_CUDA=${GMAPP_WITH_CUDA}
  -DWITH_FCL=${GMAPP_WITH_FCL}
  -DWITH_TIFF=${GMAPP_WITH_TIFF}
  -DWITH_LZF=${GMAPP_WITH_LZF}
  -DWITH_URDF=${GMAPP_WITH_URDF}
  -DVERSION=${PROJECT_VERSION})
foreach(way readme install find_package build_tree add_subdirectory pkg_config)
  add_test(NAME package_${way} COMMAND ${CMAKE_COMMAND} ${_pkg_args} -DWAY=${way} -P ${CMAKE_CURRENT_SOURCE_DIR}/run.cmake)
  set_tests_properties(package_${way} PROPERTIES LABELS cpu)
endforeach()
# One install (into build/tests/package/prefix) for the two ways that read it.
set_tests_properties(package_install PROPERTIES FIXTURES_SETUP gmapp_package_prefix)
set_tests_properties(package_find_package package_pkg_config PROPERTIES FIXTURES_REQUIRED gmapp_package_prefix)
# add_subdirectory compiles the library (ccache makes a rebuild quick) with two jobs.
set_tests_properties(package_add_subdirectory PROPERTIES PROCESSORS 2 TIMEOUT 1800)
