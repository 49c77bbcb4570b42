# ctest python_install: cmake --install into a scratch prefix, then import the installed package
# (PYTHONPATH=<prefix>/lib/python3/dist-packages) and check that every installed file is inside
# the prefix. Arguments: -DBUILD=<build dir> -DPREFIX=<scratch prefix> -DPYTHON=<interpreter>.
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${PREFIX}
                RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
if(result)
  message(FATAL_ERROR "cmake --install failed:\n${output}")
endif()
string(REGEX MATCHALL "Installing: [^\n]+|Up-to-date: [^\n]+" lines "${output}")
foreach(line ${lines})
  string(REGEX REPLACE "^[A-Za-z-]+: " "" path "${line}")
  string(FIND "${path}" "${PREFIX}/" at)
  if(NOT at EQUAL 0)
    message(FATAL_ERROR "installed outside the prefix: ${path}")
  endif()
endforeach()
set(package ${PREFIX}/lib/python3/dist-packages/armopt)
foreach(f __init__.py _armopt.pyi py.typed)
  if(NOT EXISTS ${package}/${f})
    message(FATAL_ERROR "missing ${package}/${f}")
  endif()
endforeach()
execute_process(
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PREFIX}/lib/python3/dist-packages PYTHONDONTWRITEBYTECODE=1
          ${PYTHON} -c "import armopt; assert armopt.__file__.startswith('${package}/'), armopt.__file__; m = armopt.Model.default_arm(); print(armopt.__file__, armopt.forward_dynamics(m, [0, 0, 0], [0, 0, 0], [0, 0, 0]))"
  RESULT_VARIABLE result)
if(result)
  message(FATAL_ERROR "import of the installed armopt failed")
endif()
