# The gmapp tool, run as a user would: output and exit codes.
set(W ${CMAKE_CURRENT_SOURCE_DIR}/two_spheres.json)
set(G $<TARGET_FILE:gmapp_cli>)
function(cli_test name regex)
  add_test(NAME cli.${name} COMMAND ${G} ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}" LABELS cpu)
endfunction()
function(cli_fails name regex)
  # Exit code 2 and a clear message: the wrapper checks both.
  add_test(NAME cli.${name} COMMAND ${CMAKE_COMMAND} -DCMD=${G} "-DARGS=${ARGN}" -DREGEX=${regex}
           -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit2.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS cpu)
endfunction()

cli_test(heuristics "apf.*\n.*mfi.*\n.*\n.*goal" heuristics)
cli_test(heuristics_json "\"name\": \"random\"" heuristics --json)
cli_test(forces_json "\"contributing\":1.*\"force\":\\[0\\.[0-9]+" forces --world ${W} --heuristic apf --pose 0.2,0,0 --json)
cli_test(forces_text "contributing  1" forces --world ${W} --heuristic apf --pose 0.2,0,0 --backend scalar)
cli_test(forces_none "min_distance\":null" forces --world ${W} --heuristic apf --pose 5,5,5 --json)
cli_test(forces_param "\"r_d\":0\\.5" forces --world ${W} --heuristic mfi --pose 0.2,0,0,1,0,0,0 --twist 0,0,0,1,0,0 --param r_d=0.5 --json)
cli_fails(no_args "usage: gmapp")
cli_fails(unknown_heuristic "unknown heuristic 'nope'" forces --world ${W} --heuristic nope --pose 0,0,0)
cli_fails(bad_pose "--pose: expected 3 or 7" forces --world ${W} --heuristic apf --pose 0,0)
cli_fails(bad_number "'x' is not a number" forces --world ${W} --heuristic apf --pose 0,x,0)
cli_fails(bad_param "unknown parameter 'k'" forces --world ${W} --heuristic apf --pose 0,0,0 --param k=1)
cli_fails(bad_param_value "r_d" forces --world ${W} --heuristic apf --pose 0,0,0 --param r_d=-2)
cli_fails(missing_world "cannot open the world file" forces --world /nonexistent.json --heuristic apf --pose 0,0,0)
cli_fails(bad_world "spheres\\[0\\] must be an array of 4" forces --world ${CMAKE_CURRENT_SOURCE_DIR}/bad_world.json --heuristic apf --pose 0,0,0)
cli_fails(bad_backend "unknown backend 'gpu'" forces --world ${W} --heuristic apf --pose 0,0,0 --backend gpu)
cli_fails(missing_option "pose is required" forces --world ${W} --heuristic apf)
cli_fails(zero_quaternion "must not be zero" forces --world ${W} --heuristic apf --pose 0,0,0,0,0,0,0)

cli_test(scenes "trap.*\n.*opening.*\n.*cluttered.*\n.*passage.*\n.*opening2.*\n.*bookshelf.*panda.*\n.*mobile_trap.*\n.*complex.*\n.*tabletop.*panda" scenes)
cli_test(scene_export "\"boxes\": \\[" scene export trap)
cli_test(plan_json "\"success_rate\":1\\.0.*" plan --scene ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --planner apf --trials 2 --json)
cli_fails(plan_unknown_scene "neither a built-in scene" plan --scene nope)
cli_fails(plan_panda_pointmass_scene "scene 'trap' is set up for the point mass.*Panda scenes: bookshelf, tabletop" plan --scene trap --robot panda)
cli_test(plan_panda_json "\"arm_contacts\":0.*\"robot\":\"panda\".*\"success_rate\":1\\.0" plan --scene ${CMAKE_CURRENT_SOURCE_DIR}/panda_near_goal.json --robot panda --planner mfi --trials 2 --json)
cli_fails(plan_bad_agents "--agents must be in \\[1, 4096\\] for planner multi, got 5000" plan --scene trap --agents 5000)
cli_fails(plan_bad_planner "unknown planner 'x'" plan --scene trap --planner x)
cli_fails(plan_cuda "--device cuda" plan --scene trap --device cuda)
cli_fails(scene_export_unknown "unknown scene 'nope'" scene export nope)
# gmapp robot (tests/cli/test_robot.py has the rest): with or without URDF support, a clear refusal.
cli_fails(robot_missing_urdf "cannot (open|read) .*/nonexistent.urdf" robot --urdf /nonexistent.urdf --tip a)
cli_test(forces_scene_name "\"spheres\":6250" forces --world trap --heuristic apf --pose 0,-0.65,0 --json)
cli_test(forces_scene_file "\"contributing\":[1-9]" forces --world ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --heuristic apf --pose 0.45,0,0 --json)
# Reproducible trials, variations of scene files, traces, progress and gmapp bench (pytest, the
# test_*.py here; numpy decodes the trace's arrays).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME cli.pytest COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(cli.pytest PROPERTIES LABELS cpu TIMEOUT 900 ENVIRONMENT "GMAPP_CLI=${G}")
endif()
cli_test(control_json "\"missed\": [0-9]+.*\"planning_cycles\": [1-9]" control --scene ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --planner apf --rate 1000 --ticks 500 --steps 50 --no-fifo --json)
cli_fails(control_bad_rate "--rate must be in" control --scene trap --rate 0)
cli_fails(control_bad_device "--device must be" control --scene trap --device tpu)

# Issue 24, hostile scene and world files: each ends with a message naming the field and exit
# code 2 (before: std::terminate and 134, or an empty world planned as a success). The inputs are
# written here, next to their tests.
set(J ${CMAKE_CURRENT_BINARY_DIR}/json)
set(NEAR ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json)
file(WRITE ${J}/overflow_world.json "{\"spheres\": [[1e400, 0, 0, 0.1]]}\n")
file(WRITE ${J}/overflow_start.json "{\"start\": {\"position\": [1e400, 0, 0]}, \"spheres\": []}\n")
file(WRITE ${J}/huge_box.json "{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1e6, 1, 1]}]}\n")
file(WRITE ${J}/tiny_r_o.json "{\"name\": \"tiny_r_o\", \"r_o\": 1e-6, \"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1]}]}\n")
set(_boxes "")
foreach(i RANGE 10)
  math(EXPR _x "5 * ${i}")
  string(APPEND _boxes "{\"centre\": [${_x}, 10, 0], \"size\": [4, 4, 4]}")
  if(i LESS 10)
    string(APPEND _boxes ", ")
  endif()
endforeach()
file(WRITE ${J}/eleven_boxes.json "{\"name\": \"eleven_boxes\", \"boxes\": [${_boxes}]}\n")  # 11 x 100^3 spheres
file(WRITE ${J}/empty_scene.json "{}\n")
file(WRITE ${J}/misspelt_key.json "{\"sphere\": [[0, 0, 0, 0.1]], \"time_limit\": 1}\n")
file(WRITE ${J}/misspelt_nested.json "{\"boxes\": [{\"center\": [0, 0, 0], \"size\": [1, 1, 1]}]}\n")
file(WRITE ${J}/said_empty.json
     "{\"spheres\": [], \"start\": {\"position\": [0, -0.3, 0]}, \"goal\": {\"position\": [0, 0.3, 0]}, \"time_limit\": 20}\n")
file(WRITE ${J}/non_unit_quaternion.json
     "{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1], \"orientation\": [1, 1, 0, 0]}], \"time_limit\": 0.5}\n")
file(WRITE ${J}/zero_radius.json "{\"balls\": [{\"centre\": [0, 0, 0], \"radius\": 0}]}\n")
file(WRITE ${J}/huge_coordinate.json "{\"spheres\": [[20000, 0, 0, 0.1]]}\n")
cli_fails(forces_number_overflow "overflow_world.json: spheres\\[0\\]\\[0\\]: the number 1e400 is outside float's range"
          forces --world ${J}/overflow_world.json --heuristic apf --pose 0,0,0)
cli_fails(plan_number_overflow "overflow_start.json: start.position\\[0\\]: the number 1e400 is outside float's range"
          plan --scene ${J}/overflow_start.json --planner apf --device cpu)
cli_fails(control_number_overflow "start.position\\[0\\]: the number 1e400"
          control --scene ${J}/overflow_start.json --planner apf --ticks 10 --no-fifo)
cli_fails(plan_huge_box "huge_box.json: boxes\\[0\\].size\\[0\\] = 1e\\+06 is beyond" plan --scene ${J}/huge_box.json --planner apf --device cpu)
cli_fails(plan_tiny_r_o "scene 'tiny_r_o' would sample to about 1.25e\\+17 spheres \\(the largest, boxes\\[0\\]"
          plan --scene ${J}/tiny_r_o.json --planner apf --device cpu)
cli_fails(forces_sphere_budget "scene 'eleven_boxes' would sample to about 11000000 spheres.*more than its limit of 10000000"
          forces --world ${J}/eleven_boxes.json --heuristic apf --pose 0,0,0)
cli_fails(plan_max_spheres "scene 'trap' would sample to about 6250 spheres.*limit of 1000 "
          plan --scene trap --planner apf --device cpu --max-spheres 1000)
cli_fails(plan_empty_scene "empty_scene.json: the scene has no obstacles.*\"spheres\": \\[\\] for an empty world"
          plan --scene ${J}/empty_scene.json --planner apf --device cpu)
cli_fails(forces_empty_scene "the scene has no obstacles" forces --world ${J}/empty_scene.json --heuristic apf --pose 0,0,0)
cli_fails(plan_misspelt_key "misspelt_key.json: unknown key \"sphere\" \\(did you mean \"spheres\"\\?\\)"
          plan --scene ${J}/misspelt_key.json --planner apf --device cpu)
cli_fails(forces_misspelt_nested "boxes\\[0\\]: unknown key \"center\" \\(did you mean \"centre\"\\?\\)"
          forces --world ${J}/misspelt_nested.json --heuristic apf --pose 0,0,0)
cli_test(plan_said_empty_world "\"success_rate\":1\\.0" plan --scene ${J}/said_empty.json --planner apf --device cpu --json)
cli_fails(plan_non_unit_quaternion "boxes\\[0\\].orientation must be a unit quaternion"
          plan --scene ${J}/non_unit_quaternion.json --planner apf --device cpu)
cli_fails(forces_zero_radius "balls\\[0\\].radius must be in \\(0, 10000\\] m, got 0"
          forces --world ${J}/zero_radius.json --heuristic apf --pose 0,0,0)
cli_fails(forces_huge_coordinate "spheres\\[0\\]\\[0\\] = 20000 is beyond"
          forces --world ${J}/huge_coordinate.json --heuristic apf --pose 0,0,0)
# --agents 0 is not "all agents": the help says [1, N].
cli_fails(plan_agents_zero "--agents must be in \\[1, 2\\] for planner apf, got 0"
          plan --scene ${NEAR} --planner apf --device cpu --agents 0)
# The parameters are checked together once all are set, in any order.
cli_test(forces_params_any_order "\"eps\":0\\.5,.*\"r_d\":1\\.0,"
         forces --world ${W} --heuristic apf --pose 0.2,0,0 --param eps=0.5 --param r_d=1 --json)
cli_fails(forces_params_checked_together "parameter eps = 2.*in \\[1e-9, r_d\\)"
          forces --world ${W} --heuristic apf --pose 0,0,0 --param eps=2 --param r_d=1)

# gmapp perceive on a tiny hand-written ASCII PLY: 10 points, 2 invalid, 1 outside the crop box,
# 7 left in 3 voxels of 0.1 m.
set(PLY ${CMAKE_CURRENT_SOURCE_DIR}/tiny_cloud.ply)
cli_test(perceive_json "\"cropped\":1,.*\"invalid\":2,.*\"points_in\":10,\"self_filtered\":0,\"spheres\":3,\"timings_ms\":\\{.*\"self_filter\".*\"voxelize\".*\"voxels\":3"
         perceive --cloud ${PLY} --voxel 0.1 --crop -1,-1,-1,1,1,1 --json)
cli_test(perceive_text "device: auto -> cpu.*transform +8 +2.*crop +7 +1.*filter +2 +1.*spheres +2"
         perceive --cloud ${PLY} --voxel 0.1 --crop -1,-1,-1,1,1,1 --min-points 2 --robot panda --extrinsics 0,0,0.2)
# The CLI tests run where there is no GPU (CI): --device cuda fails with the reason.
cli_fails(perceive_cuda "--device cuda: " perceive --cloud ${PLY} --device cuda)
# More than four files: a progress line a file on stderr, with the time left.
cli_test(perceive_progress "gmapp perceive: read 5/5 .*elapsed, about 0.0 s left"
         perceive --cloud ${PLY} --cloud ${PLY} --cloud ${PLY} --cloud ${PLY} --cloud ${PLY} --voxel 0.1 --json)
cli_test(perceive_threads "\"cropped\":1,.*\"invalid\":2,.*\"points_in\":10,\"self_filtered\":0,\"spheres\":3"
         perceive --cloud ${PLY} --voxel 0.1 --crop -1,-1,-1,1,1,1 --threads 3 --json)
cli_fails(perceive_bad_threads "threads must be in \\[0, 256\\]" perceive --cloud ${PLY} --threads -2)
cli_fails(perceive_no_input "no input: give at least one --depth or --cloud" perceive --voxel 0.1)
cli_fails(perceive_missing_file "nonexistent.ply" perceive --cloud /nonexistent.ply)
cli_fails(perceive_bad_crop "--crop: expected 6" perceive --cloud ${PLY} --crop 0,0,0,1,1)
cli_fails(perceive_crop_order "xmin \\(1\\) is greater than xmax \\(0\\)" perceive --cloud ${PLY} --crop 1,0,0,0,1,1)
cli_fails(perceive_bad_voxel "voxel must be a finite size > 0" perceive --cloud ${PLY} --voxel -1)
cli_fails(perceive_depth_no_intrinsics "--depth needs --intrinsics" perceive --depth ${CMAKE_CURRENT_SOURCE_DIR}/none.png)
cli_fails(perceive_extra_extrinsics "--extrinsics: 2 given for 1 input" perceive --cloud ${PLY} --extrinsics 0,0,0 --extrinsics 1,0,0)
cli_fails(perceive_bad_robot "--robot must be none or panda" perceive --cloud ${PLY} --robot ur5)
cli_fails(perceive_bad_joints "--joints: expected 7" perceive --cloud ${PLY} --robot panda --joints 0,0,0)
# Without a GPU, --device auto says in one line that it plans on the CPU, and why.
cli_test(plan_auto_falls_back "device: auto -> cpu \\(" plan --scene ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --planner apf --device auto)
# --fast-math is a switch of the CUDA rollout kernel: an error with --device cpu, ignored (said
# so) where auto falls back to the CPU.
cli_fails(plan_fast_math_cpu "--fast-math applies to the CUDA rollout kernel only" plan --scene trap --device cpu --fast-math)
cli_fails(control_fast_math_cpu "--fast-math applies to the CUDA rollout kernel only" control --scene trap --fast-math)
cli_test(plan_fast_math_auto "device: auto -> cpu.*\n--fast-math ignored: the planner runs on the CPU" plan --scene ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --planner apf --device auto --fast-math)
# --tune (exec::Policy::tune) likewise.
cli_fails(plan_tune_cpu "--tune applies to the CUDA rollout kernel only" plan --scene trap --device cpu --tune)
cli_fails(control_tune_cpu "--tune applies to the CUDA rollout kernel only" control --scene trap --tune)
cli_test(plan_tune_auto "device: auto -> cpu.*\n--tune ignored: the planner runs on the CPU" plan --scene ${CMAKE_CURRENT_SOURCE_DIR}/near_goal.json --planner apf --device auto --tune)
# The tests above that expect no usable GPU (auto falls back, cuda fails) hide the GPU where there
# is one, so that they say the same on the GPU machine.
set_tests_properties(cli.plan_cuda cli.perceive_cuda cli.perceive_text cli.plan_auto_falls_back cli.plan_fast_math_auto
                     cli.plan_tune_auto
                     PROPERTIES ENVIRONMENT "CUDA_VISIBLE_DEVICES=-1")
