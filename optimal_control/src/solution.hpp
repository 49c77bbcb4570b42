#pragma once
// Internal: the parts of a Result that do not depend on the back end.

#include <algorithm>
#include <string>

#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control::detail {

/// Largest violation of a bound or constraint at z (unscaled).
inline double max_violation(const Transcription& tr, const Eigen::VectorXd& z) {
  const int n = tr.numVariables(), m = tr.numConstraints();
  Eigen::VectorXd zl(n), zu(n), gl(m), gu(m), g(m);
  tr.variableBounds(zl, zu);
  tr.constraintBounds(gl, gu);
  tr.constraints(z, g);
  double v = 0.0;
  for (int i = 0; i < n; ++i) v = std::max({v, zl(i) - z(i), z(i) - zu(i)});
  for (int i = 0; i < m; ++i) v = std::max({v, gl(i) - g(i), g(i) - gu(i)});
  return v;
}

/// Fills cost, duration, trajectory, defects, sizes from r.z.
inline void complete(const Transcription& tr, Result& r) {
  r.cost = tr.cost(r.z);
  r.duration = tr.finalTime(r.z);
  r.trajectory = tr.trajectory(r.z);
  r.max_defect = tr.maxDefect(r.z);
  r.max_violation = max_violation(tr, r.z);
  r.variables = tr.numVariables();
  r.constraints = tr.numConstraints();
}

// Which second derivatives are approximations: the dynamics', the path constraint's or both
// (each by its own hessian(); the interfaces' defaults are central differences of the Jacobian).
inline std::string exactHessianNote(const Transcription& tr) {
  if (tr.hessianIsExact()) return "exact";
  const bool dynamics = !tr.dynamics().hessianIsExact();
  const bool path = tr.pathConstraint() != nullptr && !tr.pathConstraint()->hessianIsExact();
  const std::string what = dynamics && path ? "dynamics and path-constraint" : dynamics ? "dynamics" : "path-constraint";
  return "exact cost; " + what + " second derivatives by central differences of the jacobian";
}

}  // namespace armopt::optimal_control::detail
