// The closed-loop simulator: ticks, measurement, delay, saturation, DOPRI5 between ticks, metrics.
#include "armopt/control/closed_loop.hpp"

#include "armopt/arm_optimal_control/joint_load_constraint.hpp"
#include "armopt/core/io.hpp"
#include "armopt/core/json.hpp"
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::VectorXd orInfinity(const Eigen::VectorXd& v, int n) { return v.size() == n ? v : Eigen::VectorXd::Constant(n, kInf); }

void checkInputs(const dynamics::Model& plant, const TrackingReference& ref, const Controller& c,
                 const ClosedLoopOptions& o) {
  const std::string who = "simulateClosedLoop: ";
  const int n = plant.nq();
  if (ref.nx() != 2 * n || ref.nu() != n || c.nx() != 2 * n || c.nu() != n)
    throw std::invalid_argument(who + "the plant has " + std::to_string(n) +
                                " joints; the reference and the controller must be for the same arm");
  if (c.period() > 0.0 && std::abs(c.period() - ref.period()) > 1e-12 * ref.period())
    throw std::invalid_argument(who + "the controller samples every " + std::to_string(c.period()) +
                                " s, the reference's ticks are " + std::to_string(ref.period()) +
                                " s apart: build the reference at the controller's rate");
  if (!(o.hold >= 0.0) || !std::isfinite(o.hold)) throw std::invalid_argument(who + "hold must be >= 0 (s)");
  if (!(o.sigma_q >= 0.0) || !(o.sigma_qd >= 0.0) || !std::isfinite(o.sigma_q) || !std::isfinite(o.sigma_qd))
    throw std::invalid_argument(who + "the noise levels sigma_q, sigma_qd must be >= 0");
  if (o.delay < 0) throw std::invalid_argument(who + "delay must be >= 0 (whole periods)");
  if (o.load_samples_per_period < 0) throw std::invalid_argument(who + "load_samples_per_period must be >= 0");
  if (o.initial_state && (o.initial_state->size() != 2 * n || !o.initial_state->allFinite()))
    throw std::invalid_argument(who + "the initial state needs " + std::to_string(2 * n) + " finite entries");
  o.integrator.validate();
}

// One run's state: workspaces sized once, the loop in steps.
class Run {
 public:
  Run(const dynamics::Model& plant, const TrackingReference& ref, Controller& c, const ClosedLoopOptions& o)
      : plant_(plant),
        ref_(ref),
        c_(c),
        o_(o),
        n_(plant.nq()),
        nx_(2 * plant.nq()),
        h_(ref.period()),
        ticks_(ref.ticks() + static_cast<int>(std::llround(o.hold / ref.period()))),
        continuous_(c.period() == 0.0),
        data_(plant),
        dopri_(2 * plant.nq() + 1, o.integrator),
        probe_(plant, orInfinity(ref.jointForceLimit(), plant.nq()), orInfinity(ref.jointTorqueLimit(), plant.nq())),
        rng_(o.seed),
        x_(2 * plant.nq() + 1),
        y_(2 * plant.nq()),
        cmd_(plant.nq()),
        u_(plant.nq()),
        u_rhs_(plant.nq()),
        u_load_(plant.nq()),
        lo_(ref.uLower()),
        hi_(ref.uUpper()),
        force_(plant.nq()),
        torque_(plant.nq()),
        pending_(plant.nq(), o.delay + 1) {
    x_.head(nx_) = o.initial_state ? *o.initial_state : Eigen::VectorXd(ref.states().col(0));
    x_(nx_) = 0.0;
    r_.peak_joint_force = Eigen::VectorXd::Zero(n_);
    r_.peak_joint_torque = Eigen::VectorXd::Zero(n_);
    outputs_.reserve(static_cast<std::size_t>(o.load_samples_per_period) + 1);
    ClosedLoopLog& L = r_.log;
    L.t.resize(ticks_ + 1);
    for (Eigen::MatrixXd* m : {&L.q, &L.qd, &L.u, &L.q_ref, &L.qd_ref, &L.u_ff, &L.q_meas, &L.qd_meas})
      m->resize(ticks_ + 1, n_);
  }

  ClosedLoopResult run() {
    const auto start = std::chrono::steady_clock::now();
    c_.reset();
    const double T = ref_.duration();
    int saturated = 0;
    for (int k = 0; k <= ticks_; ++k) {
      const double t = static_cast<double>(k) * h_;
      measure();
      if (std::abs(t - T) <= 1e-9 * h_) endError(x_);
      if (command(k, t)) ++saturated;
      record(k, t);
      if (t <= T + 1e-9 * h_)
        r_.max_tracking_error = std::max(r_.max_tracking_error, (x_.head(n_) - referenceState(k).head(n_)).cwiseAbs().maxCoeff());
      if (k == ticks_) break;
      step(t, t + h_, T);
    }
    finish(saturated);
    r_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return std::move(r_);
  }

 private:
  Eigen::VectorXd referenceState(int k) const {
    return k <= ref_.ticks() ? Eigen::VectorXd(ref_.states().col(k)) : ref_.finalState();
  }
  const double* feedForward(int k) const {
    return k < ref_.ticks() ? ref_.feedForward().col(k).data() : ref_.holdTorque().data();
  }

  void measure() {
    y_ = x_.head(nx_);
    if (o_.sigma_q > 0.0 || o_.sigma_qd > 0.0) {
      for (int i = 0; i < n_; ++i) y_(i) += o_.sigma_q * normal_(rng_);
      for (int i = 0; i < n_; ++i) y_(n_ + i) += o_.sigma_qd * normal_(rng_);
    }
  }

  // The torque applied from tick k (in u_); true when the clamp changed it.
  bool command(int k, double t) {
    if (continuous_) {
      c_.control(t, x_.head(nx_), cmd_);
    } else {
      c_.control(t, y_, pending_.col(k % (o_.delay + 1)));
      if (k < o_.delay)
        cmd_ = Eigen::Map<const Eigen::VectorXd>(feedForward(k), n_);
      else
        cmd_ = pending_.col((k - o_.delay) % (o_.delay + 1));
    }
    u_ = cmd_.cwiseMax(lo_).cwiseMin(hi_);
    return (u_ - cmd_).cwiseAbs().maxCoeff() > 0.0;
  }

  void record(int k, double t) {
    ClosedLoopLog& L = r_.log;
    L.t(k) = t;
    L.q.row(k) = x_.head(n_).transpose();
    L.qd.row(k) = x_.segment(n_, n_).transpose();
    L.u.row(k) = u_.transpose();
    const Eigen::VectorXd xr = referenceState(k);
    L.q_ref.row(k) = xr.head(n_).transpose();
    L.qd_ref.row(k) = xr.tail(n_).transpose();
    L.u_ff.row(k) = Eigen::Map<const Eigen::VectorXd>(feedForward(k), n_).transpose();
    L.q_meas.row(k) = (continuous_ ? x_.head(n_) : y_.head(n_)).transpose();
    // An estimating controller (--sense q) measured the angles only: its velocity estimate.
    const Eigen::VectorXd* estimate = continuous_ ? nullptr : c_.stateEstimate();
    if (estimate)
      L.qd_meas.row(k) = estimate->tail(n_).transpose();
    else
      L.qd_meas.row(k) = (continuous_ ? x_.segment(n_, n_) : y_.tail(n_)).transpose();
  }

  void endError(const Eigen::VectorXd& x) {
    r_.trajectory_end_error = (x.head(n_) - ref_.finalState().head(n_)).cwiseAbs().maxCoeff();
  }

  void loads(double t, const Eigen::VectorXd& x) {
    if (continuous_) {
      c_.control(t, x.head(nx_), cmd_);
      u_load_ = cmd_.cwiseMax(lo_).cwiseMin(hi_);
    } else {
      u_load_ = u_;
    }
    probe_.loadNorms(x.head(nx_), u_load_, force_, torque_);
    r_.peak_joint_force = r_.peak_joint_force.cwiseMax(force_);
    r_.peak_joint_torque = r_.peak_joint_torque.cwiseMax(torque_);
  }

  // Integrates [t0, t1], sampling the loads and, when T falls inside, the state at T.
  void step(double t0, double t1, double T) {
    outputs_.clear();
    const int s = o_.load_samples_per_period;
    for (int j = 0; j < s; ++j) outputs_.push_back(t0 + (t1 - t0) * j / s);
    const bool end_inside = T > t0 + 1e-9 * h_ && T < t1 - 1e-9 * h_;
    auto observer = [&](double t, const Eigen::VectorXd& x) {
      if (end_inside && t == T) endError(x);
      else loads(t, x);
    };
    if (end_inside) outputs_.insert(std::upper_bound(outputs_.begin(), outputs_.end(), T), T);
    if (continuous_) {
      auto rhs = [this](double t, const Eigen::VectorXd& x, Eigen::VectorXd& xdot) {
        c_.control(t, x.head(nx_), cmd_);
        u_rhs_ = cmd_.cwiseMax(lo_).cwiseMin(hi_);
        plantRhs(x, u_rhs_, xdot);
      };
      // The kinks strictly inside the period (one within rounding of a tick would make a segment
      // of a few ulps).
      breaks_.clear();
      for (double b : c_.breakpoints())
        if (b > t0 + 1e-9 * h_ && b < t1 - 1e-9 * h_) breaks_.push_back(b);
      dopri_.integrate(rhs, t0, t1, x_, outputs_, observer, breaks_);
    } else {
      auto rhs = [this](double, const Eigen::VectorXd& x, Eigen::VectorXd& xdot) { plantRhs(x, u_, xdot); };
      dopri_.integrate(rhs, t0, t1, x_, outputs_, observer);
    }
  }

  void plantRhs(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& xdot) {
    xdot.head(n_) = x.segment(n_, n_);
    xdot.segment(n_, n_) = dynamics::aba(plant_, data_, x.head(n_), x.segment(n_, n_), u);
    xdot(nx_) = u.squaredNorm();
  }

  void finish(int saturated) {
    if (o_.load_samples_per_period > 0) loads(static_cast<double>(ticks_) * h_, x_);
    r_.controller = c_.name();
    r_.duration = ref_.duration();
    r_.hold = static_cast<double>(ticks_ - ref_.ticks()) * h_;
    r_.period = h_;
    r_.delay = continuous_ ? 0 : o_.delay;
    r_.sigma_q = continuous_ ? 0.0 : o_.sigma_q;
    r_.sigma_qd = continuous_ ? 0.0 : o_.sigma_qd;
    r_.seed = o_.seed;
    r_.final_error = (x_.head(n_) - ref_.finalState().head(n_)).cwiseAbs().maxCoeff();
    r_.final_error_qd = x_.segment(n_, n_).cwiseAbs().maxCoeff();
    r_.saturated_fraction = ticks_ > 0 ? static_cast<double>(saturated) / ticks_ : 0.0;
    r_.effort = x_(nx_);
    r_.success_tolerance = o_.success_tolerance;
    r_.success = r_.final_error <= o_.success_tolerance;
    r_.joint_force_limit = orInfinity(ref_.jointForceLimit(), n_);
    r_.joint_torque_limit = orInfinity(ref_.jointTorqueLimit(), n_);
    r_.loads_within_limits = (r_.peak_joint_force.array() <= r_.joint_force_limit.array()).all() &&
                             (r_.peak_joint_torque.array() <= r_.joint_torque_limit.array()).all();
    r_.evaluations = dopri_.stats().evaluations;
  }

  const dynamics::Model& plant_;
  const TrackingReference& ref_;
  Controller& c_;
  const ClosedLoopOptions& o_;
  int n_, nx_;
  double h_;
  int ticks_;
  bool continuous_;
  dynamics::Data data_;
  core::Dopri5 dopri_;
  arm_optimal_control::JointLoadConstraint probe_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::VectorXd x_, y_, cmd_, u_, u_rhs_, u_load_, lo_, hi_, force_, torque_;
  Eigen::MatrixXd pending_;  // commands awaiting application, one column per tick of delay (ring)
  std::vector<double> outputs_, breaks_;
  ClosedLoopResult r_;
};

}  // namespace

ClosedLoopResult simulateClosedLoop(const dynamics::Model& plant, const TrackingReference& reference,
                                    Controller& controller, const ClosedLoopOptions& options) {
  checkInputs(plant, reference, controller, options);
  return Run(plant, reference, controller, options).run();
}

core::Table closedLoopTable(const ClosedLoopLog& log) {
  core::Table table = log.toTable("closed loop");
  core::appendColumns(table, "q", log.q_ref, "_ref");
  core::appendColumns(table, "qd", log.qd_ref, "_ref");
  core::appendColumns(table, "u", log.u_ff, "_ff");
  core::appendColumns(table, "q", log.q_meas, "_meas");
  core::appendColumns(table, "qd", log.qd_meas, "_meas");
  return table;
}

void writeClosedLoopLog(const std::string& path, const ClosedLoopLog& log) {
  core::writeCsv(path, closedLoopTable(log));
}

nlohmann::json closedLoopSummaryJson(const ClosedLoopResult& r) {
  nlohmann::json j;
  j["format"] = "armopt track 1";
  j["controller"] = r.controller;
  j["trajectory_end_error"] = core::jsonNumber(r.trajectory_end_error);
  j["final_error"] = core::jsonNumber(r.final_error);
  j["final_error_qd"] = core::jsonNumber(r.final_error_qd);
  j["max_tracking_error"] = core::jsonNumber(r.max_tracking_error);
  j["saturated_fraction"] = r.saturated_fraction;
  j["effort"] = core::jsonNumber(r.effort);
  j["success"] = r.success;
  j["success_tolerance"] = r.success_tolerance;
  j["peak_joint_force"] = core::jsonArray(r.peak_joint_force);
  j["peak_joint_torque"] = core::jsonArray(r.peak_joint_torque);
  j["joint_force_limit"] = core::jsonArray(r.joint_force_limit);  // null = no limit
  j["joint_torque_limit"] = core::jsonArray(r.joint_torque_limit);
  j["loads_within_limits"] = r.loads_within_limits;
  j["duration"] = r.duration;
  j["hold"] = r.hold;
  j["rate"] = 1.0 / r.period;
  j["delay"] = r.delay;
  j["sigma_q"] = r.sigma_q;
  j["sigma_qd"] = r.sigma_qd;
  j["seed"] = r.seed;
  j["ticks"] = r.log.samples();
  j["evaluations"] = r.evaluations;
  j["seconds"] = r.seconds;
  return j;
}

void writeClosedLoopSummary(const std::string& path, const ClosedLoopResult& result) {
  core::writeFileAtomically(path, closedLoopSummaryJson(result).dump(2) + "\n");
}

}  // namespace armopt::control
