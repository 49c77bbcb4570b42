# Control design: algebraic Riccati equations (CARE, DARE), LQR for linear systems and at an
# equilibrium of the arm, and a sampled region-of-attraction estimate under torque saturation.
add_library(armopt_control
  src/care.cpp
  src/dare.cpp
  src/lqr.cpp
  src/region_of_attraction.cpp
)
add_library(armopt::control ALIAS armopt_control)
set_target_properties(armopt_control PROPERTIES EXPORT_NAME control)
target_include_directories(armopt_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(armopt_control PUBLIC cxx_std_20)
# std::thread for the region-of-attraction sampling.
find_package(Threads REQUIRED)
target_link_libraries(armopt_control
  PUBLIC armopt::dynamics Eigen3::Eigen
  PRIVATE Threads::Threads $<BUILD_INTERFACE:armopt_warnings>)
