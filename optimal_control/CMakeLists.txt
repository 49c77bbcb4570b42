# Optimal control of any xdot = f(x, u): direct collocation (trapezoidal, Hermite-Simpson) solved
# by Ipopt or NLopt. Knows nothing about arms (no dependency on armopt::dynamics).
add_library(armopt_optimal_control
  src/dynamics_interface.cpp
  src/transcription.cpp
  src/ipopt_solver.cpp
  src/nlopt_solver.cpp
  src/replay.cpp
  src/mesh_refinement.cpp
)
add_library(armopt::optimal_control ALIAS armopt_optimal_control)
armopt_precompile_headers(armopt_optimal_control library ${ARMOPT_PCH_LIBRARY})
set_target_properties(armopt_optimal_control PROPERTIES EXPORT_NAME optimal_control)
target_compile_features(armopt_optimal_control PUBLIC cxx_std_20)
target_include_directories(armopt_optimal_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# The public headers use Eigen only; Ipopt and NLopt stay behind the .cpp files.
target_link_libraries(armopt_optimal_control
  PUBLIC Eigen3::Eigen
  PRIVATE armopt::core Ipopt::Ipopt NLopt::nlopt $<BUILD_INTERFACE:armopt_warnings>)

# The arm layer: binds armopt::dynamics to the generic interface above (ArmDynamics,
# JointLoadConstraint), the problem, trajectory and duals files, and the optimize() driver.
add_subdirectory(arm)
