// State estimation when only the joint angles are measured (`armopt track --sense q`): a discrete
// Kalman filter at the controller rate on the planning model linearized along the reference, and
// a controller wrapper that runs any Controller on the filter's estimate instead of a measured
// state.
//
// The model, per controller period h (R. E. Kalman, "A new approach to linear filtering and
// prediction problems", J. Basic Eng. 82 (1960) 35-45; B. D. O. Anderson and J. B. Moore, Optimal
// Filtering, Prentice Hall 1979, §3.1 and §4.4 for the steady state):
//   x_(k+1) = Phi(x_k, u_k) + w_k,   w_k ~ N(0, W_k),   W_k = sigma_u^2 B_k B_k' + W_state,
//   y_k     = C x_k + v_k,           v_k ~ N(0, V),     V = sigma_q^2 I,  C = [I 0] (the angles),
// with Phi the planning model's exact period map under the held torque and A_k, B_k its Jacobians
// along the reference (period_map.hpp; the TVLQR design has computed them: tvlqr.hpp). w_k is an
// unknown torque held over the period (sigma_u: what the planning model gets wrong about the
// plant's torques: mass, gravity and friction errors), mapped by B_k, plus a small state term
// W_state = diag(sigma_process_q^2 I, sigma_process_qd^2 I) that keeps W positive definite.
//
// Gains. Along the trajectory (ticks 0..N) the time-varying filter, from the prior P_0^- (the
// start is known to initial_sigma_q, initial_sigma_qd):
//   M_k = P_k^- C' (C P_k^- C' + V)^-1,  P_k = (I - M_k C) P_k^- (I - M_k C)' + M_k V M_k' (Joseph),
//   P_(k+1)^- = A_k P_k A_k' + W_k;
// after T (the hold, time-invariant) the steady-state filter of the hold's zero-order hold
// (A_d, B_d of the discrete LQR at the final state): P^- from the DARE of the dual problem,
// A P A' - P - A P C' (C P C' + V)^-1 C P A' + W = 0, solved by discreteAlgebraicRiccatiEquation
// (A', C', W, V) (riccati.hpp), M = P C' (C P C' + V)^-1 and python-control's predictor gain
// L = A M (dlqe: x_e[n+1] = A x_e[n] + B u[n] + L (y[n] - C x_e[n])). The gains depend on the
// reference only, so they are computed once, before the run.
//
// Per tick k (allocation-free):
//   predict  x_k^- = Phi(x_(k-1), u_(k-1)): the planning model's nonlinear period map (DOPRI5) from
//            the previous estimate under the torque actually applied over that period;
//   correct  x_k = x_k^- + M_k (y_k - C x_k^-).
// The prediction is nonlinear rather than the linearization about the reference because on a
// plant that differs from the model the arm strays up to ~0.3 rad from the reference, where the
// linearization's own error per period is as large as the model error the filter must absorb;
// the covariance and gains are those of the linearization (a linearized Kalman filter), computed
// once.
//
// Delay. With a delay of K periods the command computed at tick k is applied from tick k + K
// (closed_loop.hpp). The filter estimates the state at the measurement time t_k, and the wrapped
// controller acts on that estimate exactly as it acts on the measured state under full sensing:
// the delay is not compensated by predicting ahead, in either case. The torque the prediction
// uses over period k is the one the plant receives then: the command of tick k - K clamped to the
// torque bounds, or the reference's feed-forward for the first K ticks.
//
// Errors: std::invalid_argument saying what to change (sizes, non-positive noise levels, the
// Riccati refusals of riccati.hpp).
#pragma once

#include "armopt/control/controller.hpp"
#include "armopt/control/period_map.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace armopt::control {

// The time-varying filter for k = 0..N (N = A.size()): M (N + 1 gains, nx x ny), P_prior (P_k^-)
// and P (P_k), N + 1 each. W: N process covariances (W_k between ticks k and k + 1).
struct KalmanGains {
  std::vector<Eigen::MatrixXd> M, P_prior, P;
};
KalmanGains timeVaryingKalmanFilter(const std::vector<Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                                    const std::vector<Eigen::MatrixXd>& W, const Eigen::Ref<const Eigen::MatrixXd>& V,
                                    const Eigen::Ref<const Eigen::MatrixXd>& P0);

// The steady-state filter of (A, C, W, V): python-control's dlqe(A, I, C, W, V).
struct SteadyStateKalman {
  Eigen::MatrixXd P;  // a priori covariance: the DARE's stabilizing solution
  Eigen::MatrixXd Z;  // a posteriori covariance (I - M C) P
  Eigen::MatrixXd M;  // filter gain: x_k = x_k^- + M (y_k - C x_k^-)
  Eigen::MatrixXd L;  // predictor gain A M (dlqe's L)
  Eigen::VectorXcd estimator_eigenvalues;  // of A - L C, sorted by (re, im)
  double riccati_residual = 0.0;           // relative residual of the dual DARE
};
SteadyStateKalman discreteKalmanFilter(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                       const Eigen::Ref<const Eigen::MatrixXd>& C,
                                       const Eigen::Ref<const Eigen::MatrixXd>& W,
                                       const Eigen::Ref<const Eigen::MatrixXd>& V, const DareOptions& options = {});

// The prediction's integrator: rtol 1e-8 puts its error five orders below the angle noise the
// filter assumes (1e-3 rad) at about half the steps of the plant's rtol 1e-10.
inline core::Dopri5Options kalmanPredictionDefaults() {
  core::Dopri5Options o;
  o.rtol = 1e-8;
  o.atol = 1e-10;
  o.max_steps = 100000;
  return o;
}

struct KalmanOptions {
  // The angle sensor's standard deviation (rad) the filter assumes: the 1e-3 rad (an
  // encoder of ~12 bits). Set it to the sensor's; it need not equal the simulated noise.
  double sigma_q = 1e-3;
  // The unknown torque per joint held over a period (N m, standard deviation): on the shipped
  // arm densities 12 % off move the gravity torque with the links horizontal by 3.7 N m (joint 2)
  // and 0.6 N m (joint 3), friction x1.5 adds 0.6 N m at 6 rad/s; 2 N m lets the filter follow
  // the plant rather than the model, and SU-1's bars hold from 0.5 to 8 N m (README, "Angles
  // only: a Kalman filter for --sense q", measures it).
  double sigma_u = 2.0;
  // The small state term (per period): keeps W positive definite whatever B_k is, far below what
  // sigma_u puts on the velocities (~1e-2 rad/s per period).
  double sigma_process_q = 1e-6;   // rad
  double sigma_process_qd = 1e-4;  // rad/s
  // The prior at tick 0: the arm starts at the reference's initial state, known to about
  // 1e-2 rad and 0.1 rad/s (the first measurement then sets the angles).
  double initial_sigma_q = 1e-2;
  double initial_sigma_qd = 0.1;
  core::Dopri5Options prediction = kalmanPredictionDefaults();
  DareOptions dare;
};

// The filter along a reference: gains for ticks 0..N, the hold's steady state after.
struct ReferenceKalman {
  double period = 0.0;
  Eigen::MatrixXd C;           // ny x nx: [I 0]
  Eigen::VectorXd x0;          // prior mean at tick 0: the reference's x_ref,0
  std::vector<Eigen::MatrixXd> W;  // N process covariances along the trajectory
  Eigen::MatrixXd W_hold;
  KalmanGains along;           // k = 0..N
  SteadyStateKalman hold;      // k > N
  KalmanOptions options;

  int ticks() const { return static_cast<int>(W.size()); }
  // M_k: the time-varying gain up to N, the hold's after.
  const Eigen::MatrixXd& gain(int k) const;
};

// The filter along `gains` (designTvlqr of an arm reference: its A_k, B_k, x_ref and the hold's
// A_d, B_d). Refuses gains without a hold and non-positive noise levels.
ReferenceKalman designReferenceKalman(const Tvlqr& gains, const KalmanOptions& options = {});
// The same for any system: the hold's discrete (A_hold, B_hold) given.
ReferenceKalman designReferenceKalman(const Tvlqr& gains, const Eigen::Ref<const Eigen::MatrixXd>& A_hold,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B_hold,
                                      const KalmanOptions& options = {});

// Makes the prediction model of one KalmanController (each clone its own: the arm's dynamics keep
// workspaces and are not thread-safe).
using PredictionModelFactory = std::function<std::unique_ptr<optimal_control::ContinuousDynamics>()>;

// Any sampled controller run on the filter's estimate: control(t, y, u) reads the angles
// y.head(n) only (the rest of y is ignored), updates the estimate and calls the inner
// controller with it. Ticks must come in order (k = 0, 1, 2, ... after reset()). name(),
// period() and threadSafe() are the inner controller's; stateEstimate() is the last estimate.
class KalmanController final : public Controller {
 public:
  // `delay`: the whole periods between a command and its application (the closed loop's); the
  // torque bounds are the reference's. `model`: the prediction model; empty = the reference's
  // planning model (ArmDynamics; an arm reference).
  KalmanController(std::shared_ptr<const TrackingReference> reference, std::shared_ptr<const ReferenceKalman> filter,
                   std::unique_ptr<Controller> inner, int delay, PredictionModelFactory model = {});
  KalmanController(const KalmanController& other);
  KalmanController& operator=(const KalmanController&) = delete;
  ~KalmanController() override;

  std::string name() const override { return inner_->name(); }
  int nx() const override { return inner_->nx(); }
  int nu() const override { return inner_->nu(); }
  double period() const override { return inner_->period(); }
  bool threadSafe() const override { return inner_->threadSafe(); }
  void reset() override;
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<KalmanController>(*this); }
  const Eigen::VectorXd* stateEstimate() const override { return last_k_ >= 0 ? &x_hat_ : nullptr; }

  const Controller& inner() const { return *inner_; }
  Controller& inner() { return *inner_; }
  const ReferenceKalman& filter() const { return *filter_; }

 private:
  std::shared_ptr<const TrackingReference> reference_;
  std::shared_ptr<const ReferenceKalman> filter_;
  std::unique_ptr<Controller> inner_;
  int delay_;
  PredictionModelFactory factory_;
  std::unique_ptr<optimal_control::ContinuousDynamics> model_;
  std::unique_ptr<PeriodMap> map_;
  int last_k_ = -1;
  // The prediction's period map over model_ at the filter's integrator settings (both constructors).
  std::unique_ptr<PeriodMap> predictionMap() const;
  Eigen::VectorXd x_hat_, x_prior_, innovation_, applied_, lo_, hi_;
  Eigen::MatrixXd pending_;  // the last delay + 1 commands (ring)
};

// The filter along `gains` and the controller around `inner`.
std::unique_ptr<KalmanController> makeKalmanController(std::shared_ptr<const TrackingReference> reference,
                                                       const Tvlqr& gains, std::unique_ptr<Controller> inner,
                                                       int delay, const KalmanOptions& options = {});

}  // namespace armopt::control
