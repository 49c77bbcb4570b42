#include "start_pool.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <iostream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

namespace armopt::arm_optimal_control::detail {
namespace {

using json = nlohmann::json;
namespace oc = optimal_control;

json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
Eigen::VectorXd vec(const json& j) {
  const auto v = j.get<std::vector<double>>();
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
json mat(const Eigen::MatrixXd& m) {
  return {{"rows", m.rows()}, {"data", std::vector<double>(m.data(), m.data() + m.size())}};
}
Eigen::MatrixXd mat(const json& j) {
  const auto v = j["data"].get<std::vector<double>>();
  const auto rows = j["rows"].get<Eigen::Index>();
  return Eigen::Map<const Eigen::MatrixXd>(v.data(), rows, rows ? static_cast<Eigen::Index>(v.size()) / rows : 0);
}

// Every field of a Result, doubles bit-exact (CBOR keeps IEEE doubles as they are).
json toJson(const oc::Result& r) {
  return {{"solver", r.solver}, {"status", r.status}, {"detail", r.detail}, {"success", r.success},
          {"acceptable", r.acceptable}, {"iterate", r.iterate}, {"cost", r.cost}, {"iterations", r.iterations},
          {"solve_seconds", r.solve_seconds}, {"function_seconds", r.function_seconds},
          {"solver_seconds", r.solver_seconds}, {"duration", r.duration}, {"t", vec(r.trajectory.t)},
          {"x", mat(r.trajectory.x)}, {"u", mat(r.trajectory.u)}, {"node", r.trajectory.node},
          {"max_defect", r.max_defect}, {"max_violation", r.max_violation}, {"variables", r.variables},
          {"constraints", r.constraints}, {"hessian", r.hessian}, {"z", vec(r.z)}, {"lambda", vec(r.lambda)},
          {"z_lower", vec(r.z_lower)}, {"z_upper", vec(r.z_upper)}, {"barrier", r.barrier}};
}

double number(const json& j) {  // NaN and infinities travel as CBOR doubles; null is NaN
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

oc::Result fromJson(const json& j) {
  oc::Result r;
  r.solver = j["solver"];
  r.status = j["status"];
  r.detail = j["detail"];
  r.success = j["success"];
  r.acceptable = j["acceptable"];
  r.iterate = j["iterate"];
  r.cost = number(j["cost"]);
  r.iterations = j["iterations"];
  r.solve_seconds = number(j["solve_seconds"]);
  r.function_seconds = number(j["function_seconds"]);
  r.solver_seconds = number(j["solver_seconds"]);
  r.duration = number(j["duration"]);
  r.trajectory.t = vec(j["t"]);
  r.trajectory.x = mat(j["x"]);
  r.trajectory.u = mat(j["u"]);
  r.trajectory.node = j["node"].get<std::vector<int>>();
  r.max_defect = number(j["max_defect"]);
  r.max_violation = number(j["max_violation"]);
  r.variables = j["variables"];
  r.constraints = j["constraints"];
  r.hessian = j["hessian"];
  r.z = vec(j["z"]);
  r.lambda = vec(j["lambda"]);
  r.z_lower = vec(j["z_lower"]);
  r.z_upper = vec(j["z_upper"]);
  r.barrier = number(j["barrier"]);
  return r;
}

void writeAll(int fd, const std::vector<std::uint8_t>& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) _exit(3);
    done += static_cast<std::size_t>(w);
  }
}

struct Child {
  int index = -1;
  pid_t pid = -1;
  int fd = -1;
  std::vector<std::uint8_t> bytes;
};

StartOutcome collect(Child& c) {
  int status = 0;
  while (::waitpid(c.pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status))
    throw std::runtime_error("start " + std::to_string(c.index) + ": its solver process died of signal " +
                             std::to_string(WTERMSIG(status)));
  json j;
  try {
    j = json::from_cbor(c.bytes);
  } catch (const json::exception&) {
    throw std::runtime_error("start " + std::to_string(c.index) + ": its solver process exited (" +
                             std::to_string(WEXITSTATUS(status)) + ") without a result");
  }
  if (j.contains("error")) throw std::runtime_error(j["error"].get<std::string>());
  StartOutcome o;
  for (const json& p : j["phases"]) o.phases.push_back(p);
  for (const json& r : j["results"]) o.results.push_back(fromJson(r));
  return o;
}

}  // namespace

std::vector<StartOutcome> runStarts(int count, int processes, const std::function<StartOutcome(int)>& work) {
  std::vector<StartOutcome> out(static_cast<std::size_t>(count));
  if (processes <= 1 || count <= 1) {
    for (int i = 0; i < count; ++i) out[static_cast<std::size_t>(i)] = work(i);
    return out;
  }
  std::cout.flush();  // a child must not inherit (and print again) buffered output
  std::cerr.flush();
  std::fflush(nullptr);
  std::vector<Child> running;
  int next = 0;
  std::string failure;
  auto launch = [&](int index) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error(std::string("parallel starts: pipe: ") + std::strerror(errno));
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      throw std::runtime_error(std::string("parallel starts: fork: ") + std::strerror(errno));
    }
    if (pid == 0) {  // the child: solve, send, and leave without running the parent's atexit work
      ::close(fds[0]);
      json j;
      try {
        const StartOutcome o = work(index);
        j["phases"] = o.phases;
        json results = json::array();
        for (const oc::Result& r : o.results) results.push_back(toJson(r));
        j["results"] = std::move(results);
      } catch (const std::exception& e) {
        j = {{"error", e.what()}};
      }
      writeAll(fds[1], json::to_cbor(j));
      ::close(fds[1]);
      _exit(0);
    }
    ::close(fds[1]);
    running.push_back({index, pid, fds[0], {}});
  };
  while (next < count || !running.empty()) {
    while (next < count && static_cast<int>(running.size()) < processes) launch(next++);
    std::vector<pollfd> p;
    for (const Child& c : running) p.push_back({c.fd, POLLIN, 0});
    if (::poll(p.data(), p.size(), -1) < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("parallel starts: poll: ") + std::strerror(errno));
    }
    for (std::size_t k = running.size(); k-- > 0;) {
      if (!(p[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Child& c = running[k];
      std::uint8_t buf[65536];
      const ssize_t n = ::read(c.fd, buf, sizeof buf);
      if (n > 0) {
        c.bytes.insert(c.bytes.end(), buf, buf + n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      ::close(c.fd);
      try {
        out[static_cast<std::size_t>(c.index)] = collect(c);
      } catch (const std::exception& e) {
        if (failure.empty()) failure = e.what();
      }
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
    }
  }
  if (!failure.empty()) throw std::runtime_error(failure);
  return out;
}

}  // namespace armopt::arm_optimal_control::detail
