// The arm behind optimal_control's interface: xdot = f(x, u), x = (q, qd), through
// dynamics::DifferentiableStep. First derivatives are exact (DerivativeMethod::Jet: the RNEA
// identity with Jets); second derivatives are exact up to dynamics::kSecondOrderMaxLinks links
// (dynamics/rnea_second_order.hpp) and an approximation beyond (see hessian()).
#pragma once

#include <memory>

#include <Eigen/Core>

#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"

namespace armopt::arm_optimal_control {

namespace oc = optimal_control;

/// x = (q, qd), xdot = (qd, qdd(q, qd, u)) of `model` (kept by reference: it must outlive this).
class ArmDynamics : public oc::ContinuousDynamics {
 public:
  explicit ArmDynamics(const dynamics::Model& model,
                       dynamics::DerivativeMethod method = dynamics::DerivativeMethod::Jet);
  ArmDynamics(dynamics::Model&&, dynamics::DerivativeMethod = dynamics::DerivativeMethod::Jet) = delete;
  ~ArmDynamics() override;

  int nx() const override { return 2 * nq_; }
  int nu() const override { return nq_; }
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot) const override;
  /// Exact (to rounding) with the default Jet method.
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot, oc::MatrixRef A,
                oc::MatrixRef B) const override;
  /// H = sum_k lambda_k d2 f_k/dz2, z = (x, u). Differentiating the identity
  /// tau_ID(q, qd, qdd(q, qd, u)) = u twice gives, with the qd rows of f linear,
  ///     H = -Z' W Z,   Z = d(q, qd, a)/d(x, u) = [I 0; qdd_x qdd_u]  (exact, Jets),
  ///     W = Hessian of g(q, qd, a) = mu' tau_ID(q, qd, a) in (q, qd, a),  mu = M(q)^-1 lambda_qdd.
  /// Up to 4 links W is EXACT (to rounding): second-order forward differentiation (value,
  /// gradient and Hessian carried through one recursive Newton-Euler pass). Beyond 4 links, or
  /// with useDifferenceHessian(true), W is an APPROXIMATION: central differences (step
  /// cbrt(eps) max(1, |x_i|)) of g's exact gradient, and the u-x block by differences of
  /// mu(q); its error grows with |M(q)^-1| (up to ~1e-5 relative on the default arm, whose light
  /// last link makes |M^-1| ~ 1e3). The u-u block is exactly zero either way (qdd is affine in u).
  /// hessianIsExact() says which.
  void hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override;
  bool hessianIsExact() const override;
  /// Forces the difference path (for cross-checks).
  void useDifferenceHessian(bool on) { force_difference_hessian_ = on; }
  /// dq/dt = qd: the top rows of [A B] are a shifted identity; the qdd rows are dense.
  oc::BoolMatrix jacobianPattern() const override;

  const dynamics::Model& model() const { return *model_; }
  /// Evaluations of eval / jacobian / hessian since construction (for profiling).
  struct Counters {
    long eval = 0, jacobian = 0, hessian = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  struct Workspace;
  void gradientG(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const;

  const dynamics::Model* model_;
  int nq_;
  mutable dynamics::DifferentiableStep step_;
  std::unique_ptr<Workspace> ws_;
  bool force_difference_hessian_ = false;
  mutable Eigen::VectorXd xp_, fp_;
  mutable Eigen::MatrixXd Ap_, Bp_;
  mutable Counters counters_;
};

}  // namespace armopt::arm_optimal_control
