# The small generic base every module uses: CSV tables found by column name, exact number
# formatting (and JSON numbers), the one finite-difference step rule, whole-or-nothing file writes,
# the ODE integrators (RK4, DOPRI5 with dense output), and the reader of JSON input files (one
# parser, one set of checks, one message style).
# Knows nothing about arms, so the generic optimal_control core can use it too.
add_library(armopt_core
  src/io.cpp
  src/joint_log.cpp
  src/integrators.cpp
  src/json_reader.cpp
)
add_library(armopt::core ALIAS armopt_core)
armopt_precompile_headers(armopt_core library ${ARMOPT_PCH_LIBRARY})
armopt_setup_sources(src/io.cpp src/json_reader.cpp src/joint_log.cpp)
set_target_properties(armopt_core PROPERTIES EXPORT_NAME core)
target_include_directories(armopt_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(armopt_core PUBLIC cxx_std_20)
target_link_libraries(armopt_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:armopt_warnings>)
