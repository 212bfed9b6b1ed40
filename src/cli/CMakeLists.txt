# The commands as functions (gmapp_commands: each command's options and the JSON it prints, shared
# by the gmapp tool and the Python module) and the gmapp tool itself.
find_package(CLI11 REQUIRED)
add_library(gmapp_commands STATIC forces.cpp plan.cpp control.cpp perceive.cpp)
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
