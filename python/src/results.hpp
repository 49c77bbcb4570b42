// Result objects shared by the binding units (planning.cpp makes them, control.cpp reads them).
#pragma once

#include <memory>
#include <mutex>

#include <pybind11/pybind11.h>

#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/fit_file.hpp"
#include "armopt/identification/log.hpp"

namespace armopt::python {

// optimize(): the problem it solved (for the summary, the files and a tracking reference).
struct OptimizeResult {
  std::shared_ptr<const arm_optimal_control::ArmProblem> problem;
  arm_optimal_control::OptimizeReport report;
};

// A problem argument (planning.cpp): a dict (relative paths against the current directory), JSON
// text (the same), or a path to a problem file (relative paths against its directory).
arm_optimal_control::ArmProblem problemArgument(pybind11::handle problem);

// Ipopt with Debian's sequential MUMPS keeps global state: one solve at a time per process.
// optimize() and track_trajectory(controller="mpc") take it (planning.cpp defines it).
std::mutex& optimizeLock();

// identify(): the fit with the log and names it was made from (for the fit JSON).
struct FitHandle {
  identification::FitResult fit;
  identification::Log log;
  identification::FitContext context;
};

}  // namespace armopt::python
