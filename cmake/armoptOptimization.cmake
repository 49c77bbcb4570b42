# Optimization levels by what the code does (a build-time aid: no result depends on it).
#
# The libraries build at the build type's level (-O3 in Release): the dynamics, the integrators,
# the transcription's callbacks, the period maps, the controllers' per-tick code and the fits'
# residuals are where a user's run spends its time, and -O2 there measured 14-40 % slower (the
# articulated-body algorithm, an RK4 step, a fit's residual evaluation; bench/).
#
# Setup code runs once per command: reading and writing files, reports, the Riccati and Lyapunov
# solvers of a design, drawing plants, orchestrating runs. It is a small share of any run's time
# but a fifth of the libraries' compile time, and compiles ~20 % faster at -O1 (care.cpp 40 -> 31 s
# of CPU); the functions it calls per step are in the optimized files.
set(ARMOPT_SETUP_OPTIMIZATION -O1 CACHE STRING
  "Optimization flag of the libraries' setup code in optimized builds (file formats, reports, one-off designs)")

# armopt_setup_sources(<file>...): files of the current directory's target that are setup code.
# Only optimized builds are changed (a Debug build keeps -O0 for the debugger).
function(armopt_setup_sources)
  set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS
    "$<$<CONFIG:Release,RelWithDebInfo>:${ARMOPT_SETUP_OPTIMIZATION}>")
endfunction()
