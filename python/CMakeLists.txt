# Python bindings: the package `armopt` (python/armopt/__init__.py and the compiled _armopt) in
# ${CMAKE_BINARY_DIR}/python/armopt, importable with PYTHONPATH=<build dir>/python, installed to
# <prefix>/lib/python3/dist-packages/armopt (where Debian's python3 looks).
#
# The interpreter: Debian's /usr/bin/python3, which has python3-numpy, unless Python3_EXECUTABLE is
# given. A python3 found first on PATH (pyenv, a virtualenv) often lacks NumPy or is another
# version than python3-dev's headers, so PATH is not searched by default.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the armopt bindings")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(NOT Python3_FOUND OR NOT Python3_NumPy_FOUND)
  message(FATAL_ERROR "ARMOPT_BUILD_PYTHON is ON but no Python 3 with its headers and NumPy was found "
                      "(interpreter: '${Python3_EXECUTABLE}'): install the Debian packages python3-dev and "
                      "python3-numpy (scripts/install-deps), pass -DPython3_EXECUTABLE=..., or configure with "
                      "-DARMOPT_BUILD_PYTHON=OFF")
endif()
# Debian's pybind11 (pybind11-dev) uses the Python3 found above (FindPython mode).
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "ARMOPT_BUILD_PYTHON is ON but pybind11 was not found: install the Debian package "
                      "pybind11-dev (scripts/install-deps), or configure with -DARMOPT_BUILD_PYTHON=OFF")
endif()
message(STATUS "armopt Python bindings: ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

set(ARMOPT_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/armopt)
# NO_EXTRAS: no link-time optimization (it would re-optimize the whole module at every link for no
# measurable gain: the work is in the C++ libraries); symbols hidden as pybind11 requires.
pybind11_add_module(armopt_python MODULE NO_EXTRAS
  src/module.cpp
  src/dynamics.cpp
  src/planning.cpp
)
set_target_properties(armopt_python PROPERTIES
  OUTPUT_NAME _armopt
  LIBRARY_OUTPUT_DIRECTORY ${ARMOPT_PYTHON_DIR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
# The planning and control units are glue around calls that run for milliseconds or more in the
# C++ libraries: -O1 compiles them ~20 % faster (planning.cpp: 32.8 s -> 26.1 s of CPU, -Os 29.2 s)
# for no runtime that matters. module.cpp and dynamics.cpp stay at the build type's level: the
# argument checks and the fast dynamics calls are there.
#
# The control bindings are three files by topic (control_design.cpp, control_tracking.cpp,
# control_track.cpp) compiled as one unit (UNITY_BUILD; in an object library, because CMake leaves a
# file with COMPILE_OPTIONS of its own out of a unity source): every pybind11 unit parses the
# pybind11, Eigen and NumPy headers again and emits pybind11's out-of-line internals again, which
# made each extra unit cost about as much as the bindings themselves (figures: README.md, "Python").
add_library(armopt_python_control OBJECT src/control_design.cpp src/control_tracking.cpp src/control_track.cpp)
set_target_properties(armopt_python_control PROPERTIES
  UNITY_BUILD ON
  UNITY_BUILD_BATCH_SIZE 0
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(armopt_python_control PRIVATE
  pybind11::module armopt::dynamics armopt::arm_optimal_control armopt::identification armopt::control armopt_warnings)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/planning.cpp PROPERTIES COMPILE_OPTIONS -O1)
  target_compile_options(armopt_python_control PRIVATE -O1)
endif()
# The control unit's object through $<TARGET_OBJECTS>, which puts it after the module's own objects
# (linking the object library itself would put it first): the linker keeps the first copy of an
# inline function several units emit (pybind11's dispatcher, the Eigen casters), module.cpp's at the
# build type's level, as before.
target_link_libraries(armopt_python PRIVATE $<TARGET_OBJECTS:armopt_python_control>
  armopt::dynamics armopt::arm_optimal_control armopt::identification armopt::control armopt_warnings)
# The static libraries' symbols stay inside the module: without this they are interposable
# exports of a shared object and every call between their functions goes through the PLT (1,200
# exported symbols; measured: no change in optimize's instruction count, a smaller and safer
# module: only PyInit__armopt is exported).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT BUILD_SHARED_LIBS)
  target_link_options(armopt_python PRIVATE -Wl,--exclude-libs,ALL)
endif()

# The pure-Python part, copied beside the module (re-copied whenever a file changes), and
# armopt/_build.py: the interpreter and the NumPy the module was built for. An interpreter of the
# same version without NumPy of its own (pyenv's python3 on PATH) then finds that NumPy
# (python/armopt/__init__.py).
set(armopt_python_files armopt/__init__.py armopt/__init__.pyi armopt/_armopt.pyi armopt/py.typed)
foreach(f ${armopt_python_files})
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/${f} COPYONLY)
endforeach()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, os; print(os.path.dirname(os.path.dirname(numpy.__file__)))"
                OUTPUT_VARIABLE ARMOPT_NUMPY_PATH OUTPUT_STRIP_TRAILING_WHITESPACE)
configure_file(armopt/_build.py.in ${CMAKE_CURRENT_BINARY_DIR}/armopt/_build.py @ONLY)

# cmake --install: <prefix>/lib/python3/dist-packages/armopt, nothing outside the prefix.
set(ARMOPT_PYTHON_INSTALL_DIR lib/python3/dist-packages/armopt CACHE STRING
    "Where the armopt Python package is installed, relative to the prefix")
install(TARGETS armopt_python LIBRARY DESTINATION ${ARMOPT_PYTHON_INSTALL_DIR})
install(FILES ${armopt_python_files} ${CMAKE_CURRENT_BINARY_DIR}/armopt/_build.py
        DESTINATION ${ARMOPT_PYTHON_INSTALL_DIR})

if(ARMOPT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
