# Installs the libraries and headers with a package config so that others can
# find_package(armopt) and link armopt::dynamics, armopt::optimal_control, armopt::identification.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY dynamics/include/ optimal_control/include/ identification/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS armopt_dynamics armopt_optimal_control armopt_identification armopt_warnings
        EXPORT armoptTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT armoptTargets NAMESPACE armopt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt)
configure_package_config_file(cmake/armoptConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/armoptConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/armoptConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/armoptConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/armoptConfigVersion.cmake
              cmake/FindIpopt.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armopt)
