// Closed-loop simulation of a controller on a plant: the run `armopt track` makes and the unit a
// Monte Carlo batch repeats (one call per plant; no shared mutable state, so plants can run on
// threads, each with its own Controller::clone()).
//
// The plant is any arm model (normally not the planning model: other densities, friction),
// integrated by the adaptive Dormand-Prince 5(4) of core/include/armopt/core/integrators.hpp
// (rtol 1e-10, as dynamics/include/armopt/dynamics/simulate.hpp) on the articulated-body forward
// dynamics, from tick to tick t_k = k h (h: the reference's period, which a sampled controller
// must share) over the trajectory [0, T] and then the hold (default 1 s). At tick k:
//   1. the true state x_k is measured, with optional seeded Gaussian noise (sigma_q, sigma_qd;
//      std::mt19937_64 from `seed`, n draws for q then n for qd per tick, as `armopt simulate`);
//   2. a sampled controller computes its command from the measurement; with a delay of K whole
//      periods, tick k applies the command computed at tick k - K, and the first K ticks apply the
//      reference's feed-forward u_ff,k;
//   3. the applied torque is clamped to the problem's torque bounds and held until tick k + 1.
// A continuous controller (the open loop) is instead evaluated at every right-hand side at the
// true state and clamped there: the plant is driven by the control interpolant itself, not a hold
// (with the interpolant's knots as integration breakpoints); noise and delay do not apply to it.
//
// The log (one row per tick, k = 0..M, M = N + hold / h): t, q.., qd.. (the true state), u.. (the
// applied torque, held from the row to the next; at the last row the command that would follow),
// q_ref.., qd_ref.., u_ff.. (the reference at the tick: x_f and u_hold past T), q_meas..,
// qd_meas.. (what the controller saw; for a controller that estimates the state from the angles,
// Controller::stateEstimate, qd_meas is its velocity estimate). The columns are fixed by
// docs/formats.md ("Closed-loop log").
//
// The result (docs/formats.md, "Closed-loop summary JSON"):
//   trajectory_end_error  |q(T) - q_ref(T)|_inf (rad), q(T) from the integrator's dense output;
//   final_error           |q(t_M) - q_f|_inf at the end of the hold (rad), final_error_qd |qd(t_M)|_inf;
//   max_tracking_error    max over the ticks t_k <= T of |q_k - q_ref,k|_inf (the hold excluded);
//   saturated_fraction    the ticks whose applied torque was clamped in some joint, over M;
//   effort                int u'u dt over [0, t_M] (integrated with the plant: hold included);
//   peak joint loads      |f_i|, |r_i| of the constraint formulation (arm_optimal_control's
//                         JointLoadConstraint::loadNorms, as replayedPeakLoads), sampled
//                         load_samples_per_period times per period, against the problem's limits;
//   success               final_error <= success_tolerance.
#pragma once

#include "armopt/control/controller.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace armopt::control {

// The plant's integrator: rtol 1e-10, atol 1e-12, as `armopt simulate` and the local error, so the
// integration error (~1e-10 rad over a run) is orders below any tolerance judged here and below
// sensor noise. The step budget is per period.
inline core::Dopri5Options closedLoopIntegratorDefaults() {
  core::Dopri5Options o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  o.max_steps = 100000;
  return o;
}

struct ClosedLoopOptions {
  // Seconds simulated after the trajectory's end (the 1 s): long enough for the hold to
  // settle the default design's slowest mode (~0.3 s) three times over.
  double hold = 1.0;
  // Sensor noise, standard deviations (rad, rad/s); 0 = exact measurements.
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
  // Seed of the noise generator (0, as `armopt simulate`).
  std::uint64_t seed = 0;
  // Whole periods between a measurement and the application of its command (0 = none).
  int delay = 0;
  // success = final_error <= this (rad): the 0.02.
  double success_tolerance = 0.02;
  // Initial state; none = the reference's x_ref(0) (the problem's initial state).
  std::optional<Eigen::VectorXd> initial_state;
  core::Dopri5Options integrator = closedLoopIntegratorDefaults();
  // Samples of the joint loads per period (evenly spaced from the tick): 4 at 100 Hz is every
  // 2.5 ms, finer than the torque changes (the hold) and the arm's motion resolve; 0 = no check.
  int load_samples_per_period = 4;
};

// One row per tick: the plant's true state and the torque applied (core::JointLog), and what the
// controller aimed at and measured.
struct ClosedLoopLog : core::JointLog {
  Eigen::MatrixXd q_ref, qd_ref, u_ff, q_meas, qd_meas;  // ticks x joints
};

struct ClosedLoopResult {
  std::string controller;  // Controller::name()
  ClosedLoopLog log;
  double duration = 0.0;  // T
  double hold = 0.0;
  double period = 0.0;
  int delay = 0;
  double sigma_q = 0.0, sigma_qd = 0.0;
  std::uint64_t seed = 0;
  double trajectory_end_error = 0.0;
  double final_error = 0.0;
  double final_error_qd = 0.0;
  double max_tracking_error = 0.0;
  double saturated_fraction = 0.0;
  double effort = 0.0;
  double success_tolerance = 0.02;
  bool success = false;
  // Peaks per joint (N, N m) and the problem's limits (+inf = none); within = every peak under
  // its limit.
  Eigen::VectorXd peak_joint_force, peak_joint_torque, joint_force_limit, joint_torque_limit;
  bool loads_within_limits = true;
  long evaluations = 0;   // plant right-hand sides
  double seconds = 0.0;   // wall time of the run
};

// Runs the closed loop. Refuses (std::invalid_argument, saying what to change) a plant, reference
// and controller of different sizes, a sampled controller whose period is not the reference's,
// negative hold, noise or delay. An integration that cannot finish throws core::IntegrationError
// (a plant driven unstable beyond recovery).
ClosedLoopResult simulateClosedLoop(const dynamics::Model& plant, const TrackingReference& reference,
                                    Controller& controller, const ClosedLoopOptions& options = {});

// Every column of the log: t, q1..qn, qd1..qdn, u1..un (JointLog's), then q1_ref.., qd1_ref..,
// u1_ff.., q1_meas.., qd1_meas.. (docs/formats.md, "Closed-loop log").
core::Table closedLoopTable(const ClosedLoopLog& log);
// The log as CSV (closedLoopTable; 17 significant digits), whole or not at all.
void writeClosedLoopLog(const std::string& path, const ClosedLoopLog& log);
// The summary: every scalar of the result, the peaks and limits, the run's settings.
nlohmann::json closedLoopSummaryJson(const ClosedLoopResult& result);
void writeClosedLoopSummary(const std::string& path, const ClosedLoopResult& result);

}  // namespace armopt::control
