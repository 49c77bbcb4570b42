// The arm's trajectory optimization driver: a problem file in, a solved, measured and checked
// trajectory out (what `armopt optimize` prints and writes). optimize() builds the transcription,
// solves it (Ipopt or NLopt), optionally from several starts and with adaptive mesh refinement,
// and measures the result: local and resimulation errors, peak joint loads at the nodes and along
// the replayed trajectory.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/result.hpp"

namespace armopt::arm_optimal_control {

namespace oc = optimal_control;

/// Local-error tolerance used for the warning when the problem gives no transcription.tolerance
/// (rad, rad/s).
inline constexpr double kDefaultLocalErrorTolerance = 1e-3;

struct OptimizeOptions {
  /// Initial guesses tried on the first mesh (start 0: the problem's own guess; then swing-back
  /// and perturbed ones); the best successful one is kept (and refined).
  int starts = 1;
  /// Starts solved at once, each in a process of its own (Ipopt with sequential MUMPS is not
  /// thread-safe); 0 = every core. The results are those of solving the starts one by one.
  int threads = 0;
  /// Seed of the perturbed starts.
  unsigned seed = 0;
  /// Refinement passes allowed after the first solve when the problem has a tolerance.
  int max_refinements = 8;
  /// Mesh-size cap for refinement.
  int max_intervals = 4000;
  /// A refinement pass starts primal-dual from the coarser mesh's multipliers carried onto the
  /// new mesh (oc::interpolateDuals) when it has them (Ipopt, a solved pass); false: primal only.
  /// On by default: where it is used a pass takes half the iterations or fewer, to the same
  /// optimum (README, "Mesh refinement"); a pass that fails from it is retried primal only.
  bool refinement_duals = true;
  /// ... but only when the interpolated point is near the new mesh's optimum: its largest scaled
  /// defect (Ipopt's starting infeasibility, state units per second) at most this. Farther, the
  /// carried barrier (~1e-9, a converged solve's) keeps the iterate on a path it must leave:
  /// SU-1's first pass from 25 intervals starts at 0.48 and took 373 iterations primal-dual
  /// against 149 primal only, while MT-1's from 12 starts at 0.13 and took 10 against 15, and
  /// the later passes of both (2e-2 and below) half or less.
  double refinement_duals_max_defect = 0.2;
  /// A guess that replaces the problem's (e.g. from a file given on the command line), and its
  /// saved multipliers if any (used when they fit the first mesh, see optimize()).
  const oc::Trajectory* guess = nullptr;
  const SavedDuals* guess_duals = nullptr;
  /// Ipopt's print level (0 silent) and extra Ipopt options as KEY, VALUE text, typed by Ipopt's
  /// own registry (override the defaults chosen by ipoptOptionsFor; refused for an NLopt problem).
  int print_level = 0;
  std::vector<std::pair<std::string, std::string>> ipopt_options;
  /// Progress lines (one per solve), or null.
  std::function<void(const std::string&)> progress;
};

/// One solve (a start or a refinement pass).
struct SolveRecord {
  std::string phase;  // "start 0 (linear)", "refinement 1", ...
  int intervals = 0;
  std::string status;
  bool success = false;
  double cost = 0.0;
  int iterations = 0;
  double seconds = 0.0;
  double function_seconds = 0.0;  // of seconds: in the NLP's callbacks (oc::Result)
  double local_error = 0.0;  // NaN when not computed (failed solve)
  /// Started primal-dual: from saved multipliers (a file) or, in a refinement pass, from the
  /// coarser mesh's carried over.
  bool duals = false;
};

struct OptimizeReport {
  oc::Result result;  // the final solve (its iterations and solve_seconds are that solve's only)
  oc::Transcription::Method method = oc::Transcription::Method::HermiteSimpson;
  std::vector<double> mesh;  // final interval fractions of T
  int intervals = 0;
  double local_error = 0.0;           // absolute max-norm, knots and midpoints (oc::localError)
  double local_error_relative = 0.0;  // Betts' relative form of the same
  Eigen::VectorXd interval_errors;
  /// The largest amount by which the control interpolant leaves the control bounds before it is
  /// clamped for the replays (N m for an arm); 0 when it never does.
  double replay_control_overshoot = 0.0;
  /// The effort integral of u'u along the clamped control interpolant (oc::clampedEffort), beside
  /// the cost, which is the nodal quadrature of the weighted cost terms.
  double effort_along_interpolant = 0.0;
  /// The largest defect row as Ipopt sees it (divided by its interval's length: what `tol`
  /// bounds), beside result.max_defect (unscaled, state units).
  double max_scaled_defect = 0.0;
  /// Why the refinement loop ended: "tolerance met", "no tolerance given", "pass cap (..)",
  /// "interval cap: ..", "refinement k failed ..", "stagnation: .. in [t0, t1] s, .." (the
  /// intervals named), or "the first solve failed".
  std::string refinement_stop;
  bool refinement_stagnated = false;
  double resimulation_error = 0.0;
  double tolerance = kDefaultLocalErrorTolerance;  // the problem's, or the default
  bool tolerance_given = false;
  bool tolerance_met = false;
  int iterations = 0;          // summed over starts and refinements
  double solve_seconds = 0.0;  // wall time: set-up, starts, refinements, error measurement
  /// Of solve_seconds, summed over every solve: in the NLP's callbacks (transcription and
  /// dynamics: cost, constraints, Jacobian, Hessian), and the solver's own work (Ipopt: linear
  /// solver, line search, ...). The rest is set-up, local error and measurements.
  double function_seconds = 0.0;
  double solver_seconds = 0.0;
  /// Warm start from a file: whether its saved multipliers were used, and if not why not
  /// (empty when there was no file).
  bool dual_warm_start = false;
  std::string warm_start_note;
  int starts = 1;              // starts tried on the first mesh
  int start_processes = 1;     // of them solved at once
  int start = 0;               // the winning start
  std::string start_description;
  int refinements = 0;
  std::vector<SolveRecord> history;
  /// How second derivatives were obtained ("exact cost and dynamics", ...; approximations say so).
  std::string hessian;
  /// Largest |f_i|, |r_i| per joint over the nodes of the solution (N, N m).
  Eigen::VectorXd peak_joint_force, peak_joint_torque;
  /// The same peaks along the replayed trajectory (replayedPeakLoads): what a load limit is checked
  /// against afterwards, since the NLP imposes it at the nodes only.
  Eigen::VectorXd replayed_peak_joint_force, replayed_peak_joint_torque;
  /// Peak |u_i| over the nodes.
  Eigen::VectorXd peak_u;
};

/// How close a starting point is believed to be to the optimum (primal only; a primal-dual start
/// takes oc::WarmStartOptions).
enum class WarmStart {
  cold,          // a guess (linear, swing-back, perturbed): Ipopt's defaults
  interpolated,  // an optimum of another mesh interpolated onto this one (refinement, a file)
  on_mesh,       // a point of this very NLP (a file on the same mesh): likely its optimum
};

/// The Ipopt options used for a problem: its tol, max_iter and hessian, plus the defaults of this
/// driver for the kind of start (documented in the .cpp next to their reasons).
oc::IpoptOptions ipoptOptionsFor(const ArmProblem& problem, WarmStart warm, const OptimizeOptions& options);

/// Solves the problem:
/// 1. every start on the problem's mesh (uniform, transcription.intervals); the best is the
///    successful one of lowest cost (a failed one only when none succeeds). A guess from a file
///    or OptimizeOptions::guess is treated as an earlier optimum: warm-start settings (retried
///    with the cold ones if that fails). Its saved multipliers (the file's dualsPathFor sidecar,
///    or OptimizeOptions::guess_duals) make it a primal-dual warm start when they fit: same
///    method and mesh (with transcription.tolerance the first mesh is then the saved one: the
///    mesh is the refinement's output, not an input), same layout, a successful solve, and a
///    primal point equal to the trajectory's; otherwise primal only, and warm_start_note says why;
/// 2. with transcription.tolerance: while the local error is over it (and at most
///    max_refinements times), split every interval whose local error exceeds the tolerance into
///    the least m >= 2 parts that lands it at half the tolerance (local error ~ h^(order+1);
///    oc::refineMesh), stopping on stagnation (the error of split intervals failed to halve:
///    refinement_stop names them), interpolate the
///    solution onto the new mesh (states by the cubic Hermite interpolant, controls by the
///    scheme's own interpolant), carry the multipliers over (oc::interpolateDuals; Ipopt only,
///    unless refinement_duals is false) and solve warm, primal-dual; a pass that fails so is
///    retried primal only. A failed pass keeps the last solved mesh (the local error is then
///    over the tolerance);
/// 3. local and resimulation errors and peak loads of the final solution.
/// Never throws for a failed solve (the report says); throws std::invalid_argument for a bad
/// problem or guess.
OptimizeReport optimize(const ArmProblem& problem, const OptimizeOptions& options = {});

/// The summary JSON of docs/formats.md (status, success, cost, duration, intervals, iterations,
/// solve_seconds, max_defect, local_error, resimulation_error, variables, constraints) plus
/// details: problem, method, solver, solver_detail, hessian, max_violation, local_error_tolerance
/// (and its source), tolerance_met, refinements, mesh (when refined), start {index, description},
/// starts, history (one entry per solve), peak_u, peak_joint_force, peak_joint_torque.
nlohmann::json summaryJson(const ArmProblem& problem, const OptimizeReport& report);

/// The text `armopt optimize` prints: status, cost, duration, intervals, iterations, local and
/// resimulation errors, defect, time, the joint-load check of every limited load, the warm start
/// and the winning start. One line each, newline-terminated.
std::string optimizeReportText(const ArmProblem& problem, const OptimizeReport& report);

/// What a user must be told about a solve that succeeded (one sentence each, no trailing newline):
/// a Solved_To_Acceptable_Level stop, a joint load over its limit between the nodes (replayed), a
/// local error over the tolerance. Empty when there is nothing to say.
std::vector<std::string> optimizeWarnings(const ArmProblem& problem, const OptimizeReport& report);

}  // namespace armopt::arm_optimal_control
