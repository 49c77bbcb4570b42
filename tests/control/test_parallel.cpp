// forEachTask: every task once, on at most the workers asked for; the failure rethrown is the
// lowest-index failing task's for any worker count, even when a later task fails first.
#include "armopt/control/parallel.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

namespace {

using armopt::control::forEachTask;
using armopt::control::workerCount;

constexpr int kParallelTasks = 60;

TEST(ForEachTask, RunsEveryTaskOnceOnAtMostTheWorkersAsked) {
  for (int workers = 1; workers <= 4; ++workers) {
    std::array<std::atomic<int>, kParallelTasks> runs{};
    std::array<std::atomic<int>, 4> by_worker{};
    const int ran = forEachTask(kParallelTasks, workers, [&](int task, int worker) {
      ASSERT_GE(worker, 0);
      ASSERT_LT(worker, workers);
      ++runs[static_cast<std::size_t>(task)];
      ++by_worker[static_cast<std::size_t>(worker)];
    });
    EXPECT_GE(ran, 1);
    EXPECT_LE(ran, workers);
    int total = 0;
    for (int t = 0; t < kParallelTasks; ++t) EXPECT_EQ(runs[static_cast<std::size_t>(t)], 1) << "task " << t;
    for (int w = 0; w < 4; ++w) {
      total += by_worker[static_cast<std::size_t>(w)];
      if (w >= ran) {
        EXPECT_EQ(by_worker[static_cast<std::size_t>(w)], 0) << "worker " << w << " of " << ran;
      }
    }
    EXPECT_EQ(total, kParallelTasks);
  }
  EXPECT_EQ(forEachTask(0, 3, [](int, int) { FAIL() << "no task to run"; }), 0);
  EXPECT_EQ(forEachTask(2, 8, [](int, int) {}), 2);  // one worker per task at most
  EXPECT_EQ(forEachTask(5, 0, [](int, int worker) { EXPECT_EQ(worker, 0); }), 1);
}

// Task 17 fails after a pause, so that with two workers or more task 18 (also failing) throws
// first: the error must still be task 17's, as in a sequential loop.
TEST(ForEachTask, RethrowsTheLowestFailingTaskForAnyWorkerCount) {
  for (int workers = 1; workers <= 4; ++workers) {
    for (int repeat = 0; repeat < 3; ++repeat) {
      std::array<std::atomic<int>, kParallelTasks> runs{};
      std::string message;
      try {
        forEachTask(kParallelTasks, workers, [&](int task, int) {
          ++runs[static_cast<std::size_t>(task)];
          if (task == 17) std::this_thread::sleep_for(std::chrono::milliseconds(20));
          if (task == 17 || task == 18 || task == 40 || task == 59)
            throw std::runtime_error("task " + std::to_string(task) + " failed");
        });
      } catch (const std::runtime_error& e) {
        message = e.what();
      }
      EXPECT_EQ(message, "task 17 failed") << workers << " workers";
      for (int t = 0; t <= 17; ++t) EXPECT_EQ(runs[static_cast<std::size_t>(t)], 1) << "task " << t;
      // On one worker it is the sequential loop: nothing after the failure runs. (On more, the
      // tasks others took while 17 slept have run; how many is up to the scheduler.)
      if (workers == 1) {
        for (int t = 18; t < kParallelTasks; ++t) EXPECT_EQ(runs[static_cast<std::size_t>(t)], 0) << "task " << t;
      }
    }
  }
}

TEST(ForEachTask, WorkerCountClampsAndRefusesNegative) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  EXPECT_EQ(workerCount(0, 1000, "here"), cores);
  EXPECT_EQ(workerCount(3, 1000, "here"), 3);
  EXPECT_EQ(workerCount(8, 5, "here"), 5);
  EXPECT_EQ(workerCount(4, 0, "here"), 1);
  try {
    workerCount(-2, 10, "runSomething");
    FAIL() << "threads -2 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "runSomething: threads must be >= 0 (0: all cores), got -2");
  }
}

}  // namespace
