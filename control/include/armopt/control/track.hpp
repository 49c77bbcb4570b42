// `armopt track` as one call: an optimized trajectory of a problem tracked by a controller on a
// plant, optionally repeated by Monte Carlo over plants, with the summary JSON and the text report
// the command prints (Python calls the same function).
//
// The reference is armReference(problem, trajectory) at the rate (control/include/armopt/control/
// reference.hpp); the controller one of
//   tvlqr      designTvlqr along it (tvlqr.hpp), then the hold's discrete LQR;
//   lqr        the hold's discrete LQR gain about the whole reference (makeLqrController);
//   open-loop  the control interpolant itself;
//   pd         u_ff + kp (q_ref - q) + kd (qd_ref - qd);
//   mpc        receding-horizon re-solves along it (mpc.hpp: mpc_rate, horizon, the budget), run
//              serially in a Monte Carlo batch (Ipopt with sequential MUMPS is not thread-safe);
// with sense = Angles the sampled controller is wrapped in a KalmanController (kalman.hpp) whose
// filter runs along the reference's period-map Jacobians (TVLQR's, designed for it when the
// controller is not TVLQR);
// Q, R (and Qf) are diagonals here, one entry broadcasting, as `armopt lqr`. The closed loop is
// simulateClosedLoop (closed_loop.hpp) on the nominal plant; with monte_carlo > 0 it is followed by
// runMonteCarlo (monte_carlo.hpp) on plants from the spreads or from the fit file, whose centre is
// the nominal plant (a fit's estimates on the plant's geometry).
// Returns the nominal run (its log is LOG.csv), the gains (tvlqr) and the batch. Errors:
// std::invalid_argument naming the option and what to change, before any simulation.
#pragma once

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/kalman.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/mpc.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/optimal_control/problem.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace armopt::control {

enum class TrackController { Tvlqr, Lqr, OpenLoop, Pd, Mpc };
// "tvlqr", "lqr", "open-loop", "pd", "mpc"; anything else is refused with the list of names.
TrackController parseTrackController(const std::string& name);
std::string trackControllerName(TrackController c);
// "wall-clock" or "iterations" (mpc.hpp's budgets).
MpcBudget parseMpcBudget(const std::string& name);

// What the controller measures: the whole state, or the angles only (velocities then estimated).
enum class Sensing { State, Angles };
// "x" or "q".
Sensing parseSensing(const std::string& name);

// "density=0.05,friction=0.2": a key not given is 0 (that parameter is not varied).
PlantSpread parsePlantSpread(const std::string& text);

struct TrackOptions {
  TrackController controller = TrackController::Tvlqr;
  // Controller rate (Hz): the 100 (ReferenceOptions explains it).
  double rate = ReferenceOptions{}.rate;
  // Seconds held after the trajectory: the 1 s (ClosedLoopOptions explains it).
  double hold = ClosedLoopOptions{}.hold;
  // Diagonals of Q (2n entries or 1), R (n or 1), Qf (2n or 1); empty = the TVLQR defaults
  // (defaultTrackingQ, defaultTrackingR: tvlqr.hpp gives the reasons) and, for Qf, the hold's S.
  Eigen::VectorXd q_diagonal, r_diagonal, qf_diagonal;
  // PD gains per joint (n or 1); empty = kDefaultKp, kDefaultKd below.
  Eigen::VectorXd kp, kd;
  // Sensor noise (rad, rad/s), delay (periods), seed: ClosedLoopOptions' meaning; 0 = none.
  double sigma_q = 0.0, sigma_qd = 0.0;
  int delay = 0;
  std::uint64_t seed = 0;
  // State measured by default, as the simulator's controllers expect. Angles: the controller runs
  // on a Kalman filter's estimate (kalman.hpp) from the angles alone; --noise-qd is then refused
  // (no velocity is measured), as is the open loop (it measures nothing).
  Sensing sense = Sensing::State;
  // The filter's assumed angle noise (rad) and torque noise (N m), --sense q only; unset =
  // KalmanOptions' 1e-3 rad and 2 N m (kalman.hpp explains them).
  std::optional<double> kalman_sigma_q, kalman_sigma_u;
  // Plants of the Monte Carlo batch (0 = none), drawn from `spread` or, when set, `from_fit`
  // (the path of an identify fit JSON); none of them = the spread's defaults (5 %, 20 %).
  int monte_carlo = 0;
  std::optional<PlantSpread> spread;
  std::string from_fit;
  // success = final_error <= this (rad): the 0.02.
  double success_tolerance = ClosedLoopOptions{}.success_tolerance;
  // Monte Carlo threads; 0 = all cores (the result does not depend on it).
  int threads = 0;
  // The caller will export the gains: refused up front for a controller that has none (not tvlqr).
  bool export_gains = false;
  // MPC (controller mpc only; refused with another): re-solve rate (Hz) and horizon (s), unset =
  // MpcOptions' 20 Hz and 1 s; the budget and the iteration cap per re-solve (MpcOptions explains
  // them; Iterations makes a run reproducible).
  std::optional<double> mpc_rate, horizon;
  std::optional<MpcBudget> mpc_budget;
  std::optional<int> mpc_iterations;

  // PD defaults (N m/rad, N m s/rad): on the shipped arm's shoulder (about 1 kg m^2 about its axis)
  // kp = 50 gives a natural frequency of ~7 rad/s and kd = 10 about critical damping; the
  // velocity noise of sigma_qd = 1e-2 rad/s then moves the torque by 0.1 N m. A baseline, not a
  // design for every arm: TVLQR is the design.
  static constexpr double kDefaultKp = 50.0;
  static constexpr double kDefaultKd = 10.0;
};

struct TrackResult {
  std::string controller;
  std::shared_ptr<const TrackingReference> reference;
  std::shared_ptr<const Tvlqr> gains;  // tvlqr only
  ClosedLoopResult nominal;            // the run on the nominal plant (LOG.csv)
  Sensing sense = Sensing::State;
  std::optional<KalmanOptions> kalman; // --sense q: the filter's options, as used
  double kalman_spectral_radius = 0.0; // --sense q: max |z| of the hold's estimator poles
  std::optional<MpcStats> mpc;         // mpc: the nominal run's re-solves
  MpcOptions mpc_options;              // mpc: as used
  std::optional<MonteCarloResult> monte_carlo;
  std::string plant_source;            // "spread" or the fit file's path, with Monte Carlo
  PlantSpread spread;                  // as used, with spreads
  Eigen::VectorXd nominal_parameters;  // density1.., friction.. of the nominal plant
  std::vector<std::string> parameter_names;
  double design_seconds = 0.0;         // the controller's design (reference included)
};

TrackResult track(const arm_optimal_control::ArmProblem& problem, const optimal_control::Trajectory& trajectory,
                  const dynamics::Model& plant, const TrackOptions& options = {});

// closedLoopSummaryJson of the nominal run (docs/formats.md, "Closed-loop summary JSON") plus
// "design_seconds", "plant": {name: value}, "sense" ("x" or "q"; with q "kalman"), with mpc "mpc" (mpcStatsJson), and with Monte Carlo "success_rate",
// "final_error_quantiles", "worst_plant" and "monte_carlo" (monteCarloJson's other fields, and
// "source", "spread").
nlohmann::json trackSummaryJson(const TrackResult& result);
// What `armopt track` prints: the errors, saturation, effort, loads, and the batch.
std::string trackReport(const TrackResult& result);
// Refuses (std::invalid_argument) a gains path that does not end in .csv or .json.
void requireGainsPath(const std::string& path);
// The TVLQR gains as CSV or JSON by the path's extension (tvlqr.hpp's writers), whole or not at all.
void writeTrackGains(const std::string& path, const TrackResult& result);

}  // namespace armopt::control
