// The estimator's own simulation of a log: the model's response to the log's held torques,
// predicted at the log's sample times, with its sensitivities to the initial state and to the
// fitted parameters.
//
// Integration: classical RK4 (the differentiable step, step.hpp) in equal substeps between
// consecutive samples, ceil(dt / max_substep) of them, so that a step never crosses a sample
// time: the sample intervals are exactly where the held torque changes (u_k acts on
// [t_k, t_(k+1))), and RK4 across such a jump would lose its order. Its error is ~C h^4: on the
// default arm under torques of ~10 N m, 10 ms steps err by ~1e-5 rad over 10 s, which biases a fit
// to 1e-3 rad data noticeably, while 2 ms steps (the default) err by ~1e-8 rad: far below any
// realistic sensor noise (the tests check this against DOPRI5 at rtol 1e-12).
//
// Sensitivities: S_k = dx(t_k)/d(x0, theta) (nx x (nx + nf)) by the chain rule through the steps,
//   S <- Phi_x S + [0, Phi_p dp/dtheta],  S_0 = [I 0],
// with the step's exact Jacobians (DerivativeMethod::Jet: forward-mode Jets through the RNEA and
// the inverse-dynamics identity), the default: exact derivatives make the Gauss-Newton steps and
// the covariance exact to rounding, and they are the cheaper source as measured by
// BM_IdentSensitivitiesJet / BM_IdentSensitivitiesCentral (bench/bench_identification.cpp; 3-link
// arm, 5000 steps with d/d(x0, 4 parameters)): ~15 us per RK4 step against ~51 us for central
// differences through the step (2 RK4 steps per column of (x, u, p)). Either can be chosen
// (EstimatorOptions::derivatives).
#pragma once

#include "armopt/dynamics/step.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/parameters.hpp"

#include <Eigen/Core>

namespace armopt::identification {

// Default largest RK4 substep (s), see above.
inline constexpr double kDefaultMaxSubstep = 2e-3;

// Number of equal RK4 substeps on an interval of length dt with steps of at most max_substep.
int substepsFor(double dt, double max_substep);

class ShootingSimulator {
 public:
  // Keeps references to `map` (and its model), which must outlive the simulator.
  ShootingSimulator(const ParameterMap& map, double max_substep = kDefaultMaxSubstep,
                    dynamics::DerivativeMethod method = dynamics::DerivativeMethod::Jet);

  int nx() const { return 2 * map_->joints(); }
  int nf() const { return map_->nf(); }
  double maxSubstep() const { return max_substep_; }
  const dynamics::DifferentiableStep& step() const { return step_; }

  // Sets the fitted parameters (scaled, see parameters.hpp).
  void setTheta(const Eigen::VectorXd& theta);

  // States at samples first..last (inclusive) of `log`, starting from x0 at t_first, into
  // X (nx x (last - first + 1)). Allocation-free once X has its size.
  void simulate(const Log& log, int first, int last, const Eigen::Ref<const Eigen::VectorXd>& x0,
                Eigen::MatrixXd& X);
  // The same, and S (nx x (count * (nx + nf))): block k = dx(t_(first+k))/d(x0, theta).
  void simulate(const Log& log, int first, int last, const Eigen::Ref<const Eigen::VectorXd>& x0,
                Eigen::MatrixXd& X, Eigen::MatrixXd& S);

  // Steps taken by the last simulate call.
  long lastSteps() const { return steps_; }

 private:
  const ParameterMap* map_;
  double max_substep_;
  dynamics::DifferentiableStep step_;
  // Steps samples first..last in substepsFor() pieces that never cross a sample (the held torque,
  // in u_, changes there): substep(h) per piece, record(c) after sample first + c is reached.
  // Returns the number of substeps.
  template <class Substep, class Record>
  int march(const Log& log, int first, int last, Substep&& substep, Record&& record);

  Eigen::VectorXd p_, x_, xn_, u_;
  Eigen::MatrixXd phi_x_, phi_u_, phi_p_, sens_, work_;
  long steps_ = 0;
};

}  // namespace armopt::identification
