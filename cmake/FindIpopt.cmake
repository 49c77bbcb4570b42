# FindIpopt: Debian's coinor-libipopt-dev ships ipopt.pc but no CMake config.
# Defines the imported target Ipopt::Ipopt.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  set(_armopt_old_pc_path "$ENV{PKG_CONFIG_PATH}")
  set(ENV{PKG_CONFIG_PATH} "/usr/lib/pkgconfig:$ENV{PKG_CONFIG_PATH}")
  pkg_check_modules(PC_IPOPT QUIET ipopt)
  set(ENV{PKG_CONFIG_PATH} "${_armopt_old_pc_path}")
endif()
find_path(Ipopt_INCLUDE_DIR NAMES IpTNLP.hpp HINTS ${PC_IPOPT_INCLUDE_DIRS} PATH_SUFFIXES coin coin-or)
find_library(Ipopt_LIBRARY NAMES ipopt HINTS ${PC_IPOPT_LIBRARY_DIRS})
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Ipopt REQUIRED_VARS Ipopt_LIBRARY Ipopt_INCLUDE_DIR)
if(Ipopt_FOUND AND NOT TARGET Ipopt::Ipopt)
  add_library(Ipopt::Ipopt UNKNOWN IMPORTED)
  set_target_properties(Ipopt::Ipopt PROPERTIES
    IMPORTED_LOCATION "${Ipopt_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${Ipopt_INCLUDE_DIR}"
    INTERFACE_COMPILE_DEFINITIONS "HAVE_CSTDDEF")
endif()
mark_as_advanced(Ipopt_INCLUDE_DIR Ipopt_LIBRARY)
