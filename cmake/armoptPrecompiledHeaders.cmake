# Precompiled headers for the build's own targets (a build-time aid only: never exported, never
# installed, no header of armopt depends on it).
#
# Why: most translation units of armopt include Eigen, and the tests, commands and bindings also
# include GoogleTest, nlohmann/json, CLI11 or pybind11. Parsing those headers again in every file
# was a large share of the build; a precompiled header parses them once per group.
#
# A group is one precompiled header shared (REUSE_FROM) by targets compiled with the same flags:
# GCC uses a precompiled header only when the options that shape it (-O level, -fPIC/-fPIE, the
# language standard) match those it was built with, and otherwise falls back to parsing the
# headers (-Winvalid-pch, which CMake adds, says so). Hence separate groups for the libraries
# (build-type level, -fPIC), the programs and tests (-O1, -fPIE) and the Python module.
#
# Only third-party and standard headers go in: armopt's own headers change during development,
# and each change would rebuild every file of the group.
#
# Every source keeps including what it uses, so ARMOPT_PRECOMPILE_HEADERS=OFF builds the same.
option(ARMOPT_PRECOMPILE_HEADERS "Precompile the third-party headers of the build's own targets" ON)

# The standard headers nearly every file of armopt includes.
set(ARMOPT_PCH_STANDARD
  <algorithm> <cmath> <cstdint> <functional> <limits> <memory> <optional> <sstream> <stdexcept>
  <string> <utility> <vector>)

# armopt_precompile_headers(<target> <group> <header>...): the first target of a group builds the
# group's header from the given list; the later ones reuse it (their own list is ignored, so give
# every target of a group the same list).
function(armopt_precompile_headers target group)
  if(NOT ARMOPT_PRECOMPILE_HEADERS)
    return()
  endif()
  # A shared library is compiled with -D<target>_EXPORTS (CMake's DEFINE_SYMBOL), which differs
  # from target to target, and GCC refuses a precompiled header built under other macros. armopt
  # marks no symbol for export (every symbol is visible), so the macro is cleared.
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "SHARED_LIBRARY" OR type STREQUAL "MODULE_LIBRARY")
    set_target_properties(${target} PROPERTIES DEFINE_SYMBOL "")
  endif()
  get_property(owner GLOBAL PROPERTY ARMOPT_PCH_OWNER_${group})
  if(owner)
    target_precompile_headers(${target} REUSE_FROM ${owner})
  else()
    set_property(GLOBAL PROPERTY ARMOPT_PCH_OWNER_${group} ${target})
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# ccache caches files compiled with a precompiled header only when told that the header's time
# stamps and macros may be trusted (ccache's manual, "Precompiled headers").
if(ARMOPT_PRECOMPILE_HEADERS AND CMAKE_CXX_COMPILER_LAUNCHER MATCHES "ccache")
  set(CMAKE_CXX_COMPILER_LAUNCHER
    ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
    ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# The groups' header lists.
set(ARMOPT_PCH_LIBRARY <Eigen/Dense> <nlohmann/json.hpp> ${ARMOPT_PCH_STANDARD})
set(ARMOPT_PCH_TEST <gtest/gtest.h> <Eigen/Dense> <nlohmann/json.hpp> <filesystem> <fstream> <iostream> <random>
  ${ARMOPT_PCH_STANDARD})
set(ARMOPT_PCH_APP <CLI/CLI.hpp> <nlohmann/json.hpp> <Eigen/Core> <filesystem> <iostream> ${ARMOPT_PCH_STANDARD})
