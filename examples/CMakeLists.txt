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
