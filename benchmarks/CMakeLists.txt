find_package(benchmark REQUIRED)
add_library(gmapp_bench_support INTERFACE)
target_include_directories(gmapp_bench_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(bench_forces bench_forces.cpp)
target_compile_options(bench_forces PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(bench_forces PRIVATE gmapp gmapp_bench_support benchmark::benchmark)

add_executable(bench_planner bench_planner.cpp)
target_compile_options(bench_planner PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(bench_planner PRIVATE gmapp benchmark::benchmark)

add_executable(bench_cycle bench_cycle.cpp)
target_compile_options(bench_cycle PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(bench_cycle PRIVATE gmapp gmapp_bench_support benchmark::benchmark)
target_include_directories(bench_cycle PRIVATE ${PROJECT_SOURCE_DIR}/src/cli)  # rollout_env.hpp
# The rollout kernel's phase profile (GMAPP_CUDA_PROFILE, GMAPP_CUDA_ABLATE): the tools' own
# kernels, compiled only into the tools that use them, never into the library.
if(GMAPP_WITH_CUDA)
  add_library(gmapp_rollout_profile STATIC ${PROJECT_SOURCE_DIR}/cuda/rollout/profile.cu ${PROJECT_SOURCE_DIR}/cuda/rollout/profile_fast.cu)
  target_include_directories(gmapp_rollout_profile PRIVATE ${PROJECT_SOURCE_DIR}/cuda ${PROJECT_SOURCE_DIR}/src/exec)
  target_compile_definitions(gmapp_rollout_profile PRIVATE GMAPP_WITH_CUDA)
  target_compile_options(gmapp_rollout_profile PRIVATE -lineinfo)
  target_link_libraries(gmapp_rollout_profile PUBLIC gmapp PRIVATE CUDA::cudart_static)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/cuda/rollout/profile.cu PROPERTIES COMPILE_OPTIONS "${GMAPP_CUDA_IEEE_FLAGS}")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/cuda/rollout/profile_fast.cu PROPERTIES COMPILE_OPTIONS "${GMAPP_CUDA_FAST_FLAGS}")
  target_link_libraries(bench_cycle PRIVATE gmapp_rollout_profile)
  target_include_directories(bench_cycle PRIVATE ${PROJECT_SOURCE_DIR}/cuda/rollout)
  target_compile_definitions(bench_cycle PRIVATE GMAPP_BENCH_ROLLOUT_PROFILER)
endif()

# The soak test (docs/reliability.md): a tool, not part of CI's default run; its simulated-clock
# mode runs in ctest for its repeatability.
find_package(CLI11 REQUIRED)
add_executable(gmapp_soak soak.cpp)
target_compile_options(gmapp_soak PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(gmapp_soak PRIVATE gmapp CLI11::CLI11 nlohmann_json::nlohmann_json)
add_test(NAME soak_sim_repeatable COMMAND gmapp_soak --clock sim --ticks 5000 --steps 50 --repeat)
set_tests_properties(soak_sim_repeatable PROPERTIES LABELS cpu TIMEOUT 300)

add_executable(bench_perception bench_perception.cpp)
target_include_directories(bench_perception PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_options(bench_perception PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(bench_perception PRIVATE gmapp benchmark::benchmark)

# Voxelization against PCL and Open3D: benchmark-only dependencies, built only where installed
# (Debian: libpcl-dev, libopen3d-dev); never needed by the library, its tests or CI.
find_package(PCL 1.10 QUIET COMPONENTS common filters)
find_package(Open3D QUIET)
if(PCL_FOUND OR Open3D_FOUND)
  add_executable(bench_voxel_compare bench_voxel_compare.cpp)
  target_include_directories(bench_voxel_compare PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(bench_voxel_compare PRIVATE gmapp benchmark::benchmark)
  if(PCL_FOUND)
    target_compile_definitions(bench_voxel_compare PRIVATE GMAPP_BENCH_PCL)
    target_include_directories(bench_voxel_compare SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_link_libraries(bench_voxel_compare PRIVATE ${PCL_LIBRARIES})
  endif()
  if(Open3D_FOUND)
    target_compile_definitions(bench_voxel_compare PRIVATE GMAPP_BENCH_OPEN3D)
    target_link_libraries(bench_voxel_compare PRIVATE Open3D::Open3D)
  endif()
endif()

# The synchronisation floor of one GPU rollout step (clusters, st.async: sm_90 and later), built
# for the sm_90-and-later entries of CMAKE_CUDA_ARCHITECTURES only.
if(GMAPP_WITH_CUDA)
  set(_sync_archs ${CMAKE_CUDA_ARCHITECTURES})
  list(FILTER _sync_archs INCLUDE REGEX "^(9[0-9]|1[0-9][0-9])[a-z]?(-real|-virtual)?$")
  if(_sync_archs)
    add_executable(bench_step_sync bench_step_sync.cu)
    set_property(TARGET bench_step_sync PROPERTY CUDA_ARCHITECTURES ${_sync_archs})
    target_include_directories(bench_step_sync PRIVATE ${PROJECT_SOURCE_DIR}/cuda)  # tree_sum.cuh, the kernel's reduction
    target_compile_options(bench_step_sync PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-lineinfo>)
  endif()
endif()

# Closed-loop ablations of the planner's ensembles and settings (docs/planner.md): a tool.
add_executable(gmapp_ablate ablate.cpp)
target_compile_options(gmapp_ablate PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(gmapp_ablate PRIVATE gmapp CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
