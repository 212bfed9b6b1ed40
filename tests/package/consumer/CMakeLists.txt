# A project that uses gmapp the ways the README's "Install" section gives: find_package against an
# install prefix (CMAKE_PREFIX_PATH) or a build tree (-Dgmapp_DIR), or add_subdirectory of the
# source tree (-DGMAPP_CONSUMER_ADD_SUBDIRECTORY=<gmapp source>). tests/package builds and runs it.
cmake_minimum_required(VERSION 3.22)
project(gmapp_consumer LANGUAGES CXX)

set(GMAPP_CONSUMER_ADD_SUBDIRECTORY "" CACHE PATH "gmapp's source tree, to add_subdirectory instead of find_package")
if(GMAPP_CONSUMER_ADD_SUBDIRECTORY)
  add_subdirectory(${GMAPP_CONSUMER_ADD_SUBDIRECTORY} gmapp)
else()
  find_package(gmapp 0.1 REQUIRED)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE gmapp::gmapp)
