#include "armopt/dynamics/simulate.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/limits.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

namespace armopt::dynamics {

using core::columnName;
using core::Dopri5;
using core::Dopri5Options;
using core::formatNumber;
using core::requireIncreasing;
using core::RungeKutta4;
using core::Table;
using core::writeCsv;

// ---------------------------------------------------------------------------------------------
// Input

Input Input::zeroOrderHold(Eigen::VectorXd times, Eigen::MatrixXd values) {
  if (times.size() == 0) throw std::invalid_argument("zero-order-hold input: no rows (give at least one time and row)");
  if (values.rows() != times.size())
    throw std::invalid_argument("zero-order-hold input: " + std::to_string(times.size()) + " times but " +
                                std::to_string(values.rows()) + " rows of values (one row per time)");
  if (values.cols() < 1) throw std::invalid_argument("zero-order-hold input: the rows have no entries");
  for (Eigen::Index k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k]) || !values.row(k).allFinite())
      throw std::invalid_argument("zero-order-hold input: row " + std::to_string(k) + " (t = " +
                                  formatNumber(times[k]) + ") is not finite");
    if (k > 0 && !(times[k] > times[k - 1]))
      throw std::invalid_argument("zero-order-hold input: times must increase strictly, but row " + std::to_string(k) +
                                  " has t = " + formatNumber(times[k]) + " after " + formatNumber(times[k - 1]));
  }
  Input in;
  in.kind_ = Kind::ZeroOrderHold;
  in.times_ = std::move(times);
  in.values_ = std::move(values);
  return in;
}

Input Input::zeroOrderHold(const Table& table, int joints) {
  if (joints < 1) throw std::invalid_argument("zero-order-hold input: joints must be >= 1");
  const std::string expected = "columns t, u1.." + columnName("u", joints);
  if (!table.has("t"))
    throw std::invalid_argument(table.source + ": missing column 't' (an input table needs " + expected + ")");
  for (int i = 1; i <= joints; ++i)
    if (!table.has(columnName("u", i)))
      throw std::invalid_argument(table.source + ": missing column '" + columnName("u", i) + "' (an input table for " +
                                  std::to_string(joints) + " joints needs " + expected + ")");
  const std::string extra = columnName("u", joints + 1);
  if (table.has(extra))
    throw std::invalid_argument(table.source + ": has column '" + extra + "' but the model has " +
                                std::to_string(joints) + " joints: is this an input for another arm?");
  if (table.rows() < 1) throw std::invalid_argument(table.source + ": no rows");
  requireIncreasing(table, "t");
  return zeroOrderHold(table.column("t"), table.columns("u", joints));
}

Input Input::callback(Callback f) {
  if (!f) throw std::invalid_argument("callback input: the function is empty");
  Input in;
  in.kind_ = Kind::Callback;
  in.callback_ = std::move(f);
  return in;
}

int Input::rowAt(double t) const {
  const double* b = times_.data();
  const double* e = b + times_.size();
  const auto k = std::upper_bound(b, e, t) - b - 1;  // the last row with t_k <= t
  return k < 0 ? 0 : static_cast<int>(k);            // before the first row: the first row
}

// ---------------------------------------------------------------------------------------------
// Log

void writeSimulationLog(const std::string& path, const SimulationLog& log) {
  writeCsv(path, log.toTable("simulation"));
}

Eigen::VectorXd sampleTimes(double duration, double rate_hz) {
  if (!(duration > 0.0) || !std::isfinite(duration))
    throw std::invalid_argument("simulate: the duration must be a positive number of seconds, got " + formatNumber(duration));
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument("simulate: the rate must be a positive number of samples per second (Hz), got " +
                                formatNumber(rate_hz));
  const double last = std::floor(duration * rate_hz + 1e-9);
  // 1e8 samples of a 3-joint log are ~8 GB: certainly a unit mistake (ms for s, or kHz for Hz).
  if (last >= 1e8)
    throw std::invalid_argument("simulate: duration " + formatNumber(duration) + " s at " + formatNumber(rate_hz) +
                                " Hz asks for more than 1e8 samples; check the units (s, Hz)");
  const auto count = static_cast<Eigen::Index>(last) + 1;
  Eigen::VectorXd t(count);
  for (Eigen::Index k = 0; k < count; ++k) t[k] = static_cast<double>(k) / rate_hz;
  if (std::abs(duration * rate_hz - last) <= 1e-9) t[count - 1] = duration;
  return t;
}

// ---------------------------------------------------------------------------------------------
// Simulation

namespace {

void validate(const Model& model, const Eigen::VectorXd& x0, const Input& input, const SimulateOptions& o) {
  const int n = model.nq();
  if (n < 1) throw std::invalid_argument("simulate: the model has no links");
  if (x0.size() != 2 * n)
    throw std::invalid_argument("simulate: x0 has " + std::to_string(x0.size()) + " entries; the model '" + model.name +
                                "' has " + std::to_string(n) + " joints, so x0 = (q1..q" + std::to_string(n) +
                                ", qd1..qd" + std::to_string(n) + ") needs " + std::to_string(2 * n));
  if (!x0.allFinite()) throw std::invalid_argument("simulate: x0 is not finite");
  if (const std::string what = stateMagnitudeProblem(x0, n); !what.empty())
    throw std::invalid_argument("simulate: x0: " + what);
  if (input.kind() == Input::Kind::ZeroOrderHold && input.size() != n)
    throw std::invalid_argument("simulate: the input table has " + std::to_string(input.size()) +
                                " torques per row, the model '" + model.name + "' has " + std::to_string(n) + " joints");
  if (!(o.sigma_q >= 0.0 && o.sigma_q <= SimulateOptions::max_sigma_q))
    throw std::invalid_argument("simulate: sigma_q must be in [0, 10] rad, got " + formatNumber(o.sigma_q));
  if (!(o.sigma_qd >= 0.0 && o.sigma_qd <= SimulateOptions::max_sigma_qd))
    throw std::invalid_argument("simulate: sigma_qd must be in [0, 1000] rad/s, got " + formatNumber(o.sigma_qd));
  if (o.integrator == IntegratorKind::RungeKutta4 && (!(o.rk4_step > 0.0) || !std::isfinite(o.rk4_step)))
    throw std::invalid_argument("simulate: rk4_step must be a positive number of seconds, got " + formatNumber(o.rk4_step));
}

// Stops a DOPRI5 run whose step size has collapsed (SimulateOptions::max_steps says when) long
// before the step cap: a stiff model within the limits (a milligram link under friction 1e4:
// its friction over its inertia, ~1e15 /s, holds the explicit method's step near 3.3e-15 s) would
// otherwise spend the whole cap, seconds of CPU, to reach t ~ 3e-8 s. Hairer's stiffness test
// (dopri5.f, NSTIFF: h * lambda > 3.25) would also flag a stiff run that does finish (a light
// link under friction 1e3: ~1e6 steps for 1 s), so the test here is whether the run can finish.
class PaceGuard {
  static std::string brief(double v) { return core::shortNumber(v, 3); }

 public:
  PaceGuard(const core::IntegratorStats& stats, double t_end, long max_steps)
      : stats_(stats), t_end_(t_end), max_steps_(max_steps), window_(std::max(10000L, max_steps / 100)),
        next_(window_) {}
  // Called with each evaluation's time (a stage time: within one step of the solution's).
  void check(double t) {
    if (stats_.steps < next_) return;
    const long steps = stats_.steps, window = steps - steps_;
    const double advanced = t - t_, remaining = t_end_ - t;
    const double projected = static_cast<double>(steps) +
                             (advanced > 0.0 ? static_cast<double>(window) * remaining / advanced : INFINITY);
    if (projected > kFactor * static_cast<double>(max_steps_))
      throw core::IntegrationError(
          "simulate: the step size has collapsed: the last " + std::to_string(window) + " steps advanced " +
              brief(advanced) + " s, so the remaining " + brief(remaining) + " s would take ~" +
              brief(projected) + " steps, over " + std::to_string(static_cast<long>(kFactor)) +
              " x max_steps = " + std::to_string(max_steps_) + "; stopped at t = " + brief(t) +
              " s. The model is too stiff for an explicit integrator (friction or stiffness far above a "
              "link's inertia) or near-singular",
          t);
    steps_ = steps;
    t_ = t;
    next_ = steps + window_;
  }

 private:
  // The margin: only a run whose pace would later improve more than tenfold is stopped wrongly.
  static constexpr double kFactor = 10.0;
  const core::IntegratorStats& stats_;
  double t_end_;
  long max_steps_, window_, next_;
  long steps_ = 0;
  double t_ = 0.0;
};

// The right-hand side xdot = (qd, aba(q, qd, u(t, x))); `inputAt(t, x, u)` fills u. Allocation-free.
template <class InputAt>
struct ArmRhs {
  const Model& model;
  Data& data;
  Eigen::VectorXd& u;
  InputAt inputAt;
  int n;
  PaceGuard* guard = nullptr;  // DOPRI5 runs only
  void operator()(double t, const Eigen::VectorXd& x, Eigen::VectorXd& xdot) {
    if (guard) guard->check(t);
    inputAt(t, x, u);
    xdot.head(n) = x.tail(n);
    xdot.tail(n) = aba(model, data, x.head(n), x.tail(n), u);
  }
};

template <class InputAt>
SimulationLog run(const Model& model, const Eigen::VectorXd& x0, const Eigen::VectorXd& times,
                  std::span<const double> breakpoints, InputAt inputAt, const SimulateOptions& o) {
  const int n = model.nq();
  const Eigen::Index count = times.size();
  Data data(model);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd u_rec = Eigen::VectorXd::Zero(n);
  ArmRhs<InputAt> rhs{model, data, u, inputAt, n};

  SimulationLog log;
  log.t = times;
  log.q.resize(count, n);
  log.qd.resize(count, n);
  log.u.resize(count, n);
  Eigen::Index k = 0;
  auto record = [&](double t, const Eigen::VectorXd& x) {
    log.q.row(k) = x.head(n).transpose();
    log.qd.row(k) = x.tail(n).transpose();
    inputAt(t, x, u_rec);  // the input in force at t (right-continuous), from the true state
    log.u.row(k) = u_rec.transpose();
    ++k;
  };

  Eigen::VectorXd x = x0;
  const double t_end = times[count - 1];  // <= duration (= duration when it is a whole number of samples)
  const std::span<const double> outputs(times.data(), static_cast<std::size_t>(count));
  if (o.integrator == IntegratorKind::Dopri5) {
    Dopri5Options d;
    d.rtol = o.rtol;
    d.atol = o.atol;
    d.max_steps = o.max_steps;
    Dopri5 solver(2 * n, d);
    PaceGuard guard(solver.stats(), t_end, o.max_steps);
    rhs.guard = &guard;
    solver.integrate(rhs, 0.0, t_end, x, outputs, record, breakpoints);
    log.stats = solver.stats();
  } else {
    // Fixed steps of at most rk4_step between consecutive events (samples and breakpoints), so
    // every sample and every input change is landed on exactly.
    RungeKutta4 solver(2 * n);
    record(0.0, x);
    double t = 0.0;
    std::size_t ib = 0;
    Eigen::Index is = 1;
    while (is < count) {
      while (ib < breakpoints.size() && breakpoints[ib] <= t) ++ib;
      const bool to_sample = ib >= breakpoints.size() || times[is] <= breakpoints[ib];
      const double e = to_sample ? times[is] : breakpoints[ib];
      const int steps = std::max(1, static_cast<int>(std::ceil((e - t) / o.rk4_step * (1.0 - 1e-12))));
      solver.integrate(rhs, t, e, steps, x);
      t = e;
      if (to_sample) record(times[is++], x);
    }
    log.stats = solver.stats();
  }
  if (k != count) throw std::logic_error("simulate: recorded " + std::to_string(k) + " of " + std::to_string(count) + " samples");
  return log;
}

}  // namespace

SimulationLog simulate(const Model& model, const Eigen::VectorXd& x0, const Input& input, double duration,
                       double rate_hz, const SimulateOptions& options) {
  validate(model, x0, input, options);
  if (options.integrator == IntegratorKind::Dopri5) {
    Dopri5Options d;
    d.rtol = options.rtol;
    d.atol = options.atol;
    d.max_steps = options.max_steps;
    try {
      d.validate();  // names the offending field
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("simulate: ") + e.what());
    }
  }
  const Eigen::VectorXd times = sampleTimes(duration, rate_hz);
  const int n = model.nq();
  const double t_end = times[times.size() - 1];

  SimulationLog log;
  switch (input.kind()) {
    case Input::Kind::Zero:
      log = run(model, x0, times, {}, [](double, const Eigen::VectorXd&, Eigen::VectorXd& u) { u.setZero(); }, options);
      break;
    case Input::Kind::ZeroOrderHold: {
      // Breakpoints: the rows where the held value changes, strictly inside (0, t_end).
      const Eigen::VectorXd& tk = input.times();
      const Eigen::MatrixXd& uk = input.values();
      std::vector<double> breakpoints;
      for (Eigen::Index r = 1; r < tk.size(); ++r)
        if (tk[r] > 0.0 && tk[r] < t_end && uk.row(r) != uk.row(r - 1)) breakpoints.push_back(tk[r]);
      const auto at = [&input, &uk](double t, const Eigen::VectorXd&, Eigen::VectorXd& u) {
        u = uk.row(input.rowAt(t)).transpose();
      };
      log = run(model, x0, times, breakpoints, at, options);
      break;
    }
    case Input::Kind::Callback: {
      const Input::Callback& f = input.function();
      const auto at = [&f, n](double t, const Eigen::VectorXd& x, Eigen::VectorXd& u) {
        f(t, x, u);
        if (u.size() != n)
          throw std::invalid_argument("simulate: the input callback resized u to " + std::to_string(u.size()) +
                                      " entries; the model has " + std::to_string(n) + " joints");
      };
      log = run(model, x0, times, {}, at, options);
      break;
    }
  }

  if (options.sigma_q > 0.0 || options.sigma_qd > 0.0) {
    std::mt19937_64 gen(options.seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (Eigen::Index r = 0; r < log.q.rows(); ++r) {
      for (int i = 0; i < n; ++i) log.q(r, i) += options.sigma_q * normal(gen);
      for (int i = 0; i < n; ++i) log.qd(r, i) += options.sigma_qd * normal(gen);
    }
  }
  // Never a log with inf or NaN in it (the integrator stops on a non-finite state; this is the
  // last line of defence, e.g. for a callback input).
  for (Eigen::Index r = 0; r < log.t.size(); ++r)
    if (!log.q.row(r).allFinite() || !log.qd.row(r).allFinite() || !log.u.row(r).allFinite())
      throw core::IntegrationError("simulate: the log is not finite at t = " + formatNumber(log.t[r]) +
                                       " (sample " + std::to_string(r) + "); nothing is written",
                                   log.t[r]);
  return log;
}

}  // namespace armopt::dynamics
