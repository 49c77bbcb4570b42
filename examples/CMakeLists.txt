# Small programs a user copies from: every examples/*.cpp is one executable (a new file needs no
# edit here). Models and problems live in models/ and problems/.
#
# Built two ways: inside armopt's tree (add_subdirectory), or as a project of its own against an
# installed armopt, exactly as a user's program would be:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<armopt's install prefix>
# Installed, the examples read the models and problems from the package's data directory.
cmake_minimum_required(VERSION 3.25)
if(NOT DEFINED PROJECT_NAME)
  project(armopt_examples LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  find_package(armopt REQUIRED)
  find_package(NLopt 2.7 REQUIRED CONFIG)  # custom_optimizer.cpp uses nlopt.hpp itself (armopt's config found it)
  set(armopt_examples_data "${ARMOPT_DATA_DIR}")
  enable_testing()
else()
  set(armopt_examples_data "${CMAKE_CURRENT_SOURCE_DIR}")
endif()

file(GLOB example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${example_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(example_${name} ${source})
  set_target_properties(example_${name} PROPERTIES OUTPUT_NAME ${name})
  target_link_libraries(example_${name} PRIVATE armopt::arm_optimal_control armopt::identification
                        $<TARGET_NAME_IF_EXISTS:armopt_warnings>)
  target_compile_definitions(example_${name} PRIVATE ARMOPT_EXAMPLES_DIR="${armopt_examples_data}")
endforeach()
# custom_optimizer.cpp is a user's own NLopt loop: it includes nlopt.hpp itself.
target_link_libraries(example_custom_optimizer PRIVATE NLopt::nlopt)

# Every example runs under ctest; exit 0 means it reached its goal: custom_optimizer's gradient
# check passed, min_torque's solve succeeded, identify_from_csv's fit converged, and swing_up's
# solve succeeded and its verdict was printed (its problem does not reach its 1e-4 tolerance:
# refinement stops with a stagnation warning naming the intervals, which is the finding, not a
# failure; swing_up.cpp says why). swing_up takes ~10-15 s of CPU (the joint-load limit).
if(BUILD_TESTING OR ARMOPT_BUILD_TESTS OR NOT DEFINED ARMOPT_BUILD_TESTS)
  enable_testing()
  set(example_out ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME example_custom_optimizer COMMAND example_custom_optimizer ${example_out}/custom_optimizer.csv)
  add_test(NAME example_swing_up COMMAND example_swing_up
           ${armopt_examples_data}/problems/swing_up_load_limit.json ${example_out}/swing_up_trajectory.csv)
  add_test(NAME example_min_torque COMMAND example_min_torque ${example_out}/min_torque_trajectory.csv)
  add_test(NAME example_identify_from_csv COMMAND example_identify_from_csv
           ${armopt_examples_data}/models/arm3.json ${example_out}/identify_demo_log.csv ${example_out}/fit.json)
  set_tests_properties(example_custom_optimizer example_swing_up example_min_torque example_identify_from_csv
                       PROPERTIES LABELS examples TIMEOUT 120 WORKING_DIRECTORY ${example_out})
endif()
