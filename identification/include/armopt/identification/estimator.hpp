// Output-error identification of the arm's densities and viscous friction from a log, with
// standard errors, identifiability warnings and model-error diagnostics (`armopt identify`).
// Returns a FitResult: estimates, standard errors, covariance and correlation, the initial state,
// residual statistics and warnings.
//
// The fit, in three stages:
// 1. Equation error (equation_error.hpp): linear least squares of the inverse dynamics, which are
//    linear in the densities and k, on smoothed derivatives of the log: a start that needs no guess.
// 2. Multiple shooting (Ceres, Levenberg-Marquardt, sparse normal Cholesky): the log is cut into
//    segments of about `segment_duration`; each segment has its own initial state as unknowns and
//    one residual block (ShootingCost) that re-simulates only that segment from it (the cost of an
//    iteration is linear in the log's length) and returns
//      (measured - simulated) q / sigma_q   and, when the log has velocities,  qd / sigma_qd
//    at every sample of the segment, plus a continuity residual  w (x_end - s_next)  tying the
//    segment's end to the next segment's start. The segments keep the fit from being trapped by
//    the long horizon (a 10 s single-shooting fit of this arm from 10 % off diverges): errors
//    cannot grow over more than one segment. This stage integrates with coarser RK4 steps
//    (`multiple_shooting_substep`, 10 ms) and loose tolerances: it only has to reach the basin.
//    Its steps never cross a sample (the held torque changes there), so on a log sampled faster
//    than that step it takes one step per sample: its cost per second of log grows with the rate.
//    (Thinning the log for this stage, with time-averaged torques, biases its optimum by
//    ~(h^2 / 12) M^-1 du, a few noise levels, enough to leave a long log's single-shooting fit
//    outside its basin.)
// 3. Single shooting from the multiple-shooting optimum: one initial state x0 at the log's first
//    sample and the parameters, no continuity penalty (whose finite weight leaves a small bias),
//    RK4 at `max_substep` (2 ms), Gauss-Newton steps (negligible initial damping): the maximum-
//    likelihood estimate for Gaussian noise, typically in 2-3 iterations. The covariance is taken
//    here, with ceres::Covariance (dense SVD) at the optimum.
//
// Unknowns: the fitted parameters (scaled, parameters.hpp; one Ceres block each, with lower bounds:
// densities > 1e-3 of the model's, k >= 0) and the initial states (nuisance: estimated, never
// taken from the first sample). The bounds are always on in stage 2; in stage 3 only when a
// parameter starts within 5 % of its bound or the fit crosses one (then it is redone with them):
// a bounded Ceres problem evaluates the Jacobian at every candidate step, one more simulation
// with sensitivities at the end of the fit).
//
// Derivatives: every Jacobian is the chain rule through the RK4 steps of the differentiable step's
// own step Jacobians (shooting.hpp), by default its exact Jet ones (`derivatives`): exact to
// rounding, so the Gauss-Newton steps and the covariance carry no differencing error, and, as
// measured, ~3x cheaper than its central differences (see `derivatives` below).
//
// Robust loss (optional): Huber on every measured value (a row of a residual block, not the
// block, so one bad sample does not discount its whole segment), applied as ceres::HuberLoss
// through pseudo-residuals r~ = sign(r) sqrt(rho(r^2)), so that Ceres minimises exactly sum rho,
// in stage 3 (stage 2 stays quadratic: far from the optimum nearly every residual is past the
// threshold and Levenberg-Marquardt crawls). Its threshold is `huber_threshold` noise levels, the
// noise levels are then estimated by the median absolute deviation, and stage 3 is repeated until
// they settle. Its covariance is the Gauss-Newton one of the pseudo-residuals (outliers carry
// little weight), not rescaled: an approximation of the M-estimator's sandwich covariance.
//
// Noise levels and the covariance. With sigma_q (and sigma_qd, when the log has velocities) given,
// the weights are 1/sigma and the covariance is (J^T J)^-1 unscaled: the user vouches for the noise
// level, and a chi-square of the residuals outside its 0.1 % two-sided range is reported as a
// warning (diagnostics.hpp). A noise level not given
// is estimated from the residuals of its channel: provisionally from the equation-error smoothing,
// then from the multiple-shooting fit (these weight stage 3) and finally from the single-shooting
// fit (reported; stage 3 is repeated only if the ratio of the q and qd levels moved by more than
// 30 %, since a common factor does not move the optimum). The covariance is then scaled by
// s^2 = SSR_w / (m - p) (stage 3's weighted residuals, m residuals, p unknowns including x0), the
// usual estimate of the residual variance: the standard errors then follow the actual scatter.
//
// Identifiability. From the information matrix F = J^T J / s^2 of the final fit, with the initial
// state marginalised out and the parameters relative to the model's values:
// - a parameter whose standard error would exceed `unexcited_relative_std` (10 %) of its model
//   value even with every other parameter known is "not excited": checked at the start of stage 3
//   (and again at its end), such a parameter is held at its model value there (free, it would
//   wander with the noise), gets no standard error (NaN; null in the fit file) and a warning
//   names it; the covariance of the rest is computed with it held constant. (On a log that
//   excites the arm the same number is ~1e-5.)
// - among the others, a tiny eigenvalue (< `eigenvalue_threshold`) of the normalised information
//   D^-1/2 F D^-1/2 names the parameters of its eigenvector (a combination the log does not pin
//   down: those with a share >= 0.25 of it, normalised or in relative changes, so that a weakly
//   determined member is named too), and every pair with |correlation| > `correlation_threshold`
//   is named.
//
// Model errors. The final residuals are tested for being white noise at the noise level
// (Ljung-Box per channel, the residual level against a short-window smoother's noise estimate,
// and the chi-square of a given noise level: diagnostics.hpp), at `false_alarm_rate` (5 %) per
// correct log over all channels together; a failure adds a warning that names the channels and
// says that the model or the log is wrong and the standard errors too small.
//
// Cost: every stage is linear in the log's length (the smoothing of stage 1 by fixed-width
// local fits, the shooting stages by per-segment residual blocks, the covariance by a dense SVD
// of the tall Jacobian over nf + nx columns, the diagnostics by a fixed number of lags).
#pragma once

#include "armopt/dynamics/model.hpp"
#include "armopt/identification/diagnostics.hpp"
#include "armopt/identification/equation_error.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/parameters.hpp"
#include "armopt/identification/shooting.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace armopt::identification {

enum class Loss { Squared, Huber };
// "squared" (or "none"), "huber"; throws otherwise.
Loss lossFromString(const std::string& name);

struct EstimatorOptions {
  // Noise levels (rad, rad/s); 0 = estimate from the residuals.
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
  Loss loss = Loss::Squared;
  // Huber's threshold in standard deviations (1.345: 95 % efficiency for Gaussian noise).
  double huber_threshold = 1.345;
  // Largest RK4 substep of the estimator's simulation (shooting.hpp).
  double max_substep = kDefaultMaxSubstep;
  // Source of the sensitivities (every Jacobian of the fit and the covariance): the step's exact
  // Jet Jacobians (default), or its central differences (~1e-11 relative; a cross-check). Jet is
  // the default because it is exact and, measured with BM_IdentSensitivities* (10 s at 100 Hz,
  // 5000 RK4 steps with d/d(x0, 4 parameters)), ~3x cheaper: 15 us per step against 51 us
  // (bench/bench_identification.cpp).
  dynamics::DerivativeMethod derivatives = dynamics::DerivativeMethod::Jet;
  // Multiple-shooting segment length (s); <= 0 or >= the log's length skips stage 2.
  double segment_duration = 0.5;
  // Stage 2 is redone with segments half as long while its angle residuals (rms) exceed this
  // multiple of the smoothing's (stage 1), which follow the motion to about the noise whatever
  // the model: 3x is far outside what noise does on hundreds of samples (a converged fit has
  // ~1x), and reached by a fit stuck in a wrong basin (fast or chaotic motion).
  double stuck_factor = 3.0;
  // Shortest segment the halving goes to (samples): each segment has 2n unknown states, so it needs
  // a few samples of n angles to be determined.
  int min_segment_samples = 5;
  // Largest growth of a change of the initial state over the log (max_k |dq_k/dx0| / |dq_0/dx0|,
  // at the multiple-shooting optimum) for which the single-shooting stage is run: 1e6 lets the
  // estimator's integration error (~1e-9 rad) grow to 1e-3 rad, a realistic noise level. Beyond
  // it (chaotic logs) the multiple-shooting estimates are reported, without standard errors.
  double max_amplification = 1e6;
  // Largest RK4 substep of the multiple-shooting stage (never below max_substep). 10 ms: one step
  // per sample at 100 Hz; within a 0.5 s segment its error on the default arm is ~1e-5 rad, which
  // moves this stage's optimum by a fraction of a standard error at realistic noise levels; the
  // single-shooting stage that follows, at max_substep, removes it. Its Jacobians, the expensive
  // part of an iteration, cost 5x less than at 2 ms.
  double multiple_shooting_substep = 1e-2;
  // Weight of the continuity residuals relative to one sample's measurement weight.
  double continuity_weight = 100.0;
  int max_iterations = 100;  // per stage
  // Convergence of the final (single-shooting) stage: relative cost change, step relative to
  // the (scaled) unknowns, and gradient (Ceres' function, parameter, gradient tolerances).
  // 1e-8: the weights make the cost ~ m/2 (the noise levels are given or estimated from the
  // residuals), so a relative decrease below 1e-8 means a last step of ~1 % of a standard error.
  double function_tolerance = 1e-8;
  double parameter_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  // Initial trust-region radius of the multiple-shooting stage (Ceres' default is 1e4).
  double multiple_shooting_radius = 1e4;
  int threads = 1;           // Ceres threads (residual blocks evaluated in parallel)
  bool verbose = false;      // Ceres progress on stdout
  SmoothingOptions smoothing;
  // Identifiability thresholds (see above).
  double unexcited_relative_std = 0.1;
  double eigenvalue_threshold = 1e-3;
  double correlation_threshold = 0.99;
  // Start from these (physical values of the fitted parameters) instead of the equation error.
  Eigen::VectorXd start;
  // Level of the residual diagnostics (diagnostics.hpp): the probability that a correct log gets
  // a model-error warning, over all its channels and tests together.
  double false_alarm_rate = 0.05;
};

struct FitResult {
  // The fitted parameters, in the order of estimate, std and correlation.
  std::vector<std::string> parameters;
  Eigen::VectorXd estimate;     // physical units (kg/m^3, N m s/rad)
  Eigen::VectorXd std;          // standard errors; NaN where none can be given (not excited)
  Eigen::VectorXd model_value;  // the model's values, for reference
  Eigen::VectorXd start;        // the equation-error start (or options.start)
  Eigen::MatrixXd covariance;   // of the estimates (physical units)
  Eigen::MatrixXd correlation;  // NaN rows/columns for parameters not excited
  std::vector<bool> excited;

  // Every link's density and every friction entry (the fitted layout: per joint when the fit or
  // the model is), fitted or the model's; std NaN where not fitted or not determined.
  Eigen::VectorXd densities, density_std;
  Eigen::VectorXd friction, friction_std;
  std::vector<bool> density_fitted, friction_fitted;

  Eigen::VectorXd initial_state;      // x0 = (q, qd) at the log's first sample, estimated
  Eigen::VectorXd initial_state_std;
  Eigen::MatrixXd joint_covariance;   // of (estimate, initial_state)

  std::vector<std::string> warnings;
  // Whiteness and noise-level tests of the final residuals per channel, and the chi-square of a
  // given noise level (diagnostics.hpp); their failures are among the warnings.
  ResidualDiagnostics diagnostics;

  double rms_residual = 0.0;     // of q (rad), unweighted, at the final fit
  double rms_residual_qd = 0.0;  // of qd (rad/s), 0 without velocities
  double sigma_q = 0.0, sigma_qd = 0.0;  // the noise levels used (given or estimated)
  bool sigma_q_estimated = false, sigma_qd_estimated = false;
  double residual_variance = 1.0;  // s^2 = SSR_w / (m - p) (reduced chi-square)
  double min_normalized_eigenvalue = 0.0;
  int residuals = 0, unknowns = 0;
  int segments = 0;
  int iterations = 0;  // Ceres iterations, all stages
  int iterations_multiple_shooting = 0, iterations_single_shooting = 0;
  int jacobian_evaluations = 0;  // simulations with sensitivities, all stages and the covariance
  bool converged = false;
  std::string termination;  // Ceres' message of the final stage
  double solve_seconds = 0.0;

  dynamics::Model model;  // the model with the fitted values (friction layout of the fit)
};

// Fits `spec`'s parameters of `model` to `log`. Throws std::invalid_argument for a log of another
// arm, nothing to fit, too few samples or bad options.
FitResult identify(const dynamics::Model& model, const Log& log, const FitSpec& spec,
                   const EstimatorOptions& options = {});

// The model's prediction of the log (states at the samples, nx x samples) from x0 with the given
// (scaled) parameters, by the estimator's own integration.
Eigen::MatrixXd predict(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta,
                        const Eigen::VectorXd& x0, double max_substep = kDefaultMaxSubstep);

// Identifiability checks of the paragraph above, on an information matrix of the fitted parameters
// relative to their model values (x0 marginalised out). `excited` gets one flag per parameter.
struct Identifiability {
  std::vector<bool> excited;
  std::vector<std::string> warnings;
  double min_normalized_eigenvalue = 0.0;
};
Identifiability checkIdentifiability(const std::vector<std::string>& names, const Eigen::MatrixXd& information,
                                     const Eigen::MatrixXd& correlation, const EstimatorOptions& options = {});

}  // namespace armopt::identification
