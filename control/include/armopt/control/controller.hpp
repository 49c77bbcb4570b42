// Controllers for the closed-loop simulator (control/include/armopt/control/closed_loop.hpp) and
// for a real arm: one abstract interface, sampled at a rate (zero-order hold) or continuous.
//
//   control(t, x_measured, u)   writes the command for the measured state at time t. Allocation-
//                               free after construction (tests/control/test_tvlqr_controllers.cpp
//                               counts every malloc), so it can run in a real-time loop.
//   period()                    seconds between samples; 0 = continuous (evaluated at every
//                               right-hand side of the plant's integration; only the open loop).
//   reset()                     forget any internal state before a new run.
//   clone()                     an independent copy (one per thread in a Monte Carlo batch).
//
// Implementations, all about a TrackingReference (control/include/armopt/control/reference.hpp)
// and, past the trajectory's end T, its final state held with u_hold; k is the period holding t:
//   OpenLoopController   u(t) = the control interpolant itself, continuous, no hold;
//   LqrController        u = u_ff,k - K_inf (x - x_ref,k): one time-invariant gain along the
//                        whole reference (by default the discrete LQR of the final state's hold);
//   TvlqrController      u = u_ff,k - K_k (x - x_ref,k), then u_hold - K_inf (x - x_f)
//                        (control/include/armopt/control/tvlqr.hpp);
//   JointPdController    u = u_ff,k + kp .* (q_ref,k - q) + kd .* (qd_ref,k - qd), a baseline;
//   CallbackController   any std::function, at a given period, for C++ users;
//   MpcController        receding-horizon re-solves of the collocation problem (mpc.hpp);
//   KalmanController     any of these run on a Kalman filter's estimate from the angles alone
//                        (kalman.hpp).
// None saturates: the simulator (or the motor driver) clamps to the torque bounds.
#pragma once

#include "armopt/control/lqr.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/tvlqr.hpp"

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <span>
#include <string>

namespace armopt::control {

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  // Seconds between samples (the command is held in between); 0 = continuous.
  virtual double period() const = 0;
  double rate() const { return period() > 0.0 ? 1.0 / period() : 0.0; }
  virtual void reset() {}
  virtual void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x_measured, Eigen::Ref<Eigen::VectorXd> u) = 0;
  virtual std::unique_ptr<Controller> clone() const = 0;
  // False when clones must not run on threads at once (MPC: Ipopt with Debian's sequential MUMPS
  // is not thread-safe); runMonteCarlo then runs the plants serially.
  virtual bool threadSafe() const { return true; }
  // Continuous controllers: the times where u(t) has kinks (the integrator lands on them).
  virtual std::span<const double> breakpoints() const { return {}; }
  // The state the last control() call acted on when it is not the measurement it was given (a
  // state estimator's, kalman.hpp); null = the measurement itself. The closed-loop log records it.
  virtual const Eigen::VectorXd* stateEstimate() const { return nullptr; }
};

// The base of the reference-tracking controllers: the reference, shared, and a deviation
// workspace.
class ReferenceController : public Controller {
 public:
  explicit ReferenceController(std::shared_ptr<const TrackingReference> reference);
  int nx() const override { return reference_->nx(); }
  int nu() const override { return reference_->nu(); }
  double period() const override { return reference_->period(); }
  const TrackingReference& reference() const { return *reference_; }

 protected:
  // The reference at the period holding t: x_ref,k and u_ff,k, or x_f and u_hold past T.
  // Returns k (ticks() past T).
  int referenceAt(double t, const double*& x_ref, const double*& u_ff) const;
  std::shared_ptr<const TrackingReference> reference_;
  Eigen::VectorXd dx_;
};

class OpenLoopController final : public ReferenceController {
 public:
  using ReferenceController::ReferenceController;
  std::string name() const override { return "open-loop"; }
  double period() const override { return 0.0; }
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<OpenLoopController>(*this); }
  std::span<const double> breakpoints() const override { return reference_->knotTimes(); }
};

class LqrController final : public ReferenceController {
 public:
  // K: nu x nx, u = u_ff - K (x - x_ref).
  LqrController(std::shared_ptr<const TrackingReference> reference, Eigen::MatrixXd K);
  std::string name() const override { return "lqr"; }
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<LqrController>(*this); }
  const Eigen::MatrixXd& gain() const { return K_; }

 private:
  Eigen::MatrixXd K_;
};
// The LQR controller with K_inf of the discrete LQR at the reference's final state (arm references,
// armReference), the same design as TVLQR's hold; Q, R empty = the TVLQR defaults.
LqrController makeLqrController(std::shared_ptr<const TrackingReference> reference, const Eigen::MatrixXd& Q = {},
                                const Eigen::MatrixXd& R = {});

class TvlqrController final : public ReferenceController {
 public:
  // The gains must have been designed along `reference` (same ticks and sizes) with a hold.
  TvlqrController(std::shared_ptr<const TrackingReference> reference, std::shared_ptr<const Tvlqr> gains);
  std::string name() const override { return "tvlqr"; }
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<TvlqrController>(*this); }
  const Tvlqr& gains() const { return *gains_; }

 private:
  std::shared_ptr<const Tvlqr> gains_;
};

class JointPdController final : public ReferenceController {
 public:
  // kp (N m / rad), kd (N m s / rad): one entry per joint, >= 0.
  JointPdController(std::shared_ptr<const TrackingReference> reference, Eigen::VectorXd kp, Eigen::VectorXd kd);
  std::string name() const override { return "pd"; }
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<JointPdController>(*this); }

 private:
  Eigen::VectorXd kp_, kd_;
};

class CallbackController final : public Controller {
 public:
  using Function =
      std::function<void(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u)>;
  // period > 0 (a sampled controller); the function must not allocate if the loop must not.
  CallbackController(Function f, double period, int nx, int nu);
  std::string name() const override { return "callback"; }
  int nx() const override { return nx_; }
  int nu() const override { return nu_; }
  double period() const override { return period_; }
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override {
    f_(t, x, u);
  }
  std::unique_ptr<Controller> clone() const override { return std::make_unique<CallbackController>(*this); }

 private:
  Function f_;
  double period_;
  int nx_, nu_;
};

// The TVLQR controller in one call: designTvlqr(*reference, options) and the controller about it.
std::unique_ptr<TvlqrController> makeTvlqrController(std::shared_ptr<const TrackingReference> reference,
                                                     const TvlqrOptions& options = {});

}  // namespace armopt::control
