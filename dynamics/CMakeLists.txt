add_library(armopt_dynamics
  src/model.cpp
  src/io.cpp
  src/integrators.cpp
  src/simulate.cpp
  src/step.cpp
)
add_library(armopt::dynamics ALIAS armopt_dynamics)
target_include_directories(armopt_dynamics PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(armopt_dynamics
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Ceres::ceres
  PRIVATE $<BUILD_INTERFACE:armopt_warnings>)
