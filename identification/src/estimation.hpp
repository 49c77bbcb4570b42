// The fit of estimator.hpp, stage by stage (private to the identification library): the
// Estimation class and the helpers its two source files share. estimator.cpp holds the
// starting point and the two shooting stages, estimator_covariance.cpp the covariance, the
// warnings and the results.
#pragma once

#include "armopt/identification/estimator.hpp"

#include "shooting_cost.hpp"

#include "armopt/core/io.hpp"

#include <ceres/ceres.h>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace armopt::identification::detail {


constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Smallest noise level used as a weight: a noise-free log still gets finite weights.
constexpr double kSigmaFloor = 1e-12;


inline std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) s += i + 1 == names.size() ? " and " : ", ";
    s += names[i];
  }
  return s;
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Noise level of one channel from its residuals: RMS with a degrees-of-freedom correction, or
// 1.4826 MAD when robust.
inline double noiseLevel(const Eigen::MatrixXd& r, double dof_fraction, bool robust) {
  if (r.size() == 0) return 0.0;
  if (robust) {
    std::vector<double> v(r.data(), r.data() + r.size());
    const double m = median(v);
    for (double& x : v) x = std::abs(x - m);
    return 1.4826 * median(v);
  }
  return std::sqrt(r.squaredNorm() / (static_cast<double>(r.size()) * std::max(dof_fraction, 1e-6)));
}

struct Residuals {
  Eigen::MatrixXd q, qd;  // measured - simulated, samples x n (qd: samples x 0 without velocities)
};

// Raw residuals of the multiple-shooting solution (each segment from its own state) or, with one
// segment, of single shooting.
inline Residuals residualsOf(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta,
                      const std::vector<int>& bounds, const std::vector<Eigen::VectorXd>& states, double max_substep) {
  const int N = log.samples(), n = log.joints();
  Residuals r;
  r.q.resize(N, n);
  r.qd.resize(N, log.hasVelocities() ? n : 0);
  ShootingSimulator sim(map, max_substep);
  sim.setTheta(theta);
  Eigen::MatrixXd X;
  const int S = static_cast<int>(states.size());
  for (int j = 0; j < S; ++j) {
    const int first = bounds[j], last = bounds[j + 1];
    sim.simulate(log, first, last, states[j], X);
    const int upto = j + 1 < S ? last - 1 : last;
    for (int k = first; k <= upto; ++k) {
      r.q.row(k) = log.q.row(k) - X.col(k - first).head(n).transpose();
      if (log.hasVelocities()) r.qd.row(k) = log.qd.row(k) - X.col(k - first).tail(n).transpose();
    }
  }
  return r;
}

inline void configureCommon(ceres::Solver::Options& o, const EstimatorOptions& options) {
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.max_num_iterations = options.max_iterations;
  o.num_threads = std::max(1, options.threads);
  o.minimizer_progress_to_stdout = options.verbose;
  o.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
}

inline int iterationsOf(const ceres::Solver::Summary& s) { return s.num_successful_steps + s.num_unsuccessful_steps; }

inline void addThetaBlocks(ceres::Problem& problem, const ParameterMap& map, Eigen::VectorXd& theta, bool bounded = true) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j) {
    problem.AddParameterBlock(&theta[j], 1);
    if (bounded) problem.SetParameterLowerBound(&theta[j], 0, lb[j]);
  }
}

// Whether a (scaled) parameter is within 5 % of its model value of its lower bound.
inline bool nearBound(const ParameterMap& map, const Eigen::VectorXd& theta) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j)
    if (theta[j] - lb[j] < 0.05) return true;
  return false;
}

inline std::vector<double*> blocksOf(Eigen::VectorXd& theta, double* state, const ParameterMap& map) {
  std::vector<double*> blocks;
  for (int j = 0; j < map.nf(); ++j) blocks.push_back(&theta[j]);
  blocks.push_back(state);
  return blocks;
}



// One fit, stage by stage (estimator.hpp); the stages share the fit's state.
class Estimation {
 public:
  Estimation(const dynamics::Model& model, const Log& log, const FitSpec& spec, const EstimatorOptions& options);
  FitResult run();

 private:
  void startFromEquationError();
  void multipleShooting();
  void singleShooting();
  void covarianceAndIdentifiability();
  bool ceresCovariance(const std::vector<double*>& blocks, double s2);
  bool scaledSvdCovariance(double s2);
  void otherWarnings();
  void fillResults();

  detail::Weights weightsFor(double sq, double sqd, bool huber) const;
  void updateSigmas(const Residuals& r);
  void makeSingle(bool bounded);
  Eigen::MatrixXd jacobianNow();
  Eigen::MatrixXd informationOf(const Eigen::MatrixXd& Jfull, double s2) const;
  void solveSingle(bool fresh);
  void keepJacobian();
  void finalResiduals();

  const dynamics::Model& model_;
  const Log& log_;
  const FitSpec& spec_;
  const EstimatorOptions& options_;
  const std::chrono::steady_clock::time_point t_start_;
  const ParameterMap map_;
  const int n_, nx_, N_, nf_;
  const bool has_qd_, robust_;
  const int m_, p_;  // residuals and unknowns of the final fit
  FitResult res_;
  double sigma_q_ = 0.0, sigma_qd_ = 0.0, dt_median_ = 0.0;
  SmoothedLog sm_;
  Eigen::VectorXd theta_;
  // Multiple shooting: segment bounds (full-log samples) and states, its optimum.
  std::vector<int> bounds_;
  std::vector<Eigen::VectorXd> states_;
  int S_ = 1;
  bool ms_ok_ = false;
  Eigen::VectorXd theta_ms_;
  Residuals ms_residuals_;
  // Single shooting.
  Eigen::VectorXd x0_;
  std::unique_ptr<ceres::Problem> problem_;
  detail::ShootingCost* single_ = nullptr;
  ceres::Solver::Summary summary_;
  std::vector<bool> held_;  // parameters the log does not excite, held at their model values
  bool problem_bounded_ = false;
  bool single_failed_ = false;
  double amplification_ = 0.0;
  Residuals r_;       // of the final fit
  Eigen::MatrixXd J_; // its Jacobian (weighted residuals by (theta, x0))
  double s2_ = 1.0;
  Eigen::MatrixXd F_;
};

}  // namespace armopt::identification::detail
