# Installs the libraries, their headers, the shipped models and problems, and a package config so
# that others can find_package(armopt) and link armopt::core, armopt::dynamics,
# armopt::optimal_control, armopt::arm_optimal_control, armopt::identification, armopt::control.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(armopt_installed_targets armopt_core armopt_dynamics armopt_optimal_control armopt_arm_optimal_control
    armopt_identification)
set(armopt_header_dirs core/include/ dynamics/include/ optimal_control/include/ optimal_control/arm/include/
    identification/include/)
if(TARGET armopt_control)
  list(APPEND armopt_installed_targets armopt_control)
  list(APPEND armopt_header_dirs control/include/)
endif()

install(DIRECTORY ${armopt_header_dirs} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ${armopt_installed_targets}
        EXPORT armoptTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT armoptTargets NAMESPACE armopt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt)

# The shipped models and problem files: the installed program and examples find them here.
install(DIRECTORY examples/models examples/problems DESTINATION ${CMAKE_INSTALL_DATADIR}/armopt)

configure_package_config_file(cmake/armoptConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/armoptConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt
  PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/armoptConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/armoptConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/armoptConfigVersion.cmake
              cmake/FindIpopt.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt)

# BUILD_SHARED_LIBS=ON (CMake's own switch) builds the libraries as shared objects. Installed, a
# library finds its siblings beside itself and a program or the Python module finds them through
# a path relative to itself ($ORIGIN), so an install prefix still works when moved; in the build
# tree CMake's absolute build RPATH applies.
if(BUILD_SHARED_LIBS)
  set_target_properties(${armopt_installed_targets} PROPERTIES INSTALL_RPATH "$ORIGIN")
  if(TARGET armopt)
    file(RELATIVE_PATH bin_to_lib /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
    set_target_properties(armopt PROPERTIES INSTALL_RPATH "$ORIGIN/${bin_to_lib}")
  endif()
  if(TARGET armopt_python)
    file(RELATIVE_PATH python_to_lib /${ARMOPT_PYTHON_INSTALL_DIR} /${CMAKE_INSTALL_LIBDIR})
    set_target_properties(armopt_python PROPERTIES INSTALL_RPATH "$ORIGIN/${python_to_lib}")
  endif()
endif()
