#pragma once
// NLopt back end for the same transcription, as a cross-check on small problems: dense
// gradients, fixed variables (x(0), fixed entries of x(T)) eliminated.

#include <string>

#include <Eigen/Core>

#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control {

struct NloptOptions {
  /// "LD_SLSQP", or "AUGLAG" (augmented Lagrangian with LD_LBFGS for the subproblems).
  std::string algorithm = "LD_SLSQP";
  double ftol_rel = 1e-14;
  double xtol_rel = 1e-10;
  /// Tolerance NLopt is given for every constraint.
  double constraint_tol = 1e-8;
  /// Success needs every bound and constraint satisfied to this (unscaled).
  double feasibility_tol = 1e-6;
  int max_eval = 20000;
  /// NLopt's maxtime (s). NLopt checks it between evaluations only, so a run ends within one
  /// iteration after it; max_slsqp_variables keeps that iteration short.
  double max_seconds = 60.0;
  /// LD_SLSQP is refused above this many free variables: its quadratic subproblems are dense,
  /// O(n^3) per iteration, and cannot be interrupted (MT-1 on 50 Hermite-Simpson intervals, 897
  /// free variables: 3 iterations in 87 s, far past maxtime). 400 keeps an iteration near a second.
  int max_slsqp_variables = 400;
};

/// Solves from z0. A failed solve is a Result with success false, never an exception. NLopt has
/// no way to reject one evaluation and retry a shorter step (Ipopt backs off its line search,
/// Ceres shrinks its trust region), so an exception from the dynamics or a path constraint
/// (e.g. a non-physical state) stops the run at once, inside the callback, without crossing
/// NLopt's C code: status "FORCED_STOP", detail "stopped: an evaluation failed (<its message>);
/// ...", iterate "last iterate" (NLopt's best point so far) or "none" (z0) when that point cannot
/// be evaluated either. Throws std::invalid_argument for a z0 of the wrong size or bad options.
Result solveNlopt(const Transcription& transcription, const Eigen::VectorXd& z0,
                   const NloptOptions& options = {});

}  // namespace armopt::optimal_control
