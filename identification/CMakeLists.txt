# Identification of the arm's parameters from logs: equation-error start, multiple-shooting and
# single-shooting output-error fits with Ceres, covariance and identifiability diagnostics, and
# excitation design (optimised with NLopt).
file(GLOB identification_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(armopt_identification ${identification_sources})
add_library(armopt::identification ALIAS armopt_identification)
armopt_precompile_headers(armopt_identification library ${ARMOPT_PCH_LIBRARY})
armopt_setup_sources(src/estimator.cpp src/estimator_covariance.cpp src/fit_file.cpp src/diagnostics.cpp src/log.cpp)
set_target_properties(armopt_identification PROPERTIES EXPORT_NAME identification)
target_compile_features(armopt_identification PUBLIC cxx_std_20)
target_include_directories(armopt_identification PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# Ceres is public: ceres types do not appear in the headers, but consumers of the static library
# need it on their link line (and armopt::dynamics already exposes it). NLopt stays private.
target_link_libraries(armopt_identification
  PUBLIC armopt::dynamics Ceres::ceres
  PRIVATE NLopt::nlopt $<BUILD_INTERFACE:armopt_warnings>)
