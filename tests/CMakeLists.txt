include(GoogleTest)

# The test files compile at -O1: what they test is the libraries, built at the release level;
# their own code is checks and small reference computations, for which -O1 runs as fast as the
# suite needs and compiles about a third faster than -O3 (tests are half the build).
set(ARMOPT_TEST_OPTIMIZATION -O1 CACHE STRING "Optimization flag of the test files (the libraries keep the build type's)")

# The test files of a module compile in unity batches (ARMOPT_TEST_UNITY_BATCH files per
# translation unit): a test file's own code is small, and most of its compile time went into the
# GoogleTest, Eigen and nlohmann_json templates it shares with its neighbours, which a batch
# instantiates once (four CLI test files: 52 s of compile CPU apart, 29 s together). The files of
# a batch share one anonymous namespace, so a helper two files need goes in the module's shared
# test header, and two helpers of one name are a compile error, never a silent merge. 0 compiles
# one unit per file.
# The files that instantiate ceres::Jet or Eigen's decompositions for themselves compile alone:
# their cost is their own code, which a batch does not share, and batched they only make the
# longest unit longer (the dynamics tests' Jet files together: 110 s against 59 s apart).
set(ARMOPT_TEST_UNITY_BATCH 4 CACHE STRING "Test files per unity translation unit (0: one unit per file)")
set(ARMOPT_TEST_UNITY_ALONE
  dynamics/test_formulations.cpp dynamics/test_rnea_second_order.cpp dynamics/test_seed_errata.cpp
  control/test_riccati.cpp control/test_kalman.cpp)
function(armopt_unity_tests target)
  if(ARMOPT_TEST_UNITY_BATCH GREATER 0)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${ARMOPT_TEST_UNITY_BATCH})
    foreach(file IN LISTS ARMOPT_TEST_UNITY_ALONE)
      set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/${file} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
    endforeach()
  endif()
endfunction()

# One test executable per module: every tests/<module>/test_*.cpp is part of it (a new file needs
# no edit here). Tests run under ctest, one process per test case.
function(armopt_module_tests module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/test_*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(armopt_${module}_tests ${sources})
  target_link_libraries(armopt_${module}_tests PRIVATE ${ARGN} GTest::gtest GTest::gtest_main armopt_warnings)
  target_compile_options(armopt_${module}_tests PRIVATE ${ARMOPT_TEST_OPTIMIZATION})
  armopt_precompile_headers(armopt_${module}_tests test ${ARMOPT_PCH_TEST})
  armopt_unity_tests(armopt_${module}_tests)
  target_include_directories(armopt_${module}_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(armopt_${module}_tests PRIVATE
    ARMOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ARMOPT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(armopt_${module}_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${module})
endfunction()

armopt_module_tests(core armopt::core armopt::dynamics)
armopt_module_tests(dynamics armopt::dynamics)
armopt_module_tests(optimal_control armopt::optimal_control armopt::dynamics)
armopt_module_tests(control armopt::control armopt::dynamics)
armopt_module_tests(arm_optimal_control armopt::arm_optimal_control armopt::dynamics)
# identification: as armopt_module_tests, but the Monte Carlo batch (suites named Slow*, dozens of
# fits) is labelled "slow" as well, so that `ctest -LE slow` leaves it out.
file(GLOB identification_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/identification/test_*.cpp)
if(identification_test_sources)
  add_executable(armopt_identification_tests ${identification_test_sources})
  target_link_libraries(armopt_identification_tests PRIVATE armopt::identification armopt::dynamics
    GTest::gtest GTest::gtest_main armopt_warnings)
  target_include_directories(armopt_identification_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(armopt_identification_tests PRIVATE ${ARMOPT_TEST_OPTIMIZATION})
  armopt_precompile_headers(armopt_identification_tests test ${ARMOPT_PCH_TEST})
  armopt_unity_tests(armopt_identification_tests)
  target_compile_definitions(armopt_identification_tests PRIVATE
    ARMOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ARMOPT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(armopt_identification_tests TEST_FILTER "-Slow*" DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS identification)
  gtest_discover_tests(armopt_identification_tests TEST_FILTER "Slow*" DISCOVERY_TIMEOUT 60
    TEST_LIST armopt_identification_slow_tests PROPERTIES LABELS slow TIMEOUT 900)
  # A list cannot pass through gtest_discover_tests' PROPERTIES: add the module label afterwards.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/identification_slow_labels.cmake
    "foreach(t IN LISTS armopt_identification_slow_tests)\n"
    "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"identification;slow\")\n"
    "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/identification_slow_labels.cmake)
endif()
if(ARMOPT_BUILD_APPS)
  # armopt::app: the plot tests call the app's gnuplot helpers directly.
  armopt_module_tests(cli armopt::dynamics armopt::arm_optimal_control armopt::app)
  if(TARGET armopt_cli_tests)
    add_dependencies(armopt_cli_tests armopt)
    target_compile_definitions(armopt_cli_tests PRIVATE ARMOPT_EXE="$<TARGET_FILE:armopt>")
  endif()
endif()

# The no-allocation proof links the library as built; it counts every heap allocation by
# interposing malloc (tests/nomalloc/test_no_malloc.cpp says how).
add_executable(armopt_nomalloc_tests nomalloc/test_no_malloc.cpp)
target_include_directories(armopt_nomalloc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(armopt_nomalloc_tests PRIVATE armopt::dynamics armopt::core GTest::gtest GTest::gtest_main
  armopt_warnings)
target_compile_options(armopt_nomalloc_tests PRIVATE ${ARMOPT_TEST_OPTIMIZATION})
# The module tests' definitions too: the shared test PCH is only used by units defined alike.
target_compile_definitions(armopt_nomalloc_tests PRIVATE
  ARMOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ARMOPT_BINARY_DIR="${PROJECT_BINARY_DIR}")
armopt_precompile_headers(armopt_nomalloc_tests test ${ARMOPT_PCH_TEST})
gtest_discover_tests(armopt_nomalloc_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dynamics)

# The installed package, used as a user would (tests/install/install_and_build_examples.cmake).
add_test(NAME install_and_build_examples
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test -P ${CMAKE_CURRENT_SOURCE_DIR}/install/install_and_build_examples.cmake)
set_tests_properties(install_and_build_examples PROPERTIES LABELS install TIMEOUT 600)
