# The Python module (docs/python.md): pybind11 over the library and the CLI's command functions.
# Built by the normal build where Python 3 (with numpy) and pybind11 are found; the package is
# assembled in <build>/python/gmapp, so `PYTHONPATH=<build>/python python3 -c "import gmapp"` works
# from the build tree, and installed into the interpreter's platform site directory under the prefix.
# NO_EXTRAS: no link-time optimisation (minutes of serial LTO on CI's two cores for no measured gain).
pybind11_add_module(_gmapp MODULE NO_EXTRAS src/module.cpp src/perception.cpp src/scenes.cpp)
target_link_libraries(_gmapp PRIVATE gmapp gmapp_commands)
target_compile_options(_gmapp PRIVATE ${GMAPP_WARNINGS})
set(_pkg ${CMAKE_BINARY_DIR}/python/gmapp)
set_target_properties(_gmapp PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_pkg})
configure_file(gmapp/__init__.py ${_pkg}/__init__.py COPYONLY)

# Installed under the prefix where the interpreter's prefix scheme puts packages
# (lib/python3.X/site-packages): PYTHONPATH=<prefix>/lib/python3.X/site-packages finds it.
execute_process(COMMAND ${Python3_EXECUTABLE} -c
                "import sysconfig; s = 'posix_prefix' if 'posix_prefix' in sysconfig.get_scheme_names() else None; import os; print(os.path.relpath(sysconfig.get_path('platlib', s, vars={'platbase': '/', 'base': '/'}), '/'))"
                OUTPUT_VARIABLE GMAPP_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
set(GMAPP_PYTHON_INSTALL_DIR ${GMAPP_PYTHON_SITE} CACHE STRING "Where the gmapp package is installed, relative to the prefix")
install(TARGETS _gmapp LIBRARY DESTINATION ${GMAPP_PYTHON_INSTALL_DIR}/gmapp)
install(FILES gmapp/__init__.py DESTINATION ${GMAPP_PYTHON_INSTALL_DIR}/gmapp)

if(GMAPP_BUILD_TESTS)
  add_test(NAME python_tests COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES LABELS cpu TIMEOUT 600
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;GMAPP_CLI=$<TARGET_FILE:gmapp_cli>")
  # The example script, on the Kinect frame of the real-data set where GMAPP_DATA_DIR names it.
  set(_kitchen real/7scenes_redkitchen_frame-000150.depth.png)
  add_test(NAME python_example
           COMMAND sh -c "if [ -n \"$GMAPP_DATA_DIR\" ]; then exec \"$0\" \"$1\" \"$GMAPP_DATA_DIR/${_kitchen}\" 585 585 320 240; else exec \"$0\" \"$1\"; fi"
                   ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/quickstart.py)
  set_tests_properties(python_example PROPERTIES LABELS cpu TIMEOUT 300 ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python")
  add_test(NAME python_import_installed
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/prefix
                   -DPYTHON=${Python3_EXECUTABLE} -DSITE=${GMAPP_PYTHON_INSTALL_DIR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/import_installed.cmake)
  set_tests_properties(python_import_installed PROPERTIES LABELS cpu TIMEOUT 300)
endif()
