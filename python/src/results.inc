// The result objects' pickled states that need the problem writer (optimize's OptimizeResult,
// tracking_reference's TrackingReference, track_trajectory's TrackResult), and the lock every
// Ipopt solve takes (armopt.ipopt_lock).
//
// Compiled as part of planning.cpp (which includes it at its end), not as a unit of its own: a unit
// costs ~10 s of CPU more for the pybind11 and Eigen headers it would parse again (measured: 14 s
// alone, 4 s inside planning.cpp); the control bindings, the module's longest unit, are left as
// they were.
#pragma once

#include "common.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/core/json_reader.hpp"
#include "control.hpp"
#include "results.hpp"
#include "track_result.hpp"

namespace armopt::python {

namespace {

namespace aoc = armopt::arm_optimal_control;
namespace ac = armopt::control;
namespace oc = armopt::optimal_control;

template <class Enum>
Enum enumFromState(py::handle h) {
  return static_cast<Enum>(h.cast<int>());
}

py::tuple ocResultState(const oc::Result& r) {
  return py::make_tuple(
      py::make_tuple(r.solver, r.status, r.detail, r.success, r.acceptable, r.iterate, r.hessian),
      py::make_tuple(r.cost, r.iterations, r.solve_seconds, r.function_seconds, r.solver_seconds, r.duration,
                     r.max_defect, r.max_violation, r.variables, r.constraints),
      trajectoryState(r.trajectory), py::make_tuple(r.z, r.lambda, r.z_lower, r.z_upper, r.barrier));
}
oc::Result ocResultFromState(py::handle state) {
  const py::tuple t = pickleState(state, 4, "OptimizeResult (solve)");
  oc::Result r;
  const py::tuple a = pickleState(t[0], 7, "OptimizeResult (status)");
  r.solver = a[0].cast<std::string>();
  r.status = a[1].cast<std::string>();
  r.detail = a[2].cast<std::string>();
  r.success = a[3].cast<bool>();
  r.acceptable = a[4].cast<bool>();
  r.iterate = a[5].cast<std::string>();
  r.hessian = a[6].cast<std::string>();
  const py::tuple b = pickleState(t[1], 10, "OptimizeResult (figures)");
  r.cost = b[0].cast<double>();
  r.iterations = b[1].cast<int>();
  r.solve_seconds = b[2].cast<double>();
  r.function_seconds = b[3].cast<double>();
  r.solver_seconds = b[4].cast<double>();
  r.duration = b[5].cast<double>();
  r.max_defect = b[6].cast<double>();
  r.max_violation = b[7].cast<double>();
  r.variables = b[8].cast<int>();
  r.constraints = b[9].cast<int>();
  r.trajectory = trajectoryFromState(t[2]);
  const py::tuple c = pickleState(t[3], 5, "OptimizeResult (point)");
  r.z = c[0].cast<Eigen::VectorXd>();
  r.lambda = c[1].cast<Eigen::VectorXd>();
  r.z_lower = c[2].cast<Eigen::VectorXd>();
  r.z_upper = c[3].cast<Eigen::VectorXd>();
  r.barrier = c[4].cast<double>();
  return r;
}

py::list historyState(const std::vector<aoc::SolveRecord>& history) {
  py::list out;
  for (const aoc::SolveRecord& s : history)
    out.append(py::make_tuple(s.phase, s.intervals, s.status, s.success, s.cost, s.iterations, s.seconds,
                              s.function_seconds, s.local_error, s.duals));
  return out;
}
std::vector<aoc::SolveRecord> historyFromState(py::handle state) {
  std::vector<aoc::SolveRecord> out;
  for (py::handle h : state.cast<py::list>()) {
    const py::tuple s = pickleState(h, 10, "OptimizeResult (history)");
    out.push_back({s[0].cast<std::string>(), s[1].cast<int>(), s[2].cast<std::string>(), s[3].cast<bool>(),
                   s[4].cast<double>(), s[5].cast<int>(), s[6].cast<double>(), s[7].cast<double>(),
                   s[8].cast<double>(), s[9].cast<bool>()});
  }
  return out;
}

py::tuple reportState(const aoc::OptimizeReport& r) {
  return py::make_tuple(
      ocResultState(r.result),
      py::make_tuple(static_cast<int>(r.method), r.mesh, r.intervals, r.refinements, r.refinement_stop,
                     r.refinement_stagnated, historyState(r.history)),
      py::make_tuple(r.local_error, r.local_error_relative, r.interval_errors, r.replay_control_overshoot,
                     r.effort_along_interpolant, r.max_scaled_defect, r.resimulation_error, r.tolerance,
                     r.tolerance_given, r.tolerance_met),
      py::make_tuple(r.iterations, r.solve_seconds, r.function_seconds, r.solver_seconds),
      py::make_tuple(r.dual_warm_start, r.warm_start_note, r.starts, r.start_processes, r.start, r.start_description,
                     r.hessian),
      py::make_tuple(r.peak_joint_force, r.peak_joint_torque, r.replayed_peak_joint_force,
                     r.replayed_peak_joint_torque, r.peak_u));
}
aoc::OptimizeReport reportFromState(py::handle state) {
  const py::tuple t = pickleState(state, 6, "OptimizeResult (report)");
  aoc::OptimizeReport r;
  r.result = ocResultFromState(t[0]);
  const py::tuple mesh = pickleState(t[1], 7, "OptimizeResult (mesh)");
  r.method = enumFromState<oc::Transcription::Method>(mesh[0]);
  r.mesh = mesh[1].cast<std::vector<double>>();
  r.intervals = mesh[2].cast<int>();
  r.refinements = mesh[3].cast<int>();
  r.refinement_stop = mesh[4].cast<std::string>();
  r.refinement_stagnated = mesh[5].cast<bool>();
  r.history = historyFromState(mesh[6]);
  const py::tuple e = pickleState(t[2], 10, "OptimizeResult (errors)");
  r.local_error = e[0].cast<double>();
  r.local_error_relative = e[1].cast<double>();
  r.interval_errors = e[2].cast<Eigen::VectorXd>();
  r.replay_control_overshoot = e[3].cast<double>();
  r.effort_along_interpolant = e[4].cast<double>();
  r.max_scaled_defect = e[5].cast<double>();
  r.resimulation_error = e[6].cast<double>();
  r.tolerance = e[7].cast<double>();
  r.tolerance_given = e[8].cast<bool>();
  r.tolerance_met = e[9].cast<bool>();
  const py::tuple w = pickleState(t[3], 4, "OptimizeResult (work)");
  r.iterations = w[0].cast<int>();
  r.solve_seconds = w[1].cast<double>();
  r.function_seconds = w[2].cast<double>();
  r.solver_seconds = w[3].cast<double>();
  const py::tuple s = pickleState(t[4], 7, "OptimizeResult (starts)");
  r.dual_warm_start = s[0].cast<bool>();
  r.warm_start_note = s[1].cast<std::string>();
  r.starts = s[2].cast<int>();
  r.start_processes = s[3].cast<int>();
  r.start = s[4].cast<int>();
  r.start_description = s[5].cast<std::string>();
  r.hessian = s[6].cast<std::string>();
  const py::tuple p = pickleState(t[5], 5, "OptimizeResult (peaks)");
  r.peak_joint_force = p[0].cast<Eigen::VectorXd>();
  r.peak_joint_torque = p[1].cast<Eigen::VectorXd>();
  r.replayed_peak_joint_force = p[2].cast<Eigen::VectorXd>();
  r.replayed_peak_joint_torque = p[3].cast<Eigen::VectorXd>();
  r.peak_u = p[4].cast<Eigen::VectorXd>();
  return r;
}

py::tuple kalmanState(const ac::KalmanOptions& k) {
  const ac::DareOptions& d = k.dare;
  return py::make_tuple(k.sigma_q, k.sigma_u, k.sigma_process_q, k.sigma_process_qd, k.initial_sigma_q,
                        k.initial_sigma_qd, dopri5State(k.prediction),
                        py::make_tuple(d.rank_tolerance, d.symmetry_tolerance, d.convergence_tolerance, d.max_iterations,
                                       d.initial_gain ? py::cast(*d.initial_gain) : py::object(py::none()),
                                       d.max_initial_steps, static_cast<int>(d.method)));
}
ac::KalmanOptions kalmanFromState(py::handle state) {
  const py::tuple t = pickleState(state, 8, "TrackResult (kalman)");
  ac::KalmanOptions k;
  k.sigma_q = t[0].cast<double>();
  k.sigma_u = t[1].cast<double>();
  k.sigma_process_q = t[2].cast<double>();
  k.sigma_process_qd = t[3].cast<double>();
  k.initial_sigma_q = t[4].cast<double>();
  k.initial_sigma_qd = t[5].cast<double>();
  k.prediction = dopri5FromState(t[6]);
  const py::tuple d = pickleState(t[7], 7, "TrackResult (kalman DARE)");
  k.dare.rank_tolerance = d[0].cast<double>();
  k.dare.symmetry_tolerance = d[1].cast<double>();
  k.dare.convergence_tolerance = d[2].cast<double>();
  k.dare.max_iterations = d[3].cast<int>();
  if (!d[4].is_none()) k.dare.initial_gain = d[4].cast<Eigen::MatrixXd>();
  k.dare.max_initial_steps = d[5].cast<int>();
  k.dare.method = enumFromState<ac::DareMethod>(d[6]);
  return k;
}

py::tuple mpcStatsState(const ac::MpcStats& s) {
  return py::make_tuple(
      py::make_tuple(s.period, s.horizon, s.intervals, s.ticks, s.accepted, s.overruns, s.failures),
      py::make_tuple(s.seconds_median, s.seconds_p95, s.seconds_max, s.seconds_mean, s.cpu_seconds_median,
                     s.cpu_seconds_p95, s.cpu_seconds_max),
      py::make_tuple(s.iterations_median, s.iterations_p95, s.iterations_mean, s.iterations_max, s.iterations_total),
      py::make_tuple(s.prepare_seconds, s.prepare_iterations, s.real_time));
}
ac::MpcStats mpcStatsFromState(py::handle state) {
  const py::tuple t = pickleState(state, 4, "TrackResult (mpc)");
  ac::MpcStats s;
  const py::tuple a = pickleState(t[0], 7, "TrackResult (mpc ticks)");
  s.period = a[0].cast<double>();
  s.horizon = a[1].cast<double>();
  s.intervals = a[2].cast<int>();
  s.ticks = a[3].cast<int>();
  s.accepted = a[4].cast<int>();
  s.overruns = a[5].cast<int>();
  s.failures = a[6].cast<int>();
  const py::tuple b = pickleState(t[1], 7, "TrackResult (mpc seconds)");
  s.seconds_median = b[0].cast<double>();
  s.seconds_p95 = b[1].cast<double>();
  s.seconds_max = b[2].cast<double>();
  s.seconds_mean = b[3].cast<double>();
  s.cpu_seconds_median = b[4].cast<double>();
  s.cpu_seconds_p95 = b[5].cast<double>();
  s.cpu_seconds_max = b[6].cast<double>();
  const py::tuple c = pickleState(t[2], 5, "TrackResult (mpc iterations)");
  s.iterations_median = c[0].cast<double>();
  s.iterations_p95 = c[1].cast<double>();
  s.iterations_mean = c[2].cast<double>();
  s.iterations_max = c[3].cast<int>();
  s.iterations_total = c[4].cast<long>();
  const py::tuple d = pickleState(t[3], 3, "TrackResult (mpc prepare)");
  s.prepare_seconds = d[0].cast<double>();
  s.prepare_iterations = d[1].cast<int>();
  s.real_time = d[2].cast<bool>();
  return s;
}

py::tuple mpcOptionsState(const ac::MpcOptions& o) {
  return py::make_tuple(o.rate, o.horizon, o.intervals_per_period, o.Q, o.R, static_cast<int>(o.budget),
                        o.max_iterations, static_cast<int>(o.warm_start), o.tol, static_cast<int>(o.hessian),
                        py::make_tuple(o.feedback, o.keep_solver), o.ipopt_options);
}
ac::MpcOptions mpcOptionsFromState(py::handle state) {
  const py::tuple t = pickleState(state, 12, "TrackResult (mpc options)");
  ac::MpcOptions o;
  o.rate = t[0].cast<double>();
  o.horizon = t[1].cast<double>();
  o.intervals_per_period = t[2].cast<int>();
  o.Q = t[3].cast<Eigen::MatrixXd>();
  o.R = t[4].cast<Eigen::MatrixXd>();
  o.budget = enumFromState<ac::MpcBudget>(t[5]);
  o.max_iterations = t[6].cast<int>();
  o.warm_start = enumFromState<ac::MpcWarmStart>(t[7]);
  o.tol = t[8].cast<double>();
  o.hessian = enumFromState<oc::HessianMode>(t[9]);
  const py::tuple flags = pickleState(t[10], 2, "TrackResult (mpc flags)");
  o.feedback = flags[0].cast<bool>();
  o.keep_solver = flags[1].cast<bool>();
  o.ipopt_options = t[11].cast<std::vector<std::pair<std::string, std::string>>>();
  return o;
}

}  // namespace

void SolverLock::acquired() {
  owner_.store(std::this_thread::get_id());
  depth_.fetch_add(1);
}

void SolverLock::lock() {
  if (heldByThisThread()) {  // re-entry never waits
    mutex_.lock();
    acquired();
    return;
  }
  waiting_.fetch_add(1);
  mutex_.lock();
  waiting_.fetch_sub(1);
  acquired();
}

bool SolverLock::try_lock() {
  if (!mutex_.try_lock()) return false;
  acquired();
  return true;
}

void SolverLock::unlock() {
  if (depth_.fetch_sub(1) == 1) owner_.store(std::thread::id{});
  mutex_.unlock();
}

SolverLock& optimizeLock() {
  static SolverLock lock;
  return lock;
}

py::tuple trajectoryState(const oc::Trajectory& t) { return py::make_tuple(t.t, t.x, t.u, t.node); }
oc::Trajectory trajectoryFromState(py::handle state) {
  const py::tuple s = pickleState(state, 4, "Trajectory");
  oc::Trajectory t;
  t.t = s[0].cast<Eigen::VectorXd>();
  t.x = s[1].cast<Eigen::MatrixXd>();
  t.u = s[2].cast<Eigen::MatrixXd>();
  t.node = s[3].cast<std::vector<int>>();
  return t;
}

py::tuple problemState(const aoc::ArmProblem& p) {
  aoc::ProblemJsonOptions o;
  o.inline_model = true;  // no file is read back: the model may have changed or be elsewhere
  return py::make_tuple(aoc::problemToJson(p, o).dump(), p.source, p.model_source);
}
aoc::ArmProblem problemFromState(py::handle state) {
  const py::tuple t = pickleState(state, 3, "ArmProblem");
  const std::string source = t[1].cast<std::string>();
  // Written with its paths as stored: read against no directory, they come back unchanged.
  aoc::ArmProblem p = aoc::problemFromJson(core::parseJsonText(t[0].cast<std::string>(), source), source, "");
  p.model_source = t[2].cast<std::string>();
  return p;
}

py::tuple optimizeResultState(const OptimizeResult& r) { return py::make_tuple(problemState(*r.problem), reportState(r.report)); }
std::shared_ptr<OptimizeResult> optimizeResultFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 2, "OptimizeResult");
  auto r = std::make_shared<OptimizeResult>();
  r->problem = std::make_shared<const aoc::ArmProblem>(problemFromState(t[0]));
  r->report = reportFromState(t[1]);
  return r;
}

py::tuple dopri5State(const core::Dopri5Options& o) {
  return py::make_tuple(o.rtol, o.atol, o.safety, o.min_factor, o.max_factor, o.beta, o.initial_step, o.max_step,
                        o.max_steps);
}
core::Dopri5Options dopri5FromState(py::handle state) {
  const py::tuple t = pickleState(state, 9, "Dopri5Options");
  core::Dopri5Options o;
  o.rtol = t[0].cast<double>();
  o.atol = t[1].cast<double>();
  o.safety = t[2].cast<double>();
  o.min_factor = t[3].cast<double>();
  o.max_factor = t[4].cast<double>();
  o.beta = t[5].cast<double>();
  o.initial_step = t[6].cast<double>();
  o.max_step = t[7].cast<double>();
  o.max_steps = t[8].cast<long>();
  return o;
}

py::tuple referenceState(const ReferenceHandle& h) {
  return py::make_tuple(problemState(*h.problem), trajectoryState(h.trajectory), h.rate);
}
std::shared_ptr<ReferenceHandle> referenceFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 3, "TrackingReference");
  auto h = std::make_shared<ReferenceHandle>();
  h->problem = std::make_shared<const aoc::ArmProblem>(problemFromState(t[0]));
  h->trajectory = trajectoryFromState(t[1]);
  h->rate = t[2].cast<double>();
  ac::ReferenceOptions ro;
  ro.rate = h->rate;
  h->reference = std::make_shared<const ac::TrackingReference>(ac::armReference(*h->problem, h->trajectory, ro));
  return h;
}

py::tuple trackState(const TrackHandle& h) {
  const ac::TrackResult& r = h.result;
  auto orNone = [](bool has, auto make) { return has ? py::object(make()) : py::object(py::none()); };
  return py::make_tuple(
      problemState(*h.problem), trajectoryState(h.trajectory), h.rate,
      py::make_tuple(r.controller, static_cast<int>(r.sense), r.plant_source, r.spread.density, r.spread.friction,
                     r.nominal_parameters, r.parameter_names, r.design_seconds),
      orNone(r.gains != nullptr, [&] { return py::cast(std::const_pointer_cast<ac::Tvlqr>(r.gains)); }),
      py::cast(r.nominal),
      py::make_tuple(orNone(r.kalman.has_value(), [&] { return kalmanState(*r.kalman); }), r.kalman_spectral_radius),
      py::make_tuple(orNone(r.mpc.has_value(), [&] { return mpcStatsState(*r.mpc); }), mpcOptionsState(r.mpc_options)),
      orNone(r.monte_carlo.has_value(), [&] { return py::cast(*r.monte_carlo); }));
}
std::shared_ptr<TrackHandle> trackFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 9, "TrackResult");
  auto h = std::make_shared<TrackHandle>();
  h->problem = std::make_shared<const aoc::ArmProblem>(problemFromState(t[0]));
  h->trajectory = trajectoryFromState(t[1]);
  h->rate = t[2].cast<double>();
  ac::TrackResult& r = h->result;
  // The reference as track() made it: the same problem, trajectory and rate.
  ac::ReferenceOptions ro;
  ro.rate = h->rate;
  r.reference = std::make_shared<const ac::TrackingReference>(ac::armReference(*h->problem, h->trajectory, ro));
  const py::tuple a = pickleState(t[3], 8, "TrackResult (run)");
  r.controller = a[0].cast<std::string>();
  r.sense = enumFromState<ac::Sensing>(a[1]);
  r.plant_source = a[2].cast<std::string>();
  r.spread = {a[3].cast<double>(), a[4].cast<double>()};
  r.nominal_parameters = a[5].cast<Eigen::VectorXd>();
  r.parameter_names = a[6].cast<std::vector<std::string>>();
  r.design_seconds = a[7].cast<double>();
  if (!t[4].is_none()) r.gains = t[4].cast<std::shared_ptr<ac::Tvlqr>>();
  r.nominal = t[5].cast<ac::ClosedLoopResult>();
  const py::tuple k = pickleState(t[6], 2, "TrackResult (sensing)");
  if (!k[0].is_none()) r.kalman = kalmanFromState(k[0]);
  r.kalman_spectral_radius = k[1].cast<double>();
  const py::tuple m = pickleState(t[7], 2, "TrackResult (mpc run)");
  if (!m[0].is_none()) r.mpc = mpcStatsFromState(m[0]);
  r.mpc_options = mpcOptionsFromState(m[1]);
  if (!t[8].is_none()) r.monte_carlo = t[8].cast<ac::MonteCarloResult>();
  return h;
}

void bindResults(py::module_& m) {
  py::class_<SolverLock>(m, "SolverLock",
                         "The lock every Ipopt solve of armopt takes (armopt.ipopt_lock; not made from Python).")
      .def(
          "acquire",
          [](SolverLock& l, bool blocking) {
            if (!blocking) return l.try_lock();
            py::gil_scoped_release release;  // the holder may need the GIL to finish
            l.lock();
            return true;
          },
          py::arg("blocking") = true,
          "Waits for the lock (the GIL released meanwhile) and takes it; blocking=False takes it only if free. "
          "Re-entrant: the thread holding it may take it again (and call optimize). Returns whether it was taken.")
      .def(
          "release",
          [](SolverLock& l) {
            if (!l.heldByThisThread()) throw std::runtime_error("armopt.ipopt_lock.release: this thread does not hold the lock");
            l.unlock();
          },
          "Gives the lock back (once per acquire); RuntimeError if this thread does not hold it.")
      .def("locked", &SolverLock::locked, "Whether a thread (an optimize call, an MPC run, a holder in Python) holds it.")
      .def_property_readonly("waiting", &SolverLock::waiting,
                             "Threads blocked waiting for it (optimize calls, MPC runs, acquire calls).")
      .def("__enter__", [](SolverLock& l) -> SolverLock& {
        py::gil_scoped_release release;
        l.lock();
        return l;
      }, py::return_value_policy::reference)
      .def("__exit__", [](SolverLock& l, py::args) { l.unlock(); });
  m.attr("ipopt_lock") = py::cast(&optimizeLock(), py::return_value_policy::reference);
}

}  // namespace armopt::python
