# The commands as functions (gmapp_commands: each command's options and the JSON it prints, shared
# by the gmapp tool and the Python module) and the gmapp tool itself.
find_package(CLI11 REQUIRED)
add_library(gmapp_commands STATIC forces.cpp plan.cpp control.cpp perceive.cpp bench.cpp robot.cpp)
target_include_directories(gmapp_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(gmapp_commands PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(gmapp_commands PUBLIC gmapp nlohmann_json::nlohmann_json CLI11::CLI11)
if(GMAPP_BUILD_TOOLS)
  add_executable(gmapp_cli main.cpp)
  set_target_properties(gmapp_cli PROPERTIES OUTPUT_NAME gmapp RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  target_compile_options(gmapp_cli PRIVATE ${GMAPP_WARNINGS})
  target_link_libraries(gmapp_cli PRIVATE gmapp_commands)
  install(TARGETS gmapp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# The HTML report (docs/report.md) bundles Debian's three.js and Chart.js (libjs-three,
# libjs-chart.js) into the tool at build time; without them --report says what to install.
find_file(GMAPP_THREE_JS three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH)
find_file(GMAPP_CHART_JS chart.min.js PATHS /usr/share/javascript/chart.js NO_DEFAULT_PATH)
target_sources(gmapp_commands PRIVATE report.cpp trace.cpp)
if(GMAPP_THREE_JS AND GMAPP_CHART_JS)
  set(_assets ${CMAKE_CURRENT_BINARY_DIR}/report_assets.inc)
  set(_js ${CMAKE_CURRENT_SOURCE_DIR}/report/report.js)
  set(_css ${CMAKE_CURRENT_SOURCE_DIR}/report/report.css)
  add_custom_command(OUTPUT ${_assets}
                     COMMAND ${CMAKE_COMMAND} -DOUT=${_assets} -DTHREE=${GMAPP_THREE_JS} -DCHART=${GMAPP_CHART_JS} -DJS=${_js}
                             -DCSS=${_css} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_report.cmake
                     DEPENDS ${GMAPP_THREE_JS} ${GMAPP_CHART_JS} ${_js} ${_css} ${CMAKE_CURRENT_SOURCE_DIR}/embed_report.cmake
                     COMMENT "Embedding the report's three.js, Chart.js and report.js")
  target_sources(gmapp_commands PRIVATE ${_assets})
  target_include_directories(gmapp_commands PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
  target_compile_definitions(gmapp_commands PRIVATE GMAPP_WITH_REPORT=1)
  set_source_files_properties(report.cpp PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings OBJECT_DEPENDS ${_assets})
else()
  message(STATUS "gmapp: no HTML report (--report): install libjs-three and libjs-chart.js")
endif()
