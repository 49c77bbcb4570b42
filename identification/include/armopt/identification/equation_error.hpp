// The first estimate: equation error. The arm's inverse dynamics are linear in the densities and
// in the friction coefficients,
//   u = tau_ID(q, qd, qdd; rho, k) = sum_j rho_j Y_j(q, qd, qdd) + sum_i k_i Y_k,i(qd),
// because every mass and inertia is density times geometry (m_j = rho_j V_j, J_j = m_j diag(..)),
// the RNEA is linear in the inertial parameters, and gravity acts through the masses. So
//   Y_j = tau_ID(q, qd, qdd) with density 1 on link j, 0 on every other link and no friction
//       (inverseDynamics on a Data whose parameters are set so; a massless link only contributes
//       nothing to the sums, nothing is inverted),
//   Y_k = qd (shared k) or qd_i e_i (one k per joint).
// With q, qd, qdd from local polynomial (Savitzky-Golay) fits of the logged angles, the fitted
// parameters follow by linear least squares: a start that needs no guess from the user. It is
// biased (smoothing, noise in the regressor, the held torque's jumps), which the output-error fit
// that follows removes.
#pragma once

#include "armopt/dynamics/model.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/parameters.hpp"

#include <Eigen/Core>

namespace armopt::identification {

struct SmoothingOptions {
  int degree = 4;             // of the local polynomials
  double half_window = 0.1;   // seconds each side of a sample (at least degree/2 + 1 samples)
};

// Angles, velocities and accelerations from local polynomial fits around every sample
// (Savitzky & Golay 1964; local_polynomial.hpp), in the actual times, so uneven times are fine.
// The window is a fixed number of samples (2 half_window / median interval + 1), so the cost is
// linear in the log's length: per sample a weighted sum over the window, the weights reused
// wherever the sampling is even. With logged velocities, qd is their local fit (less noisy than
// the derivative of q). Noise levels are estimated from the fits' residuals at their centres,
// corrected for the fits' leverage. Returns the smoothed log and those noise levels.
struct SmoothedLog {
  Eigen::MatrixXd q, qd, qdd;  // samples x n
  Eigen::MatrixXd u;           // the held torques smoothed by the same fits (samples x n)
  double sigma_q = 0.0;        // estimated noise of the logged angles (rad)
  double sigma_qd = 0.0;       // of the logged velocities (rad/s), 0 without them
  // The same from the median absolute deviation of the residuals (1.4826 MAD): insensitive to
  // outliers, for the robust loss.
  double sigma_q_robust = 0.0;
  double sigma_qd_robust = 0.0;
  int half_window_samples = 0;
};
SmoothedLog smoothLog(const Log& log, const SmoothingOptions& options = {});

// The regressor at one state: Y (n x np) with u = Y p for p in the layout of the step
// (densities, then 1 or n friction entries).
void regressor(const dynamics::Model& model, bool friction_per_joint, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::MatrixXd& Y);

struct EquationErrorResult {
  Eigen::VectorXd theta;             // scaled (parameters.hpp)
  int rank = 0;                      // of the least-squares problem
  std::vector<std::string> reset;    // parameters left at the model's value (not determined, or
                                     // the fit gave a non-physical value)
  double rms_torque_residual = 0.0;  // N m
};
// Least squares for the fitted parameters (the others at the model's values) on the smoothed
// log, minimum-norm in the change from the model: a direction the log does not determine keeps
// the model's value.
EquationErrorResult equationError(const ParameterMap& map, const Log& log, const SmoothedLog& smoothed);

}  // namespace armopt::identification
