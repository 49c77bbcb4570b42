// The reference a tracking controller follows: an optimized trajectory as the controller sees it,
// sampled on the controller's ticks t_k = k h (h = 1 / rate), plus the hold at its end.
//
// The nominal motion is the solution's own interpolants, those of its transcription
// (optimal_control/include/armopt/optimal_control/transcription.hpp): Hermite-Simpson's cubic state
// and quadratic control through u_k, u_mid, u_k+1; trapezoidal's linear control and the cubic
// Hermite state through its knots and their slopes f. The states at the ticks come from
// optimal_control::interpolateSolution (mesh_refinement.hpp) onto a mesh whose knots are the
// ticks, the controls from Transcription::control: no second interpolation is written here.
//
// Feed-forward. The torque held over period k is the mean of the control interpolant over it,
//   u_ff,k = (1/h) int_{t_k}^{t_k + h} u(t) dt,
// by 2-point Gauss-Legendre on each piece of the period between knots (exact for the quadratic;
// clamped to the control bounds afterwards, since a held value outside them cannot be applied).
// Why the mean and not the sample u(t_k): over one period the nominal plant responds to the
// torque's integral to first order, x(t_k + h) = x(t_k) + int Phi(t_k + h, s) B u(s) ds, so the
// mean reproduces the planned end state up to O(h^2) of the torque's variation, while the sample
// at the period's start lags the plan by half a period, an O(h) error in every period that the
// feedback must then fight (measured on SU-1 at 100 Hz: one period of the planning model from
// x_ref,k ends at most 0.11 from x_ref,k+1 under the sampled hold and 0.009 under the mean, which is
// the transcription's own local error; tests/control/test_tvlqr.cpp).
//
// Beyond the trajectory's end T the reference is its final state held at rest with u_hold (for the
// arm: the holding torque of the planning model at the final pose, control/include/armopt/control/
// lqr.hpp). A period that straddles T (T not a multiple of h) averages the interpolant up to T and
// u_hold after it.
//
// The object is immutable after construction and safe to share between threads (controllers and
// Monte Carlo runs hold it by std::shared_ptr); control(t, u) allocates nothing.
#pragma once

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"
#include "armopt/optimal_control/problem.hpp"
#include "armopt/optimal_control/transcription.hpp"

#include <Eigen/Core>

#include <memory>
#include <span>
#include <vector>

namespace armopt::control {

struct ReferenceOptions {
  // Controller rate (Hz): the 100 Hz, a common joint-servo outer-loop rate, 30 ticks per
  // SU-1 collocation interval and fast against the arm's swinging (periods ~1 s).
  double rate = 100.0;
};

class TrackingReference {
 public:
  // Generic: the solution z of `transcription` (whose dynamics must stay alive: both are kept by
  // shared pointer here), held at rest at its final state with u_hold after T. Throws
  // std::invalid_argument for sizes that do not fit or a non-positive rate.
  TrackingReference(std::shared_ptr<const optimal_control::ContinuousDynamics> dynamics,
                    std::shared_ptr<const optimal_control::Transcription> transcription, Eigen::VectorXd z,
                    Eigen::VectorXd u_hold, const ReferenceOptions& options = {});

  int nx() const { return nx_; }
  int nu() const { return nu_; }
  double rate() const { return 1.0 / h_; }
  double period() const { return h_; }
  double duration() const { return T_; }  // T: the trajectory's end
  // N: the periods that cover [0, T] (ceil(T / h), T within 1e-9 h of a tick counting as one).
  int ticks() const { return ticks_; }
  double tickTime(int k) const { return static_cast<double>(k) * h_; }
  // The period holding t: floor(t / h) (t within 1e-9 h below a tick counts as that tick), >= 0.
  int tickIndex(double t) const;

  // x_ref(t_k), k = 0..N (nx x (N + 1)); x_final at ticks past T.
  const Eigen::MatrixXd& states() const { return x_ref_; }
  // u_ff,k for k = 0..N-1 (nu x N): the period means above, clamped to the bounds.
  const Eigen::MatrixXd& feedForward() const { return u_ff_; }
  const Eigen::VectorXd& finalState() const { return x_final_; }
  const Eigen::VectorXd& holdTorque() const { return u_hold_; }
  // Control bounds of the problem (+-inf where none).
  const Eigen::VectorXd& uLower() const { return u_lower_; }
  const Eigen::VectorXd& uUpper() const { return u_upper_; }

  // The control interpolant itself at t (unclamped); u_hold for t >= T. Allocation-free.
  void control(double t, Eigen::Ref<Eigen::VectorXd> u) const;
  // The mean of control() over [t0, t1] (exact for the polynomial pieces), unclamped.
  void meanControl(double t0, double t1, Eigen::Ref<Eigen::VectorXd> u) const;
  // The knot times of the transcription (where the control interpolant has kinks).
  std::span<const double> knotTimes() const { return knots_; }

  const optimal_control::Transcription& transcription() const { return *tr_; }
  const Eigen::VectorXd& solution() const { return z_; }

  // Set by armReference: the planning model and the problem's joint-load limits (null / empty for
  // a generic reference).
  std::shared_ptr<const dynamics::Model> model() const { return model_; }
  const Eigen::VectorXd& jointForceLimit() const { return force_limit_; }
  const Eigen::VectorXd& jointTorqueLimit() const { return torque_limit_; }

 private:
  friend TrackingReference armReference(const arm_optimal_control::ArmProblem&, const optimal_control::Trajectory&,
                                        const ReferenceOptions&);
  // Declared in this order so that they are destroyed transcription first, model last (each
  // refers to the one before).
  std::shared_ptr<const dynamics::Model> model_;
  std::shared_ptr<const optimal_control::ContinuousDynamics> dynamics_;
  std::shared_ptr<const optimal_control::Transcription> tr_;
  Eigen::VectorXd z_;
  int nx_ = 0, nu_ = 0, ticks_ = 0;
  double h_ = 0.01, T_ = 0.0;
  std::vector<double> knots_;
  Eigen::MatrixXd x_ref_, u_ff_;
  Eigen::VectorXd x_final_, u_hold_, u_lower_, u_upper_, force_limit_, torque_limit_;
};

// The reference of an arm trajectory of `problem`: `trajectory` is an `optimize` result
// (OptimizeReport::result.trajectory, or readTrajectory of its CSV): one column per node, knots
// and (Hermite-Simpson) midpoints, times from 0. The transcription is the trajectory's own
// (Hermite-Simpson when it has midpoints, trapezoidal when every row is a knot, the problem's
// method when there is no node column) on the mesh of its knot times, with the planning model
// (ArmDynamics, exact Jet Jacobians). u_hold is the holding torque of the planning model at the
// final pose. Refuses, saying what to change, a trajectory of another arm, one not starting at
// t = 0, a node pattern that fits no transcription, or a final state not at rest (|qd| > 1e-6
// rad/s: a hold needs a pose the arm can stay in; plan with a final state at rest).
TrackingReference armReference(const arm_optimal_control::ArmProblem& problem,
                               const optimal_control::Trajectory& trajectory, const ReferenceOptions& options = {});

// `problem` without bounds, final state, free time or cost, lasting `duration`: the problem of a
// mesh that a solution is only interpolated onto (the tick grid, MPC's node grid).
optimal_control::Problem interpolationProblem(const optimal_control::Problem& problem, double duration);

}  // namespace armopt::control
