# Small programs a user copies from: every examples/*.cpp is one executable (a new file needs no
# edit here), linked to the glue library armopt::app (problem files, arm dynamics behind the
# optimal_control interface, local error). Models and problems live in models/ and problems/.
file(GLOB example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${example_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(example_${name} ${source})
  set_target_properties(example_${name} PROPERTIES OUTPUT_NAME ${name})
  target_link_libraries(example_${name} PRIVATE armopt::app armopt_warnings)
  target_compile_definitions(example_${name} PRIVATE ARMOPT_EXAMPLES_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endforeach()

# custom_optimizer.cpp is a user's own NLopt loop: it includes nlopt.hpp itself, and armopt::app
# keeps NLopt private (it reaches the link line only as a dependency of the static libraries).
target_link_libraries(example_custom_optimizer PRIVATE NLopt::nlopt_cxx)
if(ARMOPT_BUILD_TESTS)
  # Runs in seconds; exit 0 means the gradient check passed and the target was reached. The top
  # level enables testing only after this directory, so it is enabled here for this add_test.
  enable_testing()
  add_test(NAME example_custom_optimizer
    COMMAND example_custom_optimizer ${CMAKE_CURRENT_BINARY_DIR}/custom_optimizer.csv)
  set_tests_properties(example_custom_optimizer PROPERTIES LABELS examples TIMEOUT 120)
endif()
