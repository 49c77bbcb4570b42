// forEachTask and workerCount (control/include/armopt/control/parallel.hpp).
#include "armopt/control/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace armopt::control {

int forEachTask(int tasks, int workers, const std::function<void(int task, int worker)>& run) {
  if (tasks <= 0) return 0;
  workers = std::clamp(workers, 1, tasks);
  std::atomic<int> next{0};
  std::atomic<int> lowest_failure{tasks};  // no task above it is started
  std::mutex failure_mutex;
  std::exception_ptr failure;
  const auto work = [&](int worker) {
    for (int task = next++; task < tasks && task < lowest_failure.load(); task = next++) {
      try {
        run(task, worker);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(failure_mutex);
        if (task < lowest_failure.load()) {
          lowest_failure = task;
          failure = std::current_exception();
        }
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers - 1));
  for (int w = 1; w < workers; ++w) {
    try {
      pool.emplace_back(work, w);
    } catch (const std::system_error&) {
      break;  // no more threads: those running (this one at least) take the remaining tasks
    }
  }
  work(0);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return 1 + static_cast<int>(pool.size());
}

int workerCount(int requested, int tasks, const char* who) {
  if (requested < 0)
    throw std::invalid_argument(std::string(who) + ": threads must be >= 0 (0: all cores), got " +
                                std::to_string(requested));
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return std::clamp(requested == 0 ? cores : requested, 1, std::max(1, tasks));
}

}  // namespace armopt::control
