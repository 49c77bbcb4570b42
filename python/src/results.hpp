// Result objects shared by the binding units (planning.cpp makes them, control_tracking.cpp and
// control_track.cpp read them).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include <pybind11/pybind11.h>

#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/fit_file.hpp"
#include "armopt/identification/log.hpp"

namespace armopt::python {

namespace py = pybind11;

// optimize(): the problem it solved (for the summary, the files and a tracking reference).
struct OptimizeResult {
  std::shared_ptr<const arm_optimal_control::ArmProblem> problem;
  arm_optimal_control::OptimizeReport report;
};

// A problem argument (planning.cpp): a dict (relative paths against the current directory), JSON
// text (the same), or a path to a problem file (relative paths against its directory).
arm_optimal_control::ArmProblem problemArgument(pybind11::handle problem);

// Ipopt with Debian's sequential MUMPS keeps global state: one solve at a time per process.
// optimize() and track_trajectory(controller="mpc") take this lock (with the GIL released), and
// Python sees it as armopt.ipopt_lock (results.inc): a user can hold it around calls of their own
// and a test can see who waits for it. Recursive, so that a thread holding it from Python can
// still call optimize(); `waiting` counts the threads inside lock() that do not hold it yet.
class SolverLock {
 public:
  void lock();
  bool try_lock();
  void unlock();
  bool locked() const { return depth_.load() > 0; }
  int waiting() const { return waiting_.load(); }
  bool heldByThisThread() const { return depth_.load() > 0 && owner_.load() == std::this_thread::get_id(); }

 private:
  void acquired();
  std::recursive_mutex mutex_;
  std::atomic<int> waiting_{0}, depth_{0};
  std::atomic<std::thread::id> owner_{};
};
SolverLock& optimizeLock();

// Pickled states (results.inc; common.hpp, pickleState): every field. The problem travels as its
// problem-file JSON with the model inline (problemToJson: exact; no file is read on unpickling)
// plus its source and model_source strings.
py::tuple problemState(const arm_optimal_control::ArmProblem& problem);
arm_optimal_control::ArmProblem problemFromState(py::handle state);
py::tuple optimizeResultState(const OptimizeResult& result);
std::shared_ptr<OptimizeResult> optimizeResultFromState(const py::tuple& state);
py::tuple trajectoryState(const optimal_control::Trajectory& trajectory);
optimal_control::Trajectory trajectoryFromState(py::handle state);

// identify(): the fit with the log and names it was made from (for the fit JSON).
struct FitHandle {
  identification::FitResult fit;
  identification::Log log;
  identification::FitContext context;
};

}  // namespace armopt::python
