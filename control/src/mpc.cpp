// MPC of mpc.hpp: the horizon's transcription built once, the reference on its node grid, the
// shifted primal-dual warm start, the plan on the controller's ticks, the re-solve statistics.
#include "armopt/control/mpc.hpp"

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/arm_optimal_control/joint_load_constraint.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/core/json.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/mesh_refinement.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include <time.h>

namespace armopt::control {
namespace oc = optimal_control;
namespace aoc = arm_optimal_control;
namespace {

using Clock = std::chrono::steady_clock;

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// The reference at the horizon's node times: node g at g dt for g = 0..G (G dt >= T, the
// solution's own interpolants, as TrackingReference's ticks), x_f and u_hold beyond.
struct NodeGrid {
  Eigen::MatrixXd x, u;
  int last() const { return static_cast<int>(x.cols()) - 1; }
};

NodeGrid referenceGrid(const TrackingReference& ref, const oc::ContinuousDynamics& dynamics,
                       oc::Transcription::Method method, double interval) {
  const double T = ref.duration();
  const int intervals = std::max(1, static_cast<int>(std::ceil(T / interval - 1e-9)));
  const oc::Problem grid = interpolationProblem(ref.transcription().problem(), intervals * interval);
  const auto on_grid = oc::makeTranscription(method, dynamics, grid, oc::Mesh(intervals));
  const Eigen::VectorXd w = oc::interpolateSolution(ref.transcription(), ref.solution(), *on_grid);
  const Eigen::VectorXd t = on_grid->nodeTimes(w);
  NodeGrid g;
  g.x.resize(ref.nx(), on_grid->nodes());
  g.u.resize(ref.nu(), on_grid->nodes());
  for (int j = 0; j < on_grid->nodes(); ++j) {
    const bool past = t(j) >= T - 1e-9 * interval;
    g.x.col(j) = past ? ref.finalState() : Eigen::VectorXd(w.segment(on_grid->stateIndex(j), ref.nx()));
    ref.control(t(j), g.u.col(j));
    g.u.col(j) = g.u.col(j).cwiseMax(ref.uLower()).cwiseMin(ref.uUpper());
  }
  return g;
}

// A plan on the controller's ticks from `start`: the held torques and, for the feedback, the
// planned states.
struct Plan {
  int start = 0;
  bool valid = false;
  Eigen::MatrixXd u, x;
};

}  // namespace

std::string mpcBudgetName(MpcBudget b) { return b == MpcBudget::WallClock ? "wall-clock" : "iterations"; }

std::string mpcWarmStartName(MpcWarmStart w) {
  switch (w) {
    case MpcWarmStart::PrimalDual: return "primal-dual";
    case MpcWarmStart::Primal: return "primal";
    case MpcWarmStart::Cold: return "cold";
  }
  return "?";
}

struct MpcController::Impl {
  std::shared_ptr<const dynamics::Model> model;
  std::unique_ptr<aoc::ArmDynamics> dynamics;
  std::unique_ptr<aoc::JointLoadConstraint> loads;
  std::unique_ptr<oc::Transcription> tr;
  NodeGrid grid;
  oc::IpoptOptions ipopt;
  std::unique_ptr<oc::IpoptSession> session;  // keep_solver
  int ticks_per_solve = 0, intervals = 0, p = 0, M = 0, nz = 0, shift_nodes = 0, plan_ticks = 0;
  double h = 0.0, period = 0.0, horizon = 0.0, interval = 0.0;
  Eigen::VectorXd lower, upper;  // the variables' bounds (node 0's replaced by the measurement)
  Eigen::MatrixXd x_win, u_win, Qf;
  Eigen::VectorXd z0;
  oc::Duals duals0;
  // The solution the next start shifts (accepted, or an overrun's last iterate), its multipliers
  // and the grid index of its first node.
  Eigen::VectorXd z;
  oc::Duals duals;
  int z_node0 = 0;
  bool have = false;
  Plan active, pending;
  int pending_from = 0;
  int last_solved = -1;
  bool prepared = false;
  double prepare_seconds = 0.0;
  int prepare_iterations = 0;
  std::unique_ptr<TvlqrController> fallback;
  Eigen::VectorXd v, f0, f1, dx;

  // One solve from z0 (and duals0), in the kept session or afresh.
  oc::Result solve(const oc::IpoptOptions& o, bool with_duals) {
    if (session) {
      session->options() = o;
      return session->solve(z0, with_duals ? &duals0 : nullptr);
    }
    return with_duals ? oc::solveIpopt(*tr, z0, duals0, o) : oc::solveIpopt(*tr, z0, o);
  }

  // The reference over the horizon that starts at grid node g0, and the terminal weight there.
  void window(int g0, const TrackingReference& ref, const Tvlqr& gains) {
    for (int j = 0; j < M; ++j) {
      const int g = g0 + j;
      if (g <= grid.last()) {
        x_win.col(j) = grid.x.col(g);
        u_win.col(j) = grid.u.col(g);
      } else {
        x_win.col(j) = ref.finalState();
        u_win.col(j) = ref.holdTorque();
      }
    }
    const double t_end = (g0 + M - 1) * interval / p;
    const int k = std::min(ref.tickIndex(t_end + 1e-9 * h), gains.ticks());
    Qf = h * gains.S[static_cast<std::size_t>(k)];
    tr->setTrackingReference(x_win, u_win);
    tr->setTerminalWeight(Qf);
  }

  // z0 (and duals0): the reference's window, or the accepted solution shifted to start at g0.
  bool guess(int g0, MpcWarmStart mode) {
    const int nx = tr->nx(), nu = tr->nu();
    const bool warm = mode != MpcWarmStart::Cold && have && g0 >= z_node0 && g0 - z_node0 < M - 1;
    if (!warm) {
      for (int j = 0; j < M; ++j) {
        z0.segment(tr->stateIndex(j), nx) = x_win.col(j);
        z0.segment(tr->controlIndex(j), nu) = u_win.col(j);
      }
      z0 = z0.cwiseMax(lower).cwiseMin(upper);
      return false;
    }
    const int d = g0 - z_node0;
    // The tail continues along the reference with the deviation the solution ended with.
    // (The grid's last node lies at or past T: the final state, as everything beyond it.)
    dx = z.segment(tr->stateIndex(M - 1), nx) - grid.x.col(std::min(z_node0 + M - 1, grid.last()));
    for (int j = 0; j < M; ++j) {
      if (j + d < M) {
        z0.segment(tr->stateIndex(j), nz) = z.segment(tr->stateIndex(j + d), nz);
      } else {
        z0.segment(tr->stateIndex(j), nx) = x_win.col(j) + dx;
        z0.segment(tr->controlIndex(j), nu) = u_win.col(j);
      }
    }
    z0 = z0.cwiseMax(lower).cwiseMin(upper);
    if (mode != MpcWarmStart::PrimalDual) return false;
    const int rows = tr->numDefectRows() / intervals, di = d / p, ng = tr->ng();
    for (int k = 0; k < intervals; ++k)
      duals0.lambda.segment(k * rows, rows) = duals.lambda.segment(std::min(k + di, intervals - 1) * rows, rows);
    for (int j = 0; j < M; ++j) {
      const int s = std::min(j + d, M - 1);
      duals0.lambda.segment(tr->numDefectRows() + j * ng, ng) = duals.lambda.segment(tr->numDefectRows() + s * ng, ng);
      duals0.z_lower.segment(j * nz, nz) = duals.z_lower.segment(s * nz, nz);
      duals0.z_upper.segment(j * nz, nz) = duals.z_upper.segment(s * nz, nz);
    }
    duals0.barrier = duals.barrier;
    return true;
  }

  // The plan of solution z from controller tick `start`: means of the control interpolant over
  // each period (2-point Gauss-Legendre on the pieces between knots), clamped; the states by the
  // cubic Hermite through the knots and their slopes f (Hermite-Simpson's own cubic).
  void plan(const Eigen::VectorXd& sol, int start, bool states, const TrackingReference& ref, Plan& out) {
    const int nx = tr->nx(), nu = tr->nu();
    const double g = 0.5 / std::sqrt(3.0);
    for (int q = 0; q < plan_ticks; ++q) {
      double a = q * h;
      const double b_end = (q + 1) * h;
      out.u.col(q).setZero();
      while (a < b_end - 1e-12 * h) {
        const int k = std::min(static_cast<int>(std::floor(a / interval + 1e-9)), intervals - 1);
        const double b = std::min(b_end, (k + 1) * interval), mid = 0.5 * (a + b), len = b - a;
        for (const double s : {mid - g * len, mid + g * len}) {
          tr->control(sol, k, std::clamp(s / interval - k, 0.0, 1.0), v);
          out.u.col(q) += (0.5 * len / h) * v;
        }
        a = b;
      }
      out.u.col(q) = out.u.col(q).cwiseMax(ref.uLower()).cwiseMin(ref.uUpper());
      if (!states) continue;
      const int k = std::min(static_cast<int>(std::floor(q * h / interval + 1e-9)), intervals - 1);
      const double s = q * h / interval - k;
      const int n0 = tr->knotNode(k), n1 = tr->knotNode(k + 1);
      const auto x0 = sol.segment(tr->stateIndex(n0), nx), x1 = sol.segment(tr->stateIndex(n1), nx);
      dynamics->eval(x0, sol.segment(tr->controlIndex(n0), nu), f0);
      dynamics->eval(x1, sol.segment(tr->controlIndex(n1), nu), f1);
      const double s2 = s * s, s3 = s2 * s;
      out.x.col(q) = (2 * s3 - 3 * s2 + 1) * x0 + ((s3 - 2 * s2 + s) * interval) * f0 + (-2 * s3 + 3 * s2) * x1 +
                     ((s3 - s2) * interval) * f1;
    }
    out.start = start;
    out.valid = true;
  }
};

MpcController::MpcController(std::shared_ptr<const TrackingReference> reference, std::shared_ptr<const Tvlqr> gains,
                             MpcOptions options)
    : ReferenceController(std::move(reference)), gains_(std::move(gains)), options_(std::move(options)),
      impl_(std::make_unique<Impl>()) {
  const std::string who = "MPC: ";
  const TrackingReference& ref = *reference_;
  const MpcOptions& o = options_;
  if (!ref.model()) throw std::invalid_argument(who + "needs an arm reference (armReference): it carries the planning model");
  if (!gains_ || gains_->ticks() != ref.ticks() || gains_->S.empty() || gains_->hold.K.size() == 0)
    throw std::invalid_argument(who + "needs TVLQR gains designed along this reference (designTvlqr, with its hold)");
  if (!(o.rate > 0.0) || !std::isfinite(o.rate)) throw std::invalid_argument(who + "--mpc-rate must be positive (Hz)");
  Impl& m = *impl_;
  m.h = ref.period();
  const double ratio = ref.rate() / o.rate;
  m.ticks_per_solve = static_cast<int>(std::lround(ratio));
  if (m.ticks_per_solve < 1 || std::abs(ratio - m.ticks_per_solve) > 1e-9 * ratio)
    throw std::invalid_argument(who + "--mpc-rate " + num(o.rate) + " Hz must divide the controller rate " +
                                num(ref.rate()) + " Hz (--rate): re-solves fall on controller ticks");
  m.period = m.ticks_per_solve * m.h;
  if (o.intervals_per_period < 1) throw std::invalid_argument(who + "intervals_per_period must be >= 1");
  const double periods = o.horizon / m.period;
  const int whole = static_cast<int>(std::lround(periods));
  if (!(o.horizon > 0.0) || whole < 1 || std::abs(periods - whole) > 1e-6 * periods)
    throw std::invalid_argument(who + "--horizon " + num(o.horizon) +
                                " s must be a positive whole number of re-solve periods (" + num(m.period) +
                                " s at --mpc-rate " + num(o.rate) + " Hz)");
  if (o.max_iterations < 1) throw std::invalid_argument(who + "max_iterations must be >= 1");
  if (!(o.tol > 0.0)) throw std::invalid_argument(who + "tol must be positive");
  const int nx = ref.nx(), nu = ref.nu();
  const Eigen::MatrixXd Q = o.Q.size() ? o.Q : defaultTrackingQ(nu);
  const Eigen::MatrixXd R = o.R.size() ? o.R : defaultTrackingR(nu);
  if (Q.rows() != nx || Q.cols() != nx || R.rows() != nu || R.cols() != nu)
    throw std::invalid_argument(who + "Q must be " + std::to_string(nx) + " x " + std::to_string(nx) + " and R " +
                                std::to_string(nu) + " x " + std::to_string(nu));
  m.intervals = whole * o.intervals_per_period;
  m.horizon = whole * m.period;
  m.interval = m.period / o.intervals_per_period;
  m.plan_ticks = whole * m.ticks_per_solve;

  m.model = ref.model();
  m.dynamics = std::make_unique<aoc::ArmDynamics>(*m.model);
  const auto finite = [](const Eigen::VectorXd& v) { return v.size() > 0 && v.array().isFinite().any(); };
  if (finite(ref.jointForceLimit()) || finite(ref.jointTorqueLimit())) {
    const auto orInf = [nu](const Eigen::VectorXd& v) { return v.size() == nu ? v : Eigen::VectorXd::Constant(nu, kInf); };
    m.loads = std::make_unique<aoc::JointLoadConstraint>(*m.model, orInf(ref.jointForceLimit()), orInf(ref.jointTorqueLimit()));
  }
  oc::Problem hp = ref.transcription().problem();
  hp.initial_state = ref.states().col(0);
  hp.final_state.resize(0);
  hp.free_time.reset();
  hp.duration = m.horizon;
  hp.cost = oc::CostWeights{0.0, 0.0, 0.0};
  const oc::Transcription::Method method = ref.transcription().method();
  m.tr = oc::makeTranscription(method, *m.dynamics, hp, oc::Mesh(m.intervals), m.loads.get());
  m.p = m.tr->nodesPerInterval();
  m.M = m.tr->nodes();
  m.nz = nx + nu;
  m.shift_nodes = o.intervals_per_period * m.p;
  m.grid = referenceGrid(ref, *m.dynamics, method, m.interval);
  m.x_win.resize(nx, m.M);
  m.u_win.resize(nu, m.M);
  m.tr->setTrackingCost({Q, R, Eigen::MatrixXd::Zero(nx, nx), Eigen::MatrixXd::Zero(nx, m.M), Eigen::MatrixXd::Zero(nu, m.M)});
  m.lower.resize(m.tr->numVariables());
  m.upper.resize(m.tr->numVariables());
  m.tr->variableBounds(m.lower, m.upper);
  m.lower.head(nx).setConstant(-kInf);  // node 0 is the measurement, set per tick
  m.upper.head(nx).setConstant(kInf);
  m.z0.resize(m.tr->numVariables());
  m.duals0 = {Eigen::VectorXd::Zero(m.tr->numConstraints()), Eigen::VectorXd::Zero(m.tr->numVariables()),
              Eigen::VectorXd::Zero(m.tr->numVariables())};
  for (Plan* pl : {&m.active, &m.pending}) {
    pl->u.resize(nu, m.plan_ticks);
    pl->x.resize(nx, m.plan_ticks);
  }
  m.v.resize(nu);
  m.f0.resize(nx);
  m.f1.resize(nx);
  m.dx.resize(nx);
  m.ipopt.tol = o.tol;
  m.ipopt.max_iter = o.max_iterations;
  m.ipopt.hessian = o.hessian;
  if (o.budget == MpcBudget::WallClock) m.ipopt.wall_time_limit = m.period;
  m.ipopt.text_options = o.ipopt_options;
  m.fallback = std::make_unique<TvlqrController>(reference_, gains_);
  if (o.keep_solver) m.session = std::make_unique<oc::IpoptSession>(*m.tr, m.ipopt);
}

MpcController::~MpcController() = default;

std::unique_ptr<Controller> MpcController::clone() const {
  return std::make_unique<MpcController>(reference_, gains_, options_);
}

const optimal_control::Transcription& MpcController::transcription() const { return *impl_->tr; }

void MpcController::reset() {
  Impl& m = *impl_;
  ticks_.clear();
  ticks_.reserve(1024);
  m.last_solved = -1;
  m.have = false;
  m.active.valid = m.pending.valid = false;
  // Prepare: the first horizon from the reference's initial state, cold and without a budget
  // (done before the run starts, as a real controller would), so that tick 0 starts warm.
  const auto start = Clock::now();
  m.window(0, *reference_, *gains_);
  m.tr->setInitialState(reference_->states().col(0));
  m.guess(0, MpcWarmStart::Cold);
  m.z0.head(nx()) = reference_->states().col(0);
  oc::IpoptOptions first = m.ipopt;
  first.max_iter = 3000;
  first.wall_time_limit = kInf;
  const oc::Result r = m.solve(first, false);
  if (!r.success)
    throw std::runtime_error("MPC: the first horizon, from the reference's initial state, did not solve (" + r.status +
                             " after " + std::to_string(r.iterations) +
                             " iterations): check the trajectory belongs to the problem, or try another --horizon");
  m.z = r.z;
  m.duals = {r.lambda, r.z_lower, r.z_upper, r.barrier};
  m.z_node0 = 0;
  m.have = true;
  m.plan(m.z, 0, options_.feedback, *reference_, m.active);
  m.prepare_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  m.prepare_iterations = r.iterations;
  m.prepared = true;
}

void MpcController::solveAt(int k, const Eigen::Ref<const Eigen::VectorXd>& x) {
  Impl& m = *impl_;
  const auto start = Clock::now();
  const double cpu0 = threadCpuSeconds();
  const int g0 = (k / m.ticks_per_solve) * m.shift_nodes;
  m.window(g0, *reference_, *gains_);
  m.tr->setInitialState(x);
  const bool with_duals = m.guess(g0, options_.warm_start);
  m.z0.head(nx()) = x;
  const oc::Result r = m.solve(m.ipopt, with_duals);
  MpcTick tick;
  tick.t = reference_->tickTime(k);
  tick.iterations = r.iterations;
  tick.cost = r.cost;
  tick.function_seconds = r.function_seconds;
  tick.solver_seconds = r.solver_seconds;
  const bool out_of_budget = r.status == "Maximum_Iterations_Exceeded" || r.status == "User_Requested_Stop";
  tick.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const bool late = options_.budget == MpcBudget::WallClock && tick.seconds > m.period;
  tick.overrun = out_of_budget || late;
  tick.accepted = r.success && !tick.overrun && r.z.allFinite();
  const bool usable = r.iterate == "solution" && r.z.allFinite() && r.lambda.allFinite() &&
                      r.z_lower.allFinite() && r.z_upper.allFinite();
  if (tick.accepted || (tick.overrun && usable)) {  // the next start
    m.z = r.z;
    m.duals = {r.lambda, r.z_lower, r.z_upper, r.barrier};
    m.z_node0 = g0;
  }
  if (tick.accepted) {
    m.plan(m.z, k, options_.feedback, *reference_, m.pending);
    tick.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    // WallClock: the plan applies from the first controller tick after the solve ended.
    tick.latency_ticks = options_.budget == MpcBudget::WallClock
                             ? std::min(static_cast<int>(std::ceil(tick.seconds / m.h - 1e-9)), m.ticks_per_solve)
                             : 0;
    m.pending_from = k + tick.latency_ticks;
  }
  tick.cpu_seconds = threadCpuSeconds() - cpu0;
  ticks_.push_back(tick);
}

void MpcController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
  if (x.size() != nx() || u.size() != nu())
    throw std::invalid_argument("MpcController: x needs " + std::to_string(nx()) + " entries and u " + std::to_string(nu()));
  Impl& m = *impl_;
  if (!m.prepared) reset();
  const int k = reference_->tickIndex(t);
  if (k % m.ticks_per_solve == 0 && k != m.last_solved) {
    m.last_solved = k;
    const std::size_t before = ticks_.size();
    solveAt(k, x);
    if (ticks_.size() > before && ticks_.back().accepted) m.pending.valid = true;
  }
  if (m.pending.valid && k >= m.pending_from) {
    std::swap(m.active, m.pending);
    m.pending.valid = false;
  }
  const int q = k - m.active.start;
  if (!m.active.valid || q < 0 || q >= m.plan_ticks) {
    m.fallback->control(t, x, u);
    return;
  }
  u = m.active.u.col(q);
  if (options_.feedback) {
    const Eigen::MatrixXd& K = k < gains_->ticks() ? gains_->K[static_cast<std::size_t>(k)] : gains_->hold.K;
    m.dx = x - m.active.x.col(q);
    u.noalias() -= K * m.dx;
  }
}

MpcStats MpcController::stats() const {
  const Impl& m = *impl_;
  MpcStats s;
  s.period = m.period;
  s.horizon = m.horizon;
  s.intervals = m.intervals;
  s.prepare_seconds = m.prepare_seconds;
  s.prepare_iterations = m.prepare_iterations;
  s.ticks = static_cast<int>(ticks_.size());
  std::vector<double> seconds, iterations, cpu;
  for (const MpcTick& t : ticks_) {
    cpu.push_back(t.cpu_seconds);
    s.accepted += t.accepted;
    s.overruns += t.overrun;
    s.failures += !t.accepted && !t.overrun;
    seconds.push_back(t.seconds);
    iterations.push_back(t.iterations);
    s.iterations_total += t.iterations;
    s.iterations_max = std::max(s.iterations_max, t.iterations);
    s.seconds_mean += t.seconds / static_cast<double>(ticks_.size());
  }
  if (!ticks_.empty()) {
    s.seconds_median = quantile(seconds, 0.5);
    s.seconds_p95 = quantile(seconds, 0.95);
    s.seconds_max = quantile(seconds, 1.0);
    s.cpu_seconds_median = quantile(cpu, 0.5);
    s.cpu_seconds_p95 = quantile(cpu, 0.95);
    s.cpu_seconds_max = quantile(cpu, 1.0);
    s.iterations_median = quantile(iterations, 0.5);
    s.iterations_p95 = quantile(iterations, 0.95);
    s.iterations_mean = static_cast<double>(s.iterations_total) / static_cast<double>(ticks_.size());
  }
  s.real_time = s.seconds_p95 <= s.period;
  return s;
}

std::unique_ptr<MpcController> makeMpcController(std::shared_ptr<const TrackingReference> reference,
                                                 const MpcOptions& options) {
  TvlqrOptions t;
  t.Q = options.Q;
  t.R = options.R;
  auto gains = std::make_shared<const Tvlqr>(designTvlqr(*reference, t));
  return std::make_unique<MpcController>(std::move(reference), std::move(gains), options);
}

nlohmann::json mpcStatsJson(const MpcStats& s, const MpcOptions& o) {
  nlohmann::json j;
  j["rate"] = 1.0 / s.period;
  j["period"] = s.period;
  j["horizon"] = s.horizon;
  j["intervals"] = s.intervals;
  j["budget"] = mpcBudgetName(o.budget);
  j["max_iterations"] = o.max_iterations;
  j["warm_start"] = mpcWarmStartName(o.warm_start);
  j["feedback"] = o.feedback;
  j["ticks"] = s.ticks;
  j["accepted"] = s.accepted;
  j["overruns"] = s.overruns;
  j["failures"] = s.failures;
  j["solve_seconds"] = {{"median", s.seconds_median}, {"p95", s.seconds_p95}, {"max", s.seconds_max},
                        {"mean", s.seconds_mean}};
  j["cpu_seconds"] = {{"median", s.cpu_seconds_median}, {"p95", s.cpu_seconds_p95}, {"max", s.cpu_seconds_max}};
  j["iterations"] = {{"median", s.iterations_median}, {"p95", s.iterations_p95}, {"max", s.iterations_max},
                     {"mean", s.iterations_mean}, {"total", s.iterations_total}};
  j["real_time"] = s.real_time;
  j["prepare_seconds"] = s.prepare_seconds;
  j["prepare_iterations"] = s.prepare_iterations;
  return j;
}

}  // namespace armopt::control
