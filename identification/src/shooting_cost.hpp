// The residual block of one shooting segment (private to the estimator).
#pragma once

#include "armopt/identification/log.hpp"
#include "armopt/identification/parameters.hpp"
#include "armopt/identification/shooting.hpp"

#include <ceres/ceres.h>

#include <optional>

namespace armopt::identification::detail {

struct Weights {
  double q = 1.0;             // 1 / sigma_q
  double qd = 1.0;            // 1 / sigma_qd (used when the log has velocities)
  double continuity_q = 1.0;  // continuity residual weights
  double continuity_qd = 1.0;
  std::optional<double> huber;  // threshold on the weighted residual
};

// Segment of samples [first, last]: the state block s (at t_first) is simulated to t_last.
// Measurement residuals for samples first..last_measured; when `continuity`, the last sample is
// the next segment's first and the residual w (x(t_last) - s_next) follows.
// Parameter blocks: theta_1 .. theta_nf (size 1 each), s (nx), [s_next (nx)].
//
// The last evaluation with a Jacobian and the last without are memoized (parameters, residuals,
// Jacobian): with parameter bounds, Ceres 2.1's trust-region step asks for the Jacobian at the
// candidate point, then for the cost and the Jacobian there again (the bounds' projected line
// search); each repeat would be a whole simulation with sensitivities (ceres-solver issue #825).
// The memo answers them, and gives the estimator and ceres::Covariance the Jacobian at the
// optimum without another simulation (Ceres ends on a rejected or converged candidate whose
// value was the last thing evaluated).
class ShootingCost final : public ceres::CostFunction {
 public:
  ShootingCost(const ParameterMap& map, const Log& log, int first, int last, bool continuity, const Weights& weights,
               double max_substep, dynamics::DerivativeMethod derivatives = dynamics::DerivativeMethod::Jet);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  // The memoized Jacobian (residuals x (nf + nx [+ nx]), theta columns first, then s, s_next) if
  // it was computed at exactly these parameters; nullptr otherwise.
  const Eigen::MatrixXd* jacobianAt(const Eigen::VectorXd& theta, const Eigen::VectorXd& s) const;
  // Simulations run (with and without sensitivities).
  long simulations(bool with_sensitivities) const { return with_sensitivities ? sens_runs_ : value_runs_; }

 private:
  // Residuals (and the Jacobian) at z into r (and J_).
  bool compute(const Eigen::VectorXd& z, bool with_jacobian, Eigen::VectorXd& r) const;

  const ParameterMap* map_;
  const Log* log_;
  int first_, last_, measured_;
  bool continuity_;
  Weights w_;
  int nx_, n_, nf_, rows_per_sample_, ncols_;
  mutable ShootingSimulator sim_;
  // Memo: parameters (theta, s, [s_next]) and residuals of the last evaluation with a Jacobian
  // (zj_, rj_, J_) and of the last one without (zv_, rv_).
  mutable Eigen::VectorXd zj_, rj_, zv_, rv_;
  mutable Eigen::MatrixXd J_;
  mutable bool has_j_ = false, has_v_ = false;
  mutable Eigen::VectorXd z_new_;
  mutable Eigen::MatrixXd X_, S_;
  mutable long sens_runs_ = 0, value_runs_ = 0;
};

}  // namespace armopt::identification::detail
