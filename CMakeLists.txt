cmake_minimum_required(VERSION 3.25)
project(armopt VERSION 0.1.0 LANGUAGES CXX)

# Everything comes from Debian packages (scripts/install-deps); nothing is downloaded here.
option(ARMOPT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ARMOPT_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(ARMOPT_BUILD_EXAMPLES "Build the example programs" ON)
option(ARMOPT_BUILD_APPS "Build the armopt command line" ON)
# ON: pybind11-dev, python3-dev and python3-numpy are required (python/CMakeLists.txt says which is missing).
option(ARMOPT_BUILD_PYTHON "Build the Python bindings (import armopt)" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()
include(cmake/armoptPrecompiledHeaders.cmake)
include(cmake/armoptOptimization.cmake)
include(cmake/armoptSanitizers.cmake)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Ipopt REQUIRED)          # cmake/FindIpopt.cmake (Debian ships only a .pc file)
# NLopt's own config (Debian: libnlopt-dev). Its nlopt.hpp wraps the C API header-only, so the C
# library target NLopt::nlopt is all armopt links.
find_package(NLopt 2.7 REQUIRED CONFIG)
if(NOT TARGET NLopt::nlopt AND TARGET NLopt::nlopt_cxx)  # the C++ build's config was found instead
  add_library(NLopt::nlopt INTERFACE IMPORTED)
  target_link_libraries(NLopt::nlopt INTERFACE NLopt::nlopt_cxx)
endif()

# Warnings on for our own targets only (not for the headers of Eigen, Ceres or Ipopt).
add_library(armopt_warnings INTERFACE)
target_compile_options(armopt_warnings INTERFACE -Wall -Wextra)

add_subdirectory(core)
add_subdirectory(dynamics)
add_subdirectory(optimal_control)
add_subdirectory(identification)
add_subdirectory(control)

if(ARMOPT_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  add_subdirectory(apps)
endif()
if(ARMOPT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(ARMOPT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ARMOPT_BUILD_FUZZERS)
  enable_testing()
  add_subdirectory(fuzz)
endif()
if(ARMOPT_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(ARMOPT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(cmake/armoptPackage.cmake)
