// Excitation design: a torque input for the next experiment that minimises the predicted
// uncertainty of the parameters to be identified (issue 4; docs/formats.md, `armopt excite`).
//
// The input is a Fourier series per joint, sampled and held at the log's rate (zero-order hold,
// as the estimator assumes):
//   g_i(t) = sum_{l=1..L} a_il sin(2 pi l f0 t) + b_il cos(2 pi l f0 t),
//   u_i(t) = mid_i + half_i g_i(t) / max(1, max_k |g_i(t_k)|),
// so the torque bounds [mid - half, mid + half] hold by construction; f0 = 1 / duration by
// default (the series is periodic over the experiment) and the coefficients live in [-1, 1].
//
// Criterion (D-optimality by default): the log-determinant of the predicted covariance of the
// fitted parameters, relative to their model values, with the initial state a nuisance (its
// information is marginalised out, as in the estimator's covariance): from the sensitivities of
// the simulated q (and qd, when the experiment will log it) to (x0, theta) by the step's
// Phi_x / Phi_p chain (shooting.hpp), at the model's values, with noise levels sigma_q, sigma_qd:
//   F = sum_k S_k^T W S_k,  Cov = (F_tt - F_tx F_xx^-1 F_xt)^-1.
// Or A-optimality (`criterion`): the log of the trace of the relative covariance.
// Velocity limits, along the predicted trajectory: the coefficients fix the shape of the torques;
// their amplitude (1 = the joint with the largest normalised peak at its torque bound) is the
// largest in (0, 1] whose simulated qd stays within the limits (less 0.1 %) at every sample,
// found by safeguarded regula falsi (Illinois) on the peak velocity with cheap simulations without
// sensitivities (3-5 per design, to 1e-6). So every point the optimiser sees is feasible, the
// designs use the velocity range to the full, and the criterion is continuous in the
// coefficients. (Treated as inequality constraints for COBYLA instead, the velocity limits,
// maxima over a whole simulated motion, left it stranded on infeasible points.)
//
// Optimiser: NLopt's BOBYQA (derivative-free, bounded), from several starts (the sum-of-sines
// baseline and seeded random ones), each run to convergence or its evaluation budget (and an
// optional wall-clock budget); the best optimum wins. Why derivative-free: the criterion's
// gradient in the coefficients needs the derivatives of the sensitivities, i.e. second-order
// ones the step does not provide; by differences it costs one simulation with sensitivities per
// coefficient (19 for 18 coefficients) per gradient, while BOBYQA's quadratic model advances on
// about one per iteration. The result is compared with the plain sum-of-sines input of the same
// bounds (equal amplitudes at every harmonic, Schroeder phases, at the largest amplitude within
// the velocity limits).
#pragma once

#include "armopt/dynamics/model.hpp"
#include "armopt/identification/parameters.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace armopt::identification {

// D-optimal: log det of the relative covariance (the volume of the confidence ellipsoid; invariant
// to the parameters' units). A-optimal: log of its trace, the sum of the relative variances, which
// the worst-determined parameter dominates.
enum class ExcitationCriterion { LogDet, Trace };
// "d" / "log-det", "a" / "trace"; throws otherwise.
ExcitationCriterion excitationCriterionFromString(const std::string& name);

struct ExcitationOptions {
  double duration = 10.0;  // s
  double rate = 100.0;     // Hz: the input is held between samples at this rate
  // Torque bounds per joint (n x 2: lo, hi), N m. Empty: +-10 N m on every joint.
  Eigen::MatrixXd bounds_u;
  // Velocity bounds per joint (n x 2), rad/s. Empty: +-2 pi rad/s (a turn per second).
  Eigen::MatrixXd bounds_qd;
  Eigen::VectorXd x0;  // the experiment's initial state; empty: restState(model)
  int harmonics = 3;
  double base_frequency = 0.0;  // f0 (Hz); 0: 1 / duration
  // Local optimisations (the sum-of-sines input, then seeded random coefficients). Four: on the
  // default arm the random starts' optima differ by ~1 in log det, so a few are worth their cost.
  int starts = 4;
  // Criterion evaluations per start; each is a simulation with sensitivities (~15 ms for 10 s at
  // 100 Hz on the 3-link arm) plus 3-5 without (the amplitude within the velocity limits). BOBYQA
  // converges in ~150-250 evaluations on 18 coefficients (3 harmonics x 2 x 3 joints).
  int max_evaluations = 250;
  // Wall-clock budget of the whole design (s), shared by the starts still to run; 0: none, so that
  // a design is reproducible for a seed whatever the machine's load (the evaluation budget above
  // bounds it: the default design of a 10 s experiment takes ~10-15 s of CPU). For a long
  // experiment or many harmonics.
  double max_seconds = 0.0;
  ExcitationCriterion criterion = ExcitationCriterion::LogDet;
  // Noise levels the experiment will have (rad, rad/s); sigma_qd = 0: angles only.
  double sigma_q = 1e-3;
  double sigma_qd = 0.0;
  FitSpec fit;  // empty (no densities): every density and a shared friction
  // Largest RK4 substep of the design simulations. 0: one step per sample, at most 10 ms (an
  // integration error of ~1e-5 rad is irrelevant for the design, and halves its cost).
  double max_substep = 0.0;
  std::uint64_t seed = 0;
};

struct ExcitationResult {
  Eigen::VectorXd t;            // sample times 0, 1/rate, ..., duration
  Eigen::MatrixXd u;            // samples x n: the designed torques (hold each to the next sample)
  Eigen::MatrixXd baseline_u;   // the plain sum-of-sines input, for comparison
  std::vector<std::string> parameters;
  Eigen::VectorXd predicted_std;           // designed input (physical units)
  Eigen::VectorXd baseline_std;            // plain sum-of-sines
  Eigen::VectorXd model_value;             // the parameters' model values
  double log_det = 0.0, baseline_log_det = 0.0;  // of the relative covariance
  double max_velocity_ratio = 0.0;         // max |qd - mid| / half over joints and samples (<= 1)
  double baseline_scale = 1.0;             // amplitude of the baseline (1 = full torque bounds)
  int evaluations = 0;      // criterion evaluations (simulations with sensitivities)
  int velocity_checks = 0;  // simulations without
  int starts = 0;
  bool feasible = false;
  double solve_seconds = 0.0;
};

ExcitationResult designExcitation(const dynamics::Model& model, const ExcitationOptions& options);

// At rest in the hanging pose nearest q = 0: the minimum of the potential energy reached from
// q = 0 by descent, qd = 0 (for the default arm q = (0, -pi/2, 0)). The default start of an
// excitation experiment: a start against gravity would spend the velocity limits on falling.
Eigen::VectorXd restState(const dynamics::Model& model);

// The predicted covariance (physical units) of the fitted parameters of `map` for an experiment
// with held torques `u` at times `t` from x0, initial state unknown; writes the simulated
// velocities (samples x n) into `qd` when given. Throws std::invalid_argument on bad sizes.
Eigen::MatrixXd predictedCovariance(const ParameterMap& map, const Eigen::VectorXd& t, const Eigen::MatrixXd& u,
                                    const Eigen::VectorXd& x0, double sigma_q, double sigma_qd,
                                    double max_substep, Eigen::MatrixXd* qd = nullptr);

}  // namespace armopt::identification
