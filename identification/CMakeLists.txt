add_library(armopt_identification INTERFACE)
add_library(armopt::identification ALIAS armopt_identification)
target_include_directories(armopt_identification INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(armopt_identification INTERFACE armopt::dynamics Ceres::ceres NLopt::nlopt_cxx)
