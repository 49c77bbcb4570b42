#pragma once
// Ipopt back end: the transcription as an Ipopt::TNLP (exact sparse Jacobian; exact or
// limited-memory Hessian), solved with MUMPS.

#include <map>
#include <string>

#include <Eigen/Core>

#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control {

struct IpoptOptions {
  double tol = 1e-8;
  int max_iter = 3000;
  std::string hessian = "exact";  // or "limited-memory" (Ipopt's hessian_approximation)
  int print_level = 0;            // 0 = silent (no banner either); 5 = Ipopt's usual log
  std::string linear_solver = "mumps";
  /// "defects" (default): user scaling, defect rows times 1/h_k at the initial guess (see
  /// Transcription::constraint_scaling); "gradient-based" or "none": Ipopt's own.
  std::string scaling = "defects";
  /// Anything else, passed to Ipopt as is (e.g. {"mu_strategy", "adaptive"}).
  std::map<std::string, std::string> string_options;
  std::map<std::string, double> numeric_options;
  std::map<std::string, int> integer_options;
};

/// Solves from z0 (e.g. transcription.initial_guess()). Never throws for a failed solve: the
/// status says what happened. Throws std::invalid_argument for a z0 of the wrong size or an
/// unknown option value.
Result solve_ipopt(const Transcription& transcription, const Eigen::VectorXd& z0,
                   const IpoptOptions& options = {});

}  // namespace armopt::optimal_control
