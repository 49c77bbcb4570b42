# The pytest files, one ctest test each (label python), run by the interpreter the module was built
# for, with the build tree's package first on the path and the armopt command line beside it (the
# tests compare with it).
file(GLOB armopt_python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(test_file ${armopt_python_tests})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME python_${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set(env "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "ARMOPT_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
          "PYTHONDONTWRITEBYTECODE=1")
  if(TARGET armopt)
    list(APPEND env "ARMOPT_CLI=$<TARGET_FILE:armopt>")
  endif()
  set_tests_properties(python_${name} PROPERTIES LABELS python ENVIRONMENT "${env}")
endforeach()

# The Python examples (examples/python/*.py) run as tests too (labels python and examples).
file(GLOB armopt_python_examples CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/python/*.py)
foreach(example ${armopt_python_examples})
  get_filename_component(name ${example} NAME_WE)
  add_test(NAME python_example_${name} COMMAND ${Python3_EXECUTABLE} ${example}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_example_${name} PROPERTIES LABELS "python;examples"
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endforeach()

# The installed package imports from <prefix>/lib/python3/dist-packages, and nothing is installed
# outside the prefix.
add_test(NAME python_install
         COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install_prefix
                 -DPYTHON=${Python3_EXECUTABLE} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(python_install PROPERTIES LABELS python)
