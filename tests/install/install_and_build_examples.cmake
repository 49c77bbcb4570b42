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
step("build an example" ${CMAKE_COMMAND} --build "${WORK_DIR}/examples" --target example_min_torque)
step("run it" "${WORK_DIR}/examples/min_torque" "${WORK_DIR}/min_torque.csv")
message(STATUS "${step_output}")
# The installed program finds the installed problem files.
step("installed armopt" "${prefix}/bin/armopt" optimize --problem "${prefix}/share/armopt/problems/min_torque.json"
     --out "${WORK_DIR}/cli.csv")
