#pragma once
// The outcome of a solve, common to the Ipopt and NLopt back ends (see docs/formats.md, "Summary JSON").

#include <limits>
#include <string>

#include <Eigen/Core>

#include "armopt/optimal_control/problem.hpp"

namespace armopt::optimal_control {

struct Result {
  std::string solver;      // "ipopt" or "nlopt LD_SLSQP", "nlopt AUGLAG+LD_LBFGS"
  /// Ipopt: its ApplicationReturnStatus as text ("Solve_Succeeded", "Infeasible_Problem_Detected",
  /// ...); NLopt: nlopt_result_to_string ("FTOL_REACHED", "ROUNDOFF_LIMITED", ...).
  std::string status;
  /// Ipopt: its SolverReturn as text ("SUCCESS", "LOCAL_INFEASIBILITY", ...); NLopt: a note.
  std::string detail;
  /// Ipopt: Solve_Succeeded or Solved_To_Acceptable_Level (a solution, as Drake counts it, but
  /// `acceptable` says it stopped short of tol). NLopt: a converged return code other than
  /// ROUNDOFF_LIMITED and every constraint satisfied to the back end's feasibility tolerance.
  bool success = false;
  /// Ipopt's Solved_To_Acceptable_Level: the point met the acceptable_* levels, not tol.
  bool acceptable = false;
  /// Where z comes from: "solution" (the solver's final point, finalize_solution for Ipopt),
  /// "last iterate" (Ipopt stopped without a final point: the last iterate it accepted), or
  /// "none" (it stopped before any iterate of its own, e.g. an option error: z is the starting
  /// point and must not be passed off as a result).
  std::string iterate = "solution";
  double cost = 0.0;
  /// Ipopt: iterations; NLopt: objective evaluations (NLopt counts nothing else).
  int iterations = 0;
  /// Wall time of the whole solve (set-up included).
  double solve_seconds = 0.0;
  /// Of solve_seconds: wall time inside the function callbacks (cost, its gradient,
  /// constraints, Jacobian and, for Ipopt, Hessian values), i.e. the transcription and the
  /// dynamics; and the back end's own work while optimizing (Ipopt: the rest of its
  /// OptimizeTNLP call: linear solver, line search, bookkeeping; NLopt: its algorithm).
  /// solve_seconds - function_seconds - solver_seconds is set-up and result assembly.
  double function_seconds = 0.0;
  double solver_seconds = 0.0;
  double duration = 0.0;    // T
  Trajectory trajectory;    // all nodes, with times
  double max_defect = 0.0;  // largest |defect|, unscaled (state units)
  double max_violation = 0.0;  // largest violation of any constraint or bound, unscaled
  int variables = 0;
  int constraints = 0;
  /// How second derivatives were obtained: "exact", "exact cost; dynamics second derivatives by
  /// central differences of the jacobian" (or "path-constraint", or "dynamics and
  /// path-constraint": whichever hessianIsExact() denies), "limited-memory" (BFGS), or "none".
  std::string hessian;
  // The solution and its multipliers (for a warm start, see solveIpopt with Duals): z, lambda
  // (per constraint) and the bound multipliers z_lower, z_upper (Ipopt only; NLopt leaves them
  // empty), and Ipopt's final barrier parameter (NaN for NLopt).
  Eigen::VectorXd z, lambda, z_lower, z_upper;
  double barrier = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace armopt::optimal_control
