# What a user does with a release: install armopt to a prefix, build the examples as a project of
# their own against it (find_package(armopt)), and run one. Called by ctest as
#   cmake -DBUILD_DIR=<armopt build> -DSOURCE_DIR=<armopt source> -DWORK_DIR=<scratch> -P this-file
# Fails on the first step that fails, with that step's output.
foreach(var BUILD_DIR SOURCE_DIR WORK_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "install_and_build_examples.cmake: -D${var}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")

function(step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${name}: ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

step("install" ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
# Nothing may land outside the prefix, and the package must be complete.
foreach(f lib/cmake/armopt/armoptConfig.cmake include/armopt/arm_optimal_control.hpp
          share/armopt/problems/swing_up.json share/armopt/models/arm3.json bin/armopt)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "the install is missing ${f}")
  endif()
endforeach()
step("configure the examples" ${CMAKE_COMMAND} -S "${SOURCE_DIR}/examples" -B "${WORK_DIR}/examples" -G Ninja
     -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${prefix}")
step("build every example" ${CMAKE_COMMAND} --build "${WORK_DIR}/examples")
step("run min_torque" "${WORK_DIR}/examples/min_torque" "${WORK_DIR}/min_torque.csv")
message(STATUS "${step_output}")
# The arm's trajectory optimization from C++ gives what the program gives: SU-1 with the joint-load
# limit, refined, from the installed problem file, by the installed example and by the installed
# armopt (one implementation, so the printed costs, 12 digits, must agree to the letter).
set(su1 "${prefix}/share/armopt/problems/swing_up_load_limit.json")
step("run swing_up" "${WORK_DIR}/examples/swing_up" "${su1}" "${WORK_DIR}/swing_up.csv")
string(REGEX MATCH "cost: [^\n]*" example_cost "${step_output}")
step("armopt optimize on the same file" "${prefix}/bin/armopt" optimize --problem "${su1}"
     --out "${WORK_DIR}/swing_up_cli.csv")
string(REGEX MATCH "cost: [^\n]*" cli_cost "${step_output}")
if(example_cost STREQUAL "" OR NOT example_cost STREQUAL cli_cost)
  message(FATAL_ERROR "swing_up printed '${example_cost}', armopt optimize '${cli_cost}' on ${su1}")
endif()
message(STATUS "swing_up and armopt optimize: ${example_cost}")
# The installed program finds the installed problem files.
step("installed armopt" "${prefix}/bin/armopt" optimize --problem "${prefix}/share/armopt/problems/min_torque.json"
     --out "${WORK_DIR}/cli.csv")
