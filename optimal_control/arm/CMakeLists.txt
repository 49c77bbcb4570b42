# The arm's trajectory optimization: armopt::dynamics behind optimal_control's interface, joint-load
# limits, the problem file, the trajectory and duals files, optimize() with multi-start, mesh
# refinement, local error and the replayed load check, and the summary JSON and report.
add_library(armopt_arm_optimal_control
  src/arm_dynamics.cpp
  src/joint_load_constraint.cpp
  src/problem_file.cpp
  src/trajectory_file.cpp
  src/optimize.cpp
  src/summary.cpp
  src/start_pool.cpp
)
add_library(armopt::arm_optimal_control ALIAS armopt_arm_optimal_control)
armopt_precompile_headers(armopt_arm_optimal_control library ${ARMOPT_PCH_LIBRARY})
armopt_setup_sources(src/problem_file.cpp src/trajectory_file.cpp src/optimize.cpp src/summary.cpp src/start_pool.cpp)
set_target_properties(armopt_arm_optimal_control PROPERTIES EXPORT_NAME arm_optimal_control)
target_compile_features(armopt_arm_optimal_control PUBLIC cxx_std_20)
target_include_directories(armopt_arm_optimal_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(armopt_arm_optimal_control
  PUBLIC armopt::optimal_control armopt::dynamics armopt::core nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:armopt_warnings>)
