// Runs independent solves in parallel child processes (internal to the arm layer).
//
// Ipopt with Debian's sequential MUMPS (libmumps-seq) is not thread-safe: MUMPS keeps its state
// in Fortran module variables and the sequential build's MPI stub is process-global, so two
// solves in threads of one process share them. Processes share nothing: each start is solved in
// a forked child that sends its results back through a pipe. The child runs exactly the code a
// sequential run would, on the same inputs, so the results are bit-for-bit those of a sequential
// run (tests/arm_optimal_control/test_solve.cpp checks it).
#pragma once

#include <functional>
#include <vector>

#include "armopt/optimal_control/result.hpp"

namespace armopt::arm_optimal_control::detail {

/// What one start produced: the solves made (a warm attempt that failed, then the cold retry,
/// or just one), in order.
struct StartOutcome {
  std::vector<std::string> phases;
  std::vector<optimal_control::Result> results;
};

/// outcomes[i] = work(i) for i in [0, count), with at most `processes` running at once (1 or
/// count == 1: in this process, no fork). Throws std::runtime_error when a child fails (its
/// message, or how it died).
std::vector<StartOutcome> runStarts(int count, int processes, const std::function<StartOutcome(int)>& work);

}  // namespace armopt::arm_optimal_control::detail
