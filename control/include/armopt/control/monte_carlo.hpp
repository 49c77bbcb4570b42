// Robustness by Monte Carlo over plants: the closed loop of control/include/armopt/control/
// closed_loop.hpp repeated on plants drawn from what is known about the arm.
//
// The uncertain parameters are p = (density of every link, every friction entry of the model:
// one shared k or one per joint), the differentiable step's parameter vector
// (dynamics/include/armopt/dynamics/step.hpp). A PlantDistribution is a Gaussian N(mean, Sigma)
// over p, truncated to the box [0.5, 1.5] x mean entry by entry, made either
//   - from relative spreads (fromSpread): independent entries, sigma = spread x the nominal value
//     (densities and friction separately), mean = the nominal plant; or
//   - from a fit JSON of `armopt identify` (fromFit; docs/formats.md, "Fit JSON of identify"):
//     mean = the estimates, Sigma_ij = std_i std_j corr_ij over the fitted parameters — the plants
//     the identification cannot rule out. A parameter not fitted, or without a standard error (not
//     excited), is held at its value and named in notes().
// A draw is mean + L z with z ~ N(0, I) and Sigma = L L' (Cholesky; the pivoted LDL' form, so a
// correlation the log could not separate, singular to rounding, still samples), redrawn whole
// until every entry lies in its box (rejection: the truncated Gaussian itself, not one clamped
// onto the box's faces). An entry whose mean is 0 (a frictionless model) has an empty box and
// stays 0.
//
// runMonteCarlo draws plant i (i = 0..N-1) from std::mt19937_64(seed + i): first its parameters,
// then one 64-bit draw that seeds its sensor noise, so every plant is reproducible on its own and
// the noise is independent of the parameters. The runs go to std::thread workers, each with its
// own Controller::clone(), writing into their plant's slot: the result is the same bit for bit for
// any thread count (tests/control/test_monte_carlo.cpp).
//
// Returns each plant's parameters and errors, the success rate (final_error <= the tolerance),
// the final-error quantiles p50, p95 (linear interpolation between order statistics, numpy's
// default) and max, and the worst plant (largest final error; a run whose integration failed,
// the plant driven beyond recovery, counts as a failure with an infinite error).
// Errors: std::invalid_argument saying what to change.
#pragma once

#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace armopt::control {

// Relative standard deviations of the plant's parameters around the nominal plant.
struct PlantSpread {
  // 5 % of each link's density: the Monte Carlo bar (machining and material tolerances).
  double density = 0.05;
  // 20 % of each friction entry: friction is the least known parameter of a joint (temperature,
  // lubrication, wear), the bar.
  double friction = 0.2;
};

class PlantDistribution {
 public:
  // Independent Gaussians around `nominal` (spreads >= 0, finite).
  static PlantDistribution fromSpread(const dynamics::Model& nominal, const PlantSpread& spread);
  // Around the estimates of a fit of `model` (the arm that was identified: the link count and the
  // friction layout must fit). Refuses a fit of another arm, missing fields and a correlation
  // matrix that is not one (asymmetric, off-diagonal beyond +-1, not positive semi-definite).
  static PlantDistribution fromFit(const dynamics::Model& model, const nlohmann::json& fit);
  static PlantDistribution fromFitFile(const dynamics::Model& model, const std::string& path);

  // density1..densityN, then friction (shared) or friction1..frictionN.
  const std::vector<std::string>& names() const { return names_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& covariance() const { return covariance_; }
  // Sentences on what is held fixed (fromFit), for the report.
  const std::vector<std::string>& notes() const { return notes_; }
  // The truncated Gaussian's draw (p, in names()' order). Throws std::invalid_argument when 10000
  // draws in a row leave the box (a spread far wider than the box).
  Eigen::VectorXd draw(std::mt19937_64& rng) const;
  // The model with parameters p (the geometry of the model given at construction).
  dynamics::Model plant(const Eigen::Ref<const Eigen::VectorXd>& p) const;
  dynamics::Model nominal() const { return plant(mean_); }

 private:
  PlantDistribution(const dynamics::Model& model, Eigen::VectorXd mean, Eigen::MatrixXd covariance,
                    std::vector<std::string> names);
  dynamics::Model model_;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd covariance_;
  Eigen::MatrixXd factor_;  // L with L L' = covariance
  std::vector<std::string> names_, notes_;
};

struct MonteCarloOptions {
  // Plants drawn: 100 is the batch; the success rate's binomial standard error is then
  // <= 5 percentage points (2.2 at a 95 % rate).
  int plants = 100;
  // Plant i draws from seed + i (0, as the closed loop's noise).
  std::uint64_t seed = 0;
  // Worker threads; 0 = std::thread::hardware_concurrency(). The result does not depend on it.
  // A controller that is not threadSafe() (MPC) runs on 1, with a note.
  int threads = 0;
  // Every run's settings (hold, noise levels, delay, success tolerance, integrator); the noise
  // seed is replaced per plant (above).
  ClosedLoopOptions closed_loop;
};

struct MonteCarloPlant {
  Eigen::VectorXd parameters;     // p, in PlantDistribution::names()' order
  std::uint64_t noise_seed = 0;   // the closed loop's seed of this plant
  double trajectory_end_error = 0.0, final_error = 0.0, final_error_qd = 0.0, max_tracking_error = 0.0;
  double saturated_fraction = 0.0;
  bool success = false;
  std::string failure;  // the integration's message when the run could not finish (else empty)
};

struct FinalErrorQuantiles {
  double p50 = 0.0, p95 = 0.0, max = 0.0;
};

struct MonteCarloResult {
  std::vector<std::string> names;   // of the parameters
  Eigen::VectorXd mean;             // the distribution's centre
  std::vector<MonteCarloPlant> plants;
  int successes = 0;
  double success_rate = 0.0;
  double success_tolerance = 0.0;
  FinalErrorQuantiles final_error_quantiles;
  int worst = -1;                   // index of the plant with the largest final error
  std::uint64_t seed = 0;
  int threads = 0;                  // as used
  double seconds = 0.0;             // wall time of the batch
  std::vector<std::string> notes;   // the distribution's
};

// Runs options.plants closed loops of clones of `controller` on plants from `distribution`.
// Refuses plants < 1, threads < 0, and what simulateClosedLoop refuses.
MonteCarloResult runMonteCarlo(const PlantDistribution& distribution, const TrackingReference& reference,
                               const Controller& controller, const MonteCarloOptions& options = {});

// The quantile of `values` at probability p in [0, 1] (numpy's "linear"); +inf entries sort last.
double quantile(std::vector<double> values, double p);

// {"plants", "seed", "success_rate", "successes", "success_tolerance", "final_error_quantiles":
//  {"p50", "p95", "max"}, "worst_plant": {"index", "seed", "final_error", "parameters": {name:
//  value}}, "parameter_mean": {name: value}, "notes": [...], "threads", "seconds"} (errors null
//  where infinite).
nlohmann::json monteCarloJson(const MonteCarloResult& result);

}  // namespace armopt::control
