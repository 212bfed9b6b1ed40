cmake_minimum_required(VERSION 3.22)
project(gmapp VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "GPU-accelerated multi-agent reactive motion planning and perception")

include(CheckLanguage)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Release by default for gmapp's own build only: a parent project (add_subdirectory) keeps its own.
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(GMAPP_CCACHE ccache)
if(GMAPP_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${GMAPP_CCACHE})
  set(CMAKE_CUDA_COMPILER_LAUNCHER ${GMAPP_CCACHE})
endif()

# --- options: compile time decides what exists -------------------------------------------------
check_language(CUDA)
set(_cuda_default OFF)
if(CMAKE_CUDA_COMPILER)
  set(_cuda_default ON)
endif()
find_package(fcl QUIET)
set(_fcl_default OFF)
if(fcl_FOUND)
  set(_fcl_default ON)
endif()
option(GMAPP_WITH_CUDA "Build the CUDA backend" ${_cuda_default})
option(GMAPP_WITH_FCL "Use FCL for collision validation" ${_fcl_default})
# On for gmapp's own build, off under add_subdirectory (a parent builds the library only).
option(GMAPP_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(GMAPP_BUILD_BENCHMARKS "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(GMAPP_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(GMAPP_BUILD_TOOLS "Build the gmapp command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(GMAPP_BUILD_FUZZERS "Build the parsers' libFuzzer targets (clang; tests/fuzz, scripts/fuzz)" OFF)
# Sanitizers for the host code (the library, tests, tools): address,undefined or thread, as for
# -fsanitize (scripts/sanitize). The CUDA backend is left out of sanitized builds.
set(GMAPP_SANITIZE "" CACHE STRING "Build the host code with these sanitizers (address,undefined | thread)")

if(GMAPP_WITH_CUDA)
  if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES 90)
  endif()
  enable_language(CUDA)
  set(CMAKE_CUDA_STANDARD 17)
  find_package(CUDAToolkit REQUIRED)
endif()
if(GMAPP_WITH_FCL)
  find_package(fcl REQUIRED)
endif()
find_package(Threads REQUIRED)

set(GMAPP_WARNINGS -Wall -Wextra -Wpedantic)

if(GMAPP_SANITIZE OR GMAPP_BUILD_FUZZERS)
  if(GMAPP_WITH_CUDA)
    message(FATAL_ERROR "gmapp: GMAPP_SANITIZE and GMAPP_BUILD_FUZZERS are for the host code: configure with -DGMAPP_WITH_CUDA=OFF")
  endif()
  set(_san ${GMAPP_SANITIZE})
  if(GMAPP_BUILD_FUZZERS)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "gmapp: GMAPP_BUILD_FUZZERS needs clang (libFuzzer): configure with CXX=clang++")
    endif()
    if(NOT _san)
      set(_san address,undefined)
    endif()
    # Coverage for libFuzzer in every object; the fuzz targets link its main.
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
  # A finding stops the process (a test or a fuzz run fails), with frames to read.
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=${_san})
endif()

# --- the library ----------------------------------------------------------------------------------
add_library(gmapp
  src/world/sphere_world.cpp
  src/world/primitives.cpp
  src/world/grid_index.cpp
  src/world/snapshot.cpp
  src/world/far_field.cpp
  src/heuristics/registry.cpp
  src/exec/policy.cpp
  src/exec/cpu_scalar.cpp
  src/exec/force_engine.cpp
  src/exec/worker_pool.cpp
  src/exec/cluster_plan.cpp
  src/exec/cpu_rollouts.cpp
  src/exec/cpu_forces.cpp
  src/exec/backends.cpp
  src/exec/rollout_options.cpp
  src/io/world_json.cpp
  src/planner/costs.cpp
  src/planner/planner.cpp
  src/planner/ensemble.cpp
  src/planner/realtime.cpp
  src/planner/arm_agent.cpp
  src/robot/chain_arm.cpp
  src/robot/panda.cpp
  src/robot/sphere_cover.cpp
  src/robot/urdf_robot.cpp
  src/eval/scene.cpp
  src/eval/simulate.cpp
  src/eval/stats.cpp
  src/perception/ply.cpp
  src/perception/pcd.cpp
  src/perception/depth.cpp
  src/perception/pipeline.cpp
)
add_library(gmapp::gmapp ALIAS gmapp)
target_include_directories(gmapp PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The private interfaces between the modules (src/exec: the force backends and rollout engines).
target_include_directories(gmapp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/exec)
target_compile_features(gmapp PUBLIC cxx_std_17)
target_compile_options(gmapp PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${GMAPP_WARNINGS}>)
set_target_properties(gmapp PROPERTIES EXPORT_NAME gmapp)

# nlohmann_json parses world files inside the library only (never in public headers).
find_package(nlohmann_json 3.9 REQUIRED)
target_link_libraries(gmapp PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(gmapp PRIVATE Threads::Threads)
# Eigen (header-only) does the arm's linear algebra inside the library (src/robot) only.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(gmapp PRIVATE Eigen3::Eigen)
# The perception readers (src/perception only): libpng and libtiff decode depth images, liblzf the
# binary_compressed PCD payload (docs/dependencies.md says why these rather than own decoders).
find_package(PNG REQUIRED)
target_link_libraries(gmapp PRIVATE PNG::PNG)
# Either may be turned off where the library is missing (the GPU machine has neither): the reader then
# refuses that format with an error saying so.
option(GMAPP_WITH_TIFF "Read TIFF depth images through libtiff" ON)
option(GMAPP_WITH_LZF "Read binary_compressed PCD files through liblzf" ON)
if(GMAPP_WITH_TIFF)
  find_package(TIFF REQUIRED)
  target_link_libraries(gmapp PRIVATE TIFF::TIFF)
  target_compile_definitions(gmapp PRIVATE GMAPP_HAVE_TIFF=1)
endif()
if(GMAPP_WITH_LZF)
  find_path(GMAPP_LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf)
  find_library(GMAPP_LZF lzf)
  if(NOT GMAPP_LZF OR NOT GMAPP_LZF_INCLUDE_DIR)
    message(FATAL_ERROR "gmapp: liblzf not found (lzf.h: ${GMAPP_LZF_INCLUDE_DIR}, library: ${GMAPP_LZF}); "
                        "install liblzf-dev (scripts/deps), set GMAPP_LZF_INCLUDE_DIR and GMAPP_LZF, "
                        "or configure with -DGMAPP_WITH_LZF=OFF")
  endif()
  if(NOT TARGET gmapp::lzf)
    add_library(gmapp::lzf UNKNOWN IMPORTED)
    set_target_properties(gmapp::lzf PROPERTIES IMPORTED_LOCATION "${GMAPP_LZF}"
                                                INTERFACE_INCLUDE_DIRECTORIES "${GMAPP_LZF_INCLUDE_DIR}")
  endif()
  target_link_libraries(gmapp PRIVATE gmapp::lzf)
  target_compile_definitions(gmapp PRIVATE GMAPP_HAVE_LZF=1)
endif()

# Robots from URDF (src/robot, docs/robot.md): urdfdom parses the URDF, yaml-cpp reads cuRobo's sphere
# files, assimp the collision meshes (docs/dependencies.md). Off where they are missing (the GPU
# machine has none): load_urdf then says that this build has no URDF support.
option(GMAPP_WITH_URDF "Read robots from URDF (urdfdom, yaml-cpp, assimp)" ON)
if(GMAPP_WITH_URDF)
  find_package(urdfdom QUIET)
  find_package(yaml-cpp QUIET)
  find_package(assimp QUIET)
  set(_urdf_missing)
  if(NOT urdfdom_FOUND)
    list(APPEND _urdf_missing "urdfdom (liburdfdom-dev)")
  endif()
  if(NOT yaml-cpp_FOUND)
    list(APPEND _urdf_missing "yaml-cpp (libyaml-cpp-dev)")
  endif()
  if(NOT assimp_FOUND)
    list(APPEND _urdf_missing "assimp (libassimp-dev)")
  endif()
  if(_urdf_missing)
    list(JOIN _urdf_missing ", " _urdf_missing)
    message(FATAL_ERROR "gmapp: GMAPP_WITH_URDF needs ${_urdf_missing}: install them (scripts/deps) "
                        "or configure with -DGMAPP_WITH_URDF=OFF")
  endif()
  target_sources(gmapp PRIVATE src/robot/urdf.cpp src/robot/sphere_file.cpp src/robot/mesh_file.cpp)
  target_link_libraries(gmapp PRIVATE urdfdom::urdfdom_model yaml-cpp assimp::assimp)
else()
  target_sources(gmapp PRIVATE src/robot/urdf_stub.cpp)
endif()

# SIMD loops: one object library per instruction set, flags private to these files; the best one
# is picked at run time, so one binary runs on any x86-64.
set(GMAPP_SIMD_TARGETS sse2)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set(GMAPP_SIMD_FLAGS_avx2 -mavx2 -mfma)
  set(GMAPP_SIMD_FLAGS_avx512 -mavx512f -mavx512vl -mavx512bw -mavx512dq -mavx2 -mfma -mprefer-vector-width=512)
  list(APPEND GMAPP_SIMD_TARGETS avx2 avx512)
endif()
foreach(t IN LISTS GMAPP_SIMD_TARGETS)
  add_library(gmapp_simd_${t} OBJECT src/exec/simd_kernels.cpp)
  target_include_directories(gmapp_simd_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src/exec)
  target_compile_definitions(gmapp_simd_${t} PRIVATE GMAPP_SIMD_NS=${t})
  # GCC 12's AVX-512 intrinsics headers warn about their own _mm512_undefined_* inside libstdc++'s
  # simd; the warning is in the system header, not in gmapp.
  target_compile_options(gmapp_simd_${t} PRIVATE ${GMAPP_WARNINGS} ${GMAPP_SIMD_FLAGS_${t}}
                         $<$<STREQUAL:${t},avx512>:-Wno-uninitialized -Wno-maybe-uninitialized>)
  target_sources(gmapp PRIVATE $<TARGET_OBJECTS:gmapp_simd_${t}>)
  if(NOT t STREQUAL "sse2")
    string(TOUPPER ${t} T)
    target_compile_definitions(gmapp PRIVATE GMAPP_HAVE_${T}_TARGET)
  endif()
endforeach()

if(GMAPP_WITH_CUDA)
  target_sources(gmapp PRIVATE cuda/device.cu cuda/world.cu cuda/device_snapshot.cu cuda/forces.cu
                             cuda/rollout/engine.cu cuda/rollout/kernels.cu cuda/rollout/kernels_fast.cu
                             cuda/perception.cu)
  target_include_directories(gmapp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/exec ${CMAKE_CURRENT_SOURCE_DIR}/cuda
                                           ${CMAKE_CURRENT_SOURCE_DIR}/src/perception)
  # The rollouts are compared with the CPU planner's over 200 steps: no contraction into FMAs, so
  # the integration rounds like the host code (which is compiled without FMA).
  # The perception kernels likewise, so that they find the CPU pipeline's voxels bit for bit, and the
  # device-built snapshot, whose neighbour distances must round like WorldSnapshot's.
  set(GMAPP_CUDA_IEEE_FLAGS "--fmad=false")
  set(GMAPP_CUDA_FAST_FLAGS "--fmad=true;-prec-div=false;-prec-sqrt=false")
  set_source_files_properties(cuda/rollout/kernels.cu cuda/perception.cu cuda/device_snapshot.cu
                              PROPERTIES COMPILE_OPTIONS "${GMAPP_CUDA_IEEE_FLAGS}")
  # exec::Policy::fast_math's rollout kernels: contraction and approximate division and square root.
  set_source_files_properties(cuda/rollout/kernels_fast.cu PROPERTIES COMPILE_OPTIONS "${GMAPP_CUDA_FAST_FLAGS}")
  # Line info for compute-sanitizer and profilers; no effect on the generated code.
  target_compile_options(gmapp PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-lineinfo>)
  target_compile_definitions(gmapp PRIVATE GMAPP_WITH_CUDA)
  target_link_libraries(gmapp PRIVATE CUDA::cudart_static)
  set_target_properties(gmapp PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
else()
  target_sources(gmapp PRIVATE src/world/device_snapshot_stub.cpp)
endif()
if(GMAPP_WITH_FCL)
  target_sources(gmapp PRIVATE src/eval/fcl_check.cpp)
  target_compile_definitions(gmapp PUBLIC GMAPP_WITH_FCL)
  target_link_libraries(gmapp PRIVATE fcl)
endif()

# --- tool, tests, benchmarks, examples --------------------------------------------------------------
# Python (python/, docs/python.md): on where Python 3 with numpy and pybind11 are found. PATH may
# start with an interpreter that lacks numpy (pyenv, a virtualenv): the first python3 on it that
# imports numpy is taken unless Python3_EXECUTABLE is given. Off in sanitized builds, whose library
# an ordinary interpreter cannot load.
# The tool's tests (tests/cli) use the same interpreter in every configuration.
set(_py_default OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT DEFINED Python3_EXECUTABLE)
  execute_process(COMMAND sh -c "for p in $(which -a python3 2>/dev/null); do \"$p\" -c 'import numpy' 2>/dev/null && { echo \"$p\"; exit; }; done"
                  OUTPUT_VARIABLE _py_with_numpy OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_py_with_numpy)
    set(Python3_EXECUTABLE ${_py_with_numpy} CACHE FILEPATH "The Python interpreter the module is built for")
  endif()
endif()
if(PROJECT_IS_TOP_LEVEL AND NOT GMAPP_SANITIZE AND NOT GMAPP_BUILD_FUZZERS)
  find_package(Python3 QUIET COMPONENTS Interpreter Development.Module NumPy)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    set(_py_default ON)
  endif()
endif()
option(GMAPP_BUILD_PYTHON "Build the Python module (pybind11, numpy)" ${_py_default})
if(GMAPP_BUILD_TOOLS OR GMAPP_BUILD_PYTHON)
  add_subdirectory(src/cli)  # the command functions (gmapp_commands) and the gmapp tool
endif()
if(GMAPP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # A consumer project against the install tree, the build tree, add_subdirectory and pkg-config;
  # not in sanitized builds, whose library a plain consumer cannot link.
  if(NOT GMAPP_SANITIZE AND NOT GMAPP_BUILD_FUZZERS)
    add_subdirectory(tests/package)
  endif()
endif()
if(GMAPP_BUILD_TESTS OR GMAPP_BUILD_FUZZERS)
  enable_testing()
  add_subdirectory(tests/fuzz)  # the fuzz targets' replays (tests) and, with GMAPP_BUILD_FUZZERS, the fuzzers
endif()
if(GMAPP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(GMAPP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(GMAPP_BUILD_PYTHON)  # after enable_testing(): its tests register with ctest
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  find_package(pybind11 CONFIG REQUIRED)
  add_subdirectory(python)
endif()

# --- install and export (gmapp::gmapp) ------------------------------------------------------------
# Three ways to find the package besides add_subdirectory, each tested by tests/package: the install
# tree (lib/cmake/gmapp), the build tree (-Dgmapp_DIR=<build>) and pkg-config (lib/pkgconfig/gmapp.pc).
# gmapp is a static library by default: its PRIVATE dependencies are in the link interface
# ($<LINK_ONLY:...>), so gmappConfig.cmake finds every one of them.
install(TARGETS gmapp EXPORT gmappTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/gmapp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(EXPORT gmappTargets NAMESPACE gmapp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gmapp)
export(EXPORT gmappTargets NAMESPACE gmapp:: FILE ${CMAKE_CURRENT_BINARY_DIR}/gmappTargets.cmake)
if(GMAPP_WITH_LZF)
  get_filename_component(GMAPP_LZF_DIR "${GMAPP_LZF}" DIRECTORY)  # a hint for gmappConfig.cmake
endif()
configure_package_config_file(src/cmake/gmappConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/gmappConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gmapp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/gmappConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gmappConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/gmappConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gmapp)

include(src/cmake/pkgconfig.cmake)  # gmapp.pc
