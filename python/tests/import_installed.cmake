# ctest python_import_installed: installs the build into a fresh prefix and imports gmapp from there
# with nothing of the build tree on the path (cmake -DBUILD=... -DPREFIX=... -DPYTHON=... -DSITE=... -P).
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${PREFIX} OUTPUT_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH PYTHONPATH=${PREFIX}/${SITE}
                        ${PYTHON} -c "import gmapp, os; f = gmapp._gmapp.__file__; assert f.startswith('${PREFIX}'), f; assert len(gmapp.heuristics()) > 5; print(f)"
                WORKING_DIRECTORY ${PREFIX} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "import gmapp from ${PREFIX}/${SITE} failed (${rc})")
endif()
