add_library(armopt_optimal_control INTERFACE)
add_library(armopt::optimal_control ALIAS armopt_optimal_control)
target_include_directories(armopt_optimal_control INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(armopt_optimal_control INTERFACE Eigen3::Eigen Ipopt::Ipopt NLopt::nlopt_cxx)
