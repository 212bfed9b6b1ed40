find_package(GTest REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_executable(gmapp_tests
  math/test_motor.cpp
  world/test_world.cpp
  world/test_world_json.cpp
  world/test_far_field.cpp
  heuristics/test_heuristics.cpp
  exec/test_force_engine.cpp
  exec/test_worker_pool.cpp
  exec/test_cluster_plan.cpp
  exec/test_rollout_options.cpp
  planner/test_planner.cpp
  planner/test_ensemble.cpp
  planner/test_realtime.cpp
  planner/test_realtime_faults.cpp
  eval/test_eval.cpp
  eval/test_stats.cpp
  robot/test_panda.cpp
  robot/test_arm_agent.cpp
  robot/test_chain.cpp
  robot/test_chain_arm.cpp
  perception/test_io.cpp
  perception/test_io_limits.cpp
  perception/test_pipeline.cpp
  perception/test_pipeline_data.cpp
)
target_include_directories(gmapp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src/exec
                                               ${PROJECT_SOURCE_DIR}/src/eval ${PROJECT_SOURCE_DIR}/src/cli)
target_compile_options(gmapp_tests PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(gmapp_tests PRIVATE gmapp GTest::gtest GTest::gtest_main Eigen3::Eigen Threads::Threads)
# The reader tests write their own PNG and TIFF files (test_io.cpp).
target_link_libraries(gmapp_tests PRIVATE PNG::PNG)
if(GMAPP_WITH_TIFF)
  target_link_libraries(gmapp_tests PRIVATE TIFF::TIFF)
  target_compile_definitions(gmapp_tests PRIVATE GMAPP_HAVE_TIFF=1)
endif()
if(GMAPP_WITH_LZF)
  target_compile_definitions(gmapp_tests PRIVATE GMAPP_HAVE_LZF=1)
endif()
# Robots from URDF: the real descriptions in ../shared/data/real/robots ($GMAPP_DATA_DIR/real/robots
# where set), KDL as the independent FK and urdfdom to read the shapes the covers must hold.
if(GMAPP_WITH_URDF)
  find_path(GMAPP_KDL_INCLUDE_DIR kdl/chain.hpp)
  find_library(GMAPP_KDL orocos-kdl)
  if(NOT GMAPP_KDL OR NOT GMAPP_KDL_INCLUDE_DIR)
    message(FATAL_ERROR "gmapp: the URDF tests need KDL (liborocos-kdl-dev, scripts/deps), or configure with -DGMAPP_WITH_URDF=OFF")
  endif()
  target_sources(gmapp_tests PRIVATE robot/test_urdf.cpp)
  target_link_libraries(gmapp_tests PRIVATE ${GMAPP_KDL} urdfdom::urdfdom_model)
  # On these two files only, so that the other tests compile alike with and without URDF (ccache).
  set_source_files_properties(robot/test_urdf.cpp PROPERTIES COMPILE_DEFINITIONS
                              "GMAPP_TEST_ROBOTS_DIR=\"${PROJECT_SOURCE_DIR}/../shared/data/real/robots\"")
  if(NOT GMAPP_KDL_INCLUDE_DIR IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)  # -I/usr/include breaks <cstdlib>
    set_property(SOURCE robot/test_urdf.cpp APPEND PROPERTY INCLUDE_DIRECTORIES ${GMAPP_KDL_INCLUDE_DIR})
  endif()
  set_source_files_properties(robot/test_chain.cpp PROPERTIES COMPILE_DEFINITIONS GMAPP_HAVE_URDF=1)
endif()
include(GoogleTest)
gtest_discover_tests(gmapp_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cpu)

if(GMAPP_WITH_CUDA)
  add_executable(gmapp_gpu_tests gpu/test_cuda_forces.cpp gpu/rollout_check.cpp gpu/test_rollout_parity.cpp
                                 gpu/test_rollout_engine.cpp gpu/test_perception_cuda.cpp gpu/test_device_world.cpp)
  target_include_directories(gmapp_gpu_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(gmapp_gpu_tests PRIVATE ${GMAPP_WARNINGS})
  target_link_libraries(gmapp_gpu_tests PRIVATE gmapp GTest::gtest GTest::gtest_main)
  gtest_discover_tests(gmapp_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gpu)
endif()

# Every public header compiles on its own.
file(GLOB_RECURSE GMAPP_PUBLIC_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include/gmapp/*.hpp)
set(_hdr_srcs)
foreach(h IN LISTS GMAPP_PUBLIC_HEADERS)
  string(MAKE_C_IDENTIFIER ${h} id)
  set(f ${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp)
  file(WRITE ${f}.in "#include <${h}>\n#include <${h}>\n")
  configure_file(${f}.in ${f} COPYONLY)
  list(APPEND _hdr_srcs ${f})
endforeach()
add_library(gmapp_header_check OBJECT ${_hdr_srcs})
target_link_libraries(gmapp_header_check PRIVATE gmapp)
target_compile_options(gmapp_header_check PRIVATE ${GMAPP_WARNINGS})

# The command-line tool: exit codes and output.
if(GMAPP_BUILD_TOOLS)
  add_subdirectory(cli)
  # The HTML report in headless Chromium, where this build has the report (src/cli/CMakeLists.txt).
  if(GMAPP_THREE_JS AND GMAPP_CHART_JS AND Python3_EXECUTABLE AND NOT GMAPP_SANITIZE)
    add_subdirectory(report)
  endif()
endif()

# One binary for every x86-64: no code built for one SIMD target may be shared with another.
set(_simd_objs)
foreach(t IN LISTS GMAPP_SIMD_TARGETS)
  list(APPEND _simd_objs $<TARGET_OBJECTS:gmapp_simd_${t}>)
endforeach()
add_test(NAME simd_targets_share_no_code
         COMMAND ${CMAKE_COMMAND} "-DOBJECTS=${_simd_objs}" -DNM=${CMAKE_NM} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_simd_symbols.cmake)
set_tests_properties(simd_targets_share_no_code PROPERTIES LABELS cpu)
