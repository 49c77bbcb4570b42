// The differentiable step: the arm's forward dynamics wrapped as a function with derivatives.
//
//   f(x, u)          continuous dynamics, x = (q, qd), xdot = (qd, qdd(q, qd, u; p))
//   Phi(x, u, h)     one classical RK4 step of length h with u held (zero-order hold)
//
// with the Jacobians df/d(x, u), dPhi/dx, dPhi/du and the parameter Jacobians df/dp, dPhi/dp,
// p = (densities of every link, friction: one shared entry or one per joint).
//
// Derivatives come from one of three sources behind the same calls (StepOptions::method):
// - central differences (default): per-coordinate step h_j = eps^(1/3) max(1, |z_j|), which
//   balances the O(h^2) truncation error against the O(eps/h) rounding error for a quantity of
//   size max(1, |z_j|); the perturbed point is rounded so that (z_j + h_j) - z_j == h_j exactly.
//   2 evaluations per column; accurate to about eps^(2/3) ~ 1e-11 relative;
// - forward differences: h_j = eps^(1/2) max(1, |z_j|); 1 evaluation per column, ~1e-8 relative;
// - Jet (exact to rounding): ceres::Jet forward-mode automatic differentiation through the
//   templated recursive Newton-Euler algorithm, combined by the identity of the forward and the
//   inverse dynamics: tau_ID(q, qd, qdd(q, qd, u; p); p) = u for all arguments, so
//     dqdd/du = M^-1,   dqdd/dz = -M^-1 dtau_ID/dz  for z in (q, qd, p), at qdd fixed,
//   with M the joint-space inertia (composite-rigid-body algorithm). This is the route of
//   Carpentier & Mansard, "Analytical derivatives of rigid body dynamics algorithms" (RSS 2018),
//   with the RNEA derivatives taken by Jets; the RK4 step's Jacobians follow from the stage
//   Jacobians by the chain rule. Columns are seeded kJetLanes at a time (one pass for the 3-link
//   arm's (q, qd, densities, friction));
// - JetDirect (exact to rounding, slower): Jets pushed through the chosen forward-dynamics path and
//   the RK4 stages themselves; a cross-check of the above that shares none of its algebra.
//
// The step wraps the reduced articulated-body path (aba) by default, or the seed's constraint
// formulation (StepOptions::path). Parameters change with setParameters without copying or
// reloading the model. Every call after construction allocates nothing (tested with a counting
// operator new and under EIGEN_RUNTIME_NO_MALLOC), so it can sit inside Ipopt and Ceres callbacks.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <memory>
#include <string>

namespace armopt::dynamics {

enum class DerivativeMethod { Central, Forward, Jet, JetDirect };
enum class DynamicsPath { Reduced, Constraint };

// Parses "central", "forward", "jet", "jet-direct" (the command line's --method); throws otherwise.
DerivativeMethod derivativeMethodFromString(const std::string& name);

struct StepOptions {
  // Central differences are the default: 2 evaluations per column buy ~1e-11 relative accuracy,
  // enough for Ipopt's exact-Hessian mode and the identification's covariance; Jet is exact.
  DerivativeMethod method = DerivativeMethod::Central;
  // The reduced path is O(n) and several times faster; the constraint path gives the same
  // accelerations (tested to 1e-10) and exists here for cross-checks.
  DynamicsPath path = DynamicsPath::Reduced;
  // Friction parameters in p: false keeps the model's layout (one shared k or one per joint);
  // true always uses one k per joint (for identification of per-joint friction).
  bool friction_per_joint = false;
};

class DifferentiableStep {
 public:
  // Number of derivative lanes of the Jet type (columns seeded per pass).
  static constexpr int kJetLanes = 6;

  // Keeps a reference to `model`, which must outlive the step (it is never copied).
  explicit DifferentiableStep(const Model& model, const StepOptions& options = {});
  DifferentiableStep(Model&&, const StepOptions& = {}) = delete;  // would dangle
  ~DifferentiableStep();
  DifferentiableStep(DifferentiableStep&&) noexcept;
  DifferentiableStep& operator=(DifferentiableStep&&) noexcept;

  const Model& model() const { return *model_; }
  const StepOptions& options() const { return options_; }
  void setMethod(DerivativeMethod method) { options_.method = method; }

  int nq() const { return nq_; }
  int nx() const { return 2 * nq_; }
  int nu() const { return nq_; }
  int np() const { return nq_ + nk_; }  // densities, then friction entries

  // p = (densities, friction). The model itself is never touched.
  void setParameters(const Eigen::Ref<const Eigen::VectorXd>& p);
  const Eigen::VectorXd& parameters() const { return p_; }
  // The model's nominal p in this step's layout.
  Eigen::VectorXd nominalParameters() const;

  // xdot = f(x, u).
  void dynamics(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                Eigen::Ref<Eigen::VectorXd> xdot);
  // xdot, A = df/dx (nx x nx), B = df/du (nx x nu).
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                Eigen::Ref<Eigen::VectorXd> xdot, Eigen::Ref<Eigen::MatrixXd> A, Eigen::Ref<Eigen::MatrixXd> B);
  // xdot, P = df/dp (nx x np).
  void parameterJacobian(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                         Eigen::Ref<Eigen::VectorXd> xdot, Eigen::Ref<Eigen::MatrixXd> P);

  // x+ = Phi(x, u, h): one RK4 step, u held.
  void step(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
            Eigen::Ref<Eigen::VectorXd> x_next);
  // x+, dPhi/dx (nx x nx), dPhi/du (nx x nu).
  void stepJacobian(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                    Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> Phi_x,
                    Eigen::Ref<Eigen::MatrixXd> Phi_u);
  // x+, dPhi/dx, dPhi/du and dPhi/dp (nx x np).
  void stepJacobian(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                    Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> Phi_x,
                    Eigen::Ref<Eigen::MatrixXd> Phi_u, Eigen::Ref<Eigen::MatrixXd> Phi_p);

  // The finite-difference step for a coordinate of value z (documented above).
  static double differenceStep(double z, DerivativeMethod method);

 private:
  struct Workspace;
  enum class Output { Dynamics, Step };
  // The output's value and, in the workspace, its derivative columns [first, first + count) with
  // respect to z = (x, u, p) (with_p: whether the p columns are wanted).
  void derivatives(Output output, const Eigen::Ref<const Eigen::VectorXd>& x,
                   const Eigen::Ref<const Eigen::VectorXd>& u, double h, int first, int count,
                   Eigen::Ref<Eigen::VectorXd> value);
  // Exact df/dz at (x, u) into `Dz` (nx x nz) by the RNEA identity; p columns when with_p.
  void exactContinuous(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                       bool with_p,
                       Eigen::VectorXd& value, Eigen::MatrixXd& Dz);
  void requireSizes(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u) const;

  const Model* model_;
  StepOptions options_;
  int nq_ = 0;
  int nk_ = 0;
  Eigen::VectorXd p_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace armopt::dynamics
