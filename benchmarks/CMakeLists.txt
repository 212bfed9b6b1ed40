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

add_executable(bench_perception bench_perception.cpp)
target_include_directories(bench_perception PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_options(bench_perception PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(bench_perception PRIVATE gmapp benchmark::benchmark)
