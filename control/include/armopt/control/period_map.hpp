// The exact one-period map of a continuous system under a held input, and its Jacobians.
//
//   x_(k+1) = Phi(x_k, u_k, h):  the solution at t + h of xdot = f(x, u_k) from x(t) = x_k, u_k
//   held (zero-order hold), f time-invariant;
//   A = dPhi/dx (nx x nx),  B = dPhi/du (nx x nu).
//
// The Jacobians come from the variational equations integrated together with the state,
//   d/dt Phi_x = F_x(x(t), u) Phi_x,        Phi_x(0) = I,
//   d/dt Phi_u = F_x(x(t), u) Phi_u + F_u,  Phi_u(0) = 0,
// (E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I, 2nd ed.,
// Springer 1993, §I.14, "Derivatives with respect to parameters and initial values"), with the
// error controlled on every component (state and sensitivities): by default by Gragg-Bulirsch-
// Stoer extrapolation (control/include/armopt/control/extrapolation.hpp), or by the adaptive
// Dormand-Prince 5(4) of core/include/armopt/core/integrators.hpp (PeriodMapMethod), both at the
// tolerances below. F_x, F_u are the system's own
// exact continuous Jacobians: for the arm, optimal_control/arm's ArmDynamics, i.e. the
// differentiable step's Jet method (dynamics/include/armopt/dynamics/step.hpp). Unlike the
// Jacobians of one RK4 step of length h, A and B are then those of the true flow to the
// integration tolerance (rtol 1e-11 by default), and agree with central differences of the map
// itself to ~1e-10 (tests/control/test_tvlqr_period_map.cpp). For a linear system they are the exact
// zero-order hold expm([A B; 0 0] h) of control/include/armopt/control/lqr.hpp.
//
// The map object holds its workspaces: after construction, map() and jacobians() allocate nothing
// themselves (the products of the variational equations are evaluated lazily, into the
// integrator's own vectors). One object serves one thread at a time (the dynamics it calls may
// keep workspaces of their own).
#pragma once

#include "armopt/control/extrapolation.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <memory>

namespace armopt::arm_optimal_control {
class ArmDynamics;
}

namespace armopt::control {

class ArmVariationalRhs;

// DOPRI5 tolerances of the period map: rtol 1e-11, atol 1e-13. The Jacobians feed a Riccati
// recursion over hundreds of periods and are compared with differences of the map at 1e-8, so
// their integration error must sit well below that; 1e-11 costs about 1.6 times the steps of the
// simulator's 1e-10 (error ~ h^5) and stays four orders above the rounding floor of a 10 ms
// period (~1e-15 per step). The step budget covers periods of many seconds.
inline core::Dopri5Options periodMapIntegratorDefaults() {
  core::Dopri5Options o;
  o.rtol = 1e-11;
  o.atol = 1e-13;
  o.max_steps = 1000000;
  return o;
}

// How jacobians() integrates the variational equations (map() always uses DOPRI5).
enum class PeriodMapMethod {
  // Gragg-Bulirsch-Stoer extrapolation (control/include/armopt/control/extrapolation.hpp), its
  // order chosen by the same error norm and tolerances: one step of order 8-10 per 10 ms period
  // instead of DOPRI5's ~9 steps of order 5 (measured along SU-1: A_k, B_k within 1e-8 of
  // DOPRI5 at rtol 1e-13 (tests/control/test_tvlqr_period_map.cpp), at a fraction of the cost).
  Extrapolation,
  // Adaptive Dormand-Prince 5(4), error-controlled on every component.
  Dopri5,
};

struct PeriodMapOptions {
  // The integrator's tolerances for the state and the variational equations (both methods).
  core::Dopri5Options integrator = periodMapIntegratorDefaults();
  // Extrapolation: the cheaper of the two at the same tolerances on a smooth period.
  PeriodMapMethod method = PeriodMapMethod::Extrapolation;
};

class PeriodMap {
 public:
  // Keeps a reference to `dynamics`, which must outlive the map.
  explicit PeriodMap(const optimal_control::ContinuousDynamics& dynamics, const PeriodMapOptions& options = {});
  // The arm's map (x = (q, qd), u the joint torques, the model's nominal parameters): the same
  // flow as over arm_optimal_control::ArmDynamics(model), with the variational equations
  // evaluated by the fused right-hand side of arm_variational.hpp (about half the work per
  // evaluation). Keeps a reference to `model`, which must outlive the map.
  explicit PeriodMap(const dynamics::Model& model, const PeriodMapOptions& options = {});
  PeriodMap(dynamics::Model&&, const PeriodMapOptions& = {}) = delete;  // would dangle
  ~PeriodMap();
  PeriodMap(PeriodMap&&) noexcept;

  int nx() const { return nx_; }
  int nu() const { return nu_; }

  // x_next = Phi(x, u, h); h > 0.
  void map(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
           Eigen::Ref<Eigen::VectorXd> x_next);
  // x_next, A = dPhi/dx and B = dPhi/du. The first step of the integration is the one the previous
  // call proposed (none: Hairer's hinit), since consecutive calls along a trajectory see similar
  // motion; the error control makes the result independent of it to the tolerance.
  void jacobians(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                 Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> A, Eigen::Ref<Eigen::MatrixXd> B);

  // Forgets the step proposal jacobians() carries from one call to the next, so that the next
  // call integrates exactly as a fresh map's first would: what makes a run of calls independent of
  // the calls before it (tvlqr.cpp's chunks of periods, one map per thread).
  void resetStepProposal();

  // Steps and right-hand-side evaluations since construction (state-only and variational runs).
  core::IntegratorStats stats() const;

 private:
  PeriodMap(std::unique_ptr<const arm_optimal_control::ArmDynamics> owned, const PeriodMapOptions& options);
  void check(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h) const;
  template <class Rhs>
  void integrateVariational(Rhs& rhs, double h);

  const optimal_control::ContinuousDynamics* f_;
  int nx_, nu_;
  core::Dopri5 state_integrator_, variational_integrator_;
  ExtrapolationIntegrator extrapolation_;
  PeriodMapMethod method_;
  core::Dopri5Options variational_options_;
  double carried_step_ = 0.0;  // the last jacobians() call's proposed step (0: none yet)
  double given_initial_step_;  // options.integrator.initial_step, restored by resetStepProposal
  Eigen::VectorXd u_, x_, z_, xdot_;
  Eigen::MatrixXd Fx_, Fu_;
  std::unique_ptr<const arm_optimal_control::ArmDynamics> owned_;  // the arm constructor's dynamics
  std::unique_ptr<ArmVariationalRhs> arm_;                         // its fused right-hand side
};

}  // namespace armopt::control
