// Independent tasks on a few threads, with results and failures that do not depend on how many.
//
// forEachTask(tasks, workers, run) calls run(task, worker) once for every task in [0, tasks), on
// `workers` workers: the calling thread is worker 0, the others are std::threads started for the
// call and joined before it returns. Tasks are handed out one at a time in increasing order, so a
// free worker takes the next one and tasks of very different cost (closed-loop runs that settle or
// diverge, plants near and far from the nominal) balance themselves. `worker`, in [0, workers),
// lets the caller keep one workspace per worker (a controller's clone, a period map, an
// integrator) without locks; each task writes only its own slot of the caller's output.
//
// A failure is the same for any worker count: when tasks throw, the exception rethrown is that of
// the lowest-index failing task, the one a sequential loop would have stopped at. Once task f has
// thrown, no task above f is started (every task below f was handed out before it, so all of them
// run and any earlier failure among them is still found); what skipped tasks would have written
// stays unwritten. If the system refuses a thread (std::system_error), the workers already running
// take the remaining tasks.
//
// Drake's systems/analysis/monte_carlo.cc and common/parallelism.h serve the same purpose; this is
// the plain-std::thread form of the control module's three loops (Monte Carlo plants, region-of-
// attraction samples, TVLQR period-map chunks).
#pragma once

#include <functional>

namespace armopt::control {

// Runs every task as above; returns the number of workers that ran (at most `workers`, at least 1
// when tasks > 0; 0 when tasks == 0). `workers` < 1 is taken as 1, more than `tasks` as `tasks`.
int forEachTask(int tasks, int workers, const std::function<void(int task, int worker)>& run);

// The worker count for `requested` threads (0: std::thread::hardware_concurrency(), or 1 where
// the system does not say), at most one per task and at least 1. Throws std::invalid_argument
// naming `who` when requested < 0.
int workerCount(int requested, int tasks, const char* who);

}  // namespace armopt::control
