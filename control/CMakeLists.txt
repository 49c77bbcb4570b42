# Control design: algebraic Riccati equations (CARE, DARE), LQR for linear systems and at an
# equilibrium of the arm, a sampled region-of-attraction estimate under torque saturation, the
# exact period map, time-varying LQR along optimized trajectories, controllers and closed-loop
# simulation.
add_library(armopt_control
  src/care.cpp
  src/dare.cpp
  src/lqr.cpp
  src/region_of_attraction.cpp
  src/equilibrium_design.cpp
  src/period_map.cpp
  src/reference.cpp
  src/tvlqr.cpp
  src/controllers.cpp
  src/closed_loop.cpp
  src/plant_distribution.cpp
  src/monte_carlo.cpp
  src/track.cpp
  src/mpc.cpp
  src/kalman.cpp
  src/parallel.cpp
)
add_library(armopt::control ALIAS armopt_control)
armopt_precompile_headers(armopt_control library ${ARMOPT_PCH_LIBRARY})
armopt_setup_sources(src/care.cpp src/dare.cpp src/lqr.cpp src/region_of_attraction.cpp src/equilibrium_design.cpp
  src/plant_distribution.cpp src/monte_carlo.cpp src/track.cpp)
set_target_properties(armopt_control PROPERTIES EXPORT_NAME control)
target_include_directories(armopt_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(armopt_control PUBLIC cxx_std_20)
# std::thread for the region-of-attraction sampling, the Monte Carlo batch and the TVLQR period
# maps (src/parallel.cpp). The arm layer
# (PUBLIC): the tracking reference is built from its problems and trajectories, and its headers
# appear in control's.
find_package(Threads REQUIRED)
target_link_libraries(armopt_control
  PUBLIC armopt::dynamics armopt::arm_optimal_control armopt::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads $<BUILD_INTERFACE:armopt_warnings>)
