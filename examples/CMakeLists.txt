add_executable(forces_demo forces_demo.cpp)
target_compile_options(forces_demo PRIVATE ${GMAPP_WARNINGS})
target_link_libraries(forces_demo PRIVATE gmapp)
