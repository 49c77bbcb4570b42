# aba, rnea, constraint_dynamics, kinematics and data.cpp hold the double-precision algorithms,
# compiled once here instead of in every file that calls them (the headers say how).
add_library(armopt_dynamics
  src/model.cpp
  src/data.cpp
  src/kinematics.cpp
  src/aba.cpp
  src/rnea.cpp
  src/constraint_dynamics.cpp
  src/simulate.cpp
  src/step.cpp
  src/rnea_second_order.cpp
)
add_library(armopt::dynamics ALIAS armopt_dynamics)
armopt_precompile_headers(armopt_dynamics library ${ARMOPT_PCH_LIBRARY})
armopt_setup_sources(src/model.cpp)
set_target_properties(armopt_dynamics PROPERTIES EXPORT_NAME dynamics)
target_compile_features(armopt_dynamics PUBLIC cxx_std_20)
target_include_directories(armopt_dynamics PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(armopt_dynamics
  PUBLIC armopt::core Eigen3::Eigen nlohmann_json::nlohmann_json Ceres::ceres
  PRIVATE $<BUILD_INTERFACE:armopt_warnings>)
