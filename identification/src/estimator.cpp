#include "armopt/identification/estimator.hpp"

#include "shooting_cost.hpp"

#include <ceres/ceres.h>
#include <ceres/covariance.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>

namespace armopt::identification {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Smallest noise level used as a weight: a noise-free log still gets finite weights.
constexpr double kSigmaFloor = 1e-12;

std::string fmt(double v, const char* f = "%.3g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) s += i + 1 == names.size() ? " and " : ", ";
    s += names[i];
  }
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Noise level of one channel from its residuals: RMS with a degrees-of-freedom correction, or
// 1.4826 MAD when robust.
double noiseLevel(const Eigen::MatrixXd& r, double dof_fraction, bool robust) {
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
Residuals residualsOf(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta,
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

void configureCommon(ceres::Solver::Options& o, const EstimatorOptions& options) {
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.max_num_iterations = options.max_iterations;
  o.num_threads = std::max(1, options.threads);
  o.minimizer_progress_to_stdout = options.verbose;
  o.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
}

int iterationsOf(const ceres::Solver::Summary& s) { return s.num_successful_steps + s.num_unsuccessful_steps; }

void addThetaBlocks(ceres::Problem& problem, const ParameterMap& map, Eigen::VectorXd& theta, bool bounded = true) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j) {
    problem.AddParameterBlock(&theta[j], 1);
    if (bounded) problem.SetParameterLowerBound(&theta[j], 0, lb[j]);
  }
}

// Whether a (scaled) parameter is within 5 % of its model value of its lower bound.
bool nearBound(const ParameterMap& map, const Eigen::VectorXd& theta) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j)
    if (theta[j] - lb[j] < 0.05) return true;
  return false;
}

std::vector<double*> blocksOf(Eigen::VectorXd& theta, double* state, const ParameterMap& map) {
  std::vector<double*> blocks;
  for (int j = 0; j < map.nf(); ++j) blocks.push_back(&theta[j]);
  blocks.push_back(state);
  return blocks;
}

}  // namespace

Loss lossFromString(const std::string& name) {
  if (name == "huber") return Loss::Huber;
  if (name == "squared" || name == "none" || name == "l2") return Loss::Squared;
  throw std::invalid_argument("unknown loss '" + name + "' (expected huber or squared)");
}

Eigen::MatrixXd predict(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta, const Eigen::VectorXd& x0,
                        double max_substep) {
  ShootingSimulator sim(map, max_substep);
  sim.setTheta(theta);
  Eigen::MatrixXd X;
  sim.simulate(log, 0, log.samples() - 1, x0, X);
  return X;
}

Identifiability checkIdentifiability(const std::vector<std::string>& names, const Eigen::MatrixXd& F,
                                     const Eigen::MatrixXd& correlation, const EstimatorOptions& options) {
  const int nf = static_cast<int>(names.size());
  if (F.rows() != nf || F.cols() != nf)
    throw std::invalid_argument("checkIdentifiability: the information matrix must be " + std::to_string(nf) + " x " +
                                std::to_string(nf));
  Identifiability id;
  id.excited.assign(static_cast<std::size_t>(nf), true);
  std::vector<int> sub;
  for (int j = 0; j < nf; ++j) {
    const double f = F(j, j);
    const bool excited = std::isfinite(f) && f > 0.0 && 1.0 / std::sqrt(f) <= options.unexcited_relative_std;
    id.excited[j] = excited;
    if (excited) {
      sub.push_back(j);
    } else {
      const double rel = f > 0.0 ? 1.0 / std::sqrt(f) : std::numeric_limits<double>::infinity();
      id.warnings.push_back(names[j] + " is not excited by this log: its standard error would be " +
                            (std::isfinite(rel) ? fmt(100.0 * rel, "%.3g") + " %" : std::string("unbounded")) +
                            " of its model value even with every other parameter known: the fit holds it at its "
                            "model value and gives no standard error; record a log that moves the joints it acts "
                            "on (armopt excite designs one)");
    }
  }
  id.min_normalized_eigenvalue = sub.empty() ? 0.0 : 1.0;
  std::vector<std::vector<int>> groups;
  if (sub.size() >= 2) {
    const int m = static_cast<int>(sub.size());
    Eigen::MatrixXd Fs(m, m);
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b) Fs(a, b) = F(sub[a], sub[b]);
    const Eigen::VectorXd d = Fs.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd Nrm = d.asDiagonal() * Fs * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Nrm);
    id.min_normalized_eigenvalue = std::max(es.eigenvalues()[0], 0.0);
    for (int i = 0; i < m; ++i) {
      const double lambda = es.eigenvalues()[i];
      if (!(lambda < options.eigenvalue_threshold)) break;
      const Eigen::VectorXd v = es.eigenvectors().col(i);
      // The same direction in relative changes of the parameters (d undoes the normalisation): a
      // parameter the log determines poorly has a small share of v but moves as much as the others
      // along it (e.g. every density and k scaled together under zero torque), so it is named too.
      Eigen::VectorXd w = d.cwiseProduct(v);
      w /= w.cwiseAbs().maxCoeff();
      std::vector<int> group;
      std::vector<std::string> group_names;
      for (int a = 0; a < m; ++a)
        if (std::abs(v[a]) >= 0.25 || std::abs(w[a]) >= 0.25) {
          group.push_back(sub[a]);
          group_names.push_back(names[sub[a]]);
        }
      groups.push_back(group);
      id.warnings.push_back("the log barely separates " + joinNames(group_names) +
                            " (eigenvalue " + fmt(std::max(lambda, 0.0)) +
                            " of the normalized information matrix): only a combination of them is well "
                            "determined, their standard errors are large and strongly correlated");
    }
  }
  if (correlation.rows() == nf && correlation.cols() == nf) {
    for (int a = 0; a < nf; ++a)
      for (int b = a + 1; b < nf; ++b) {
        const double rho = correlation(a, b);
        if (!id.excited[a] || !id.excited[b] || !(std::abs(rho) > options.correlation_threshold)) continue;
        const bool named = std::any_of(groups.begin(), groups.end(), [&](const std::vector<int>& g) {
          return g.size() == 2 && g[0] == a && g[1] == b;
        });
        const std::string text = names[a] + " and " + names[b] + " are not separated by this log (correlation " +
                                 fmt(rho, "%.4f") + ")";
        if (named) {
          // Already named by its eigenvalue: add the correlation to that warning.
          for (auto& w : id.warnings)
            if (w.rfind("the log barely separates " + names[a] + " and " + names[b] + " ", 0) == 0)
              w += "; correlation " + fmt(rho, "%.4f");
        } else {
          id.warnings.push_back(text);
        }
      }
  }
  return id;
}

namespace {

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

Estimation::Estimation(const dynamics::Model& model, const Log& log, const FitSpec& spec,
                       const EstimatorOptions& options)
    : model_(model),
      log_(log),
      spec_(spec),
      options_(options),
      t_start_(std::chrono::steady_clock::now()),
      map_((model.validate(), model), spec),
      n_(model.nq()),
      nx_(2 * model.nq()),
      N_(log.samples()),
      nf_(map_.nf()),
      has_qd_(log.hasVelocities()),
      robust_(options.loss == Loss::Huber),
      m_(log.samples() * (log.hasVelocities() ? 2 * model.nq() : model.nq())),
      p_(map_.nf() + 2 * model.nq()) {
  if (log.joints() != n_)
    throw std::invalid_argument(log.source + ": the log has " + std::to_string(log.joints()) + " joints, the model '" +
                                model.name + "' " + std::to_string(n_));
  if (log.u.cols() != n_ || log.u.rows() != N_ || log.q.rows() != N_ || log.t.size() != N_ ||
      (log.hasVelocities() && (log.qd.rows() != N_ || log.qd.cols() != n_)))
    throw std::invalid_argument(log.source + ": the log's columns have inconsistent sizes");
  for (int k = 1; k < N_; ++k)
    if (!(log.t[k] > log.t[k - 1]))
      throw std::invalid_argument(log.source + ":" + std::to_string(log.lineOf(k)) + ": 't' does not increase");
  if (!(options.sigma_q >= 0.0) || !(options.sigma_qd >= 0.0))
    throw std::invalid_argument("identify: noise levels must be >= 0 (0 = estimate)");
  if (!(options.max_substep > 0.0)) throw std::invalid_argument("identify: max_substep must be > 0");
  if (!(options.huber_threshold > 0.0)) throw std::invalid_argument("identify: the Huber threshold must be > 0");
  if (!(options.false_alarm_rate > 0.0 && options.false_alarm_rate < 1.0))
    throw std::invalid_argument("identify: the false alarm rate must be in (0, 1)");
  if (nf_ == 0) throw std::invalid_argument("identify: nothing to fit (name densities and/or friction)");
  if (m_ <= p_)
    throw std::invalid_argument(log.source + ": " + std::to_string(N_) + " samples give " + std::to_string(m_) +
                                " measured values, too few for " + std::to_string(p_) + " unknowns");
  res_.parameters = map_.names();
  res_.model_value = map_.modelValues();
  res_.residuals = m_;
  res_.unknowns = p_;
  held_.assign(static_cast<std::size_t>(nf_), false);
}

FitResult Estimation::run() {
  startFromEquationError();
  multipleShooting();
  singleShooting();
  covarianceAndIdentifiability();
  otherWarnings();
  fillResults();
  return std::move(res_);
}

detail::Weights Estimation::weightsFor(double sq, double sqd, bool huber) const {
  detail::Weights w;
  w.q = 1.0 / sq;
  w.qd = has_qd_ ? 1.0 / sqd : 0.0;
  w.continuity_q = options_.continuity_weight / sq;
  w.continuity_qd = options_.continuity_weight / (has_qd_ ? sqd : sq / dt_median_);
  if (huber) w.huber = options_.huber_threshold;
  return w;
}

void Estimation::updateSigmas(const Residuals& r) {
  const double dof = 1.0 - static_cast<double>(p_) / m_;
  if (res_.sigma_q_estimated) sigma_q_ = std::max(noiseLevel(r.q, dof, robust_), kSigmaFloor);
  if (res_.sigma_qd_estimated) sigma_qd_ = std::max(noiseLevel(r.qd, dof, robust_), kSigmaFloor);
}

// ---- 1. equation error ----
void Estimation::startFromEquationError() {
  sm_ = smoothLog(log_, options_.smoothing);
  if (options_.start.size() > 0) {
    if (options_.start.size() != nf_)
      throw std::invalid_argument("identify: the start has " + std::to_string(options_.start.size()) + " values for " +
                                  std::to_string(nf_) + " fitted parameters");
    theta_ = map_.scaled(options_.start);
  } else {
    theta_ = equationError(map_, log_, sm_).theta;
  }
  theta_ = theta_.cwiseMax(map_.lowerBounds());
  res_.start = map_.physical(theta_);

  res_.sigma_q_estimated = !(options_.sigma_q > 0.0);
  res_.sigma_qd_estimated = has_qd_ && !(options_.sigma_qd > 0.0);
  sigma_q_ = res_.sigma_q_estimated ? std::max(robust_ ? sm_.sigma_q_robust : sm_.sigma_q, kSigmaFloor)
                                    : options_.sigma_q;
  sigma_qd_ = has_qd_ ? (res_.sigma_qd_estimated ? std::max(robust_ ? sm_.sigma_qd_robust : sm_.sigma_qd, kSigmaFloor)
                                                 : options_.sigma_qd)
                      : 0.0;
  // Median sample interval, for the velocity scale of the continuity residuals without logged qd.
  std::vector<double> dts(static_cast<std::size_t>(N_ - 1));
  for (int k = 0; k + 1 < N_; ++k) dts[k] = log_.t[k + 1] - log_.t[k];
  dt_median_ = median(dts);
}

// ---- 2. multiple shooting ----
// A fit stuck far from the optimum leaves residuals well above what the model-free smoothing of
// stage 1 leaves (local polynomials follow any smooth motion to about the noise): then the
// segments are too long for this log (fast or chaotic motion, where errors of the start grow
// within a segment beyond the basin of the fit) and the stage is redone, from the equation-error
// start, with segments half as long, down to `min_segment_samples` samples.
void Estimation::multipleShooting() {
  const double ms_substep = std::max(options_.max_substep, options_.multiple_shooting_substep);
  const Eigen::VectorXd theta_start = theta_;
  for (double segment = options_.segment_duration;; segment *= 0.5) {
    S_ = segment > 0.0 ? static_cast<int>(std::lround(log_.duration() / segment)) : 1;
    S_ = std::clamp(S_, 1, std::max(1, (N_ - 1) / std::max(2, options_.min_segment_samples)));
    bounds_.assign(static_cast<std::size_t>(S_ + 1), 0);
    for (int j = 0; j <= S_; ++j) bounds_[j] = static_cast<int>(std::lround(static_cast<double>(j) * (N_ - 1) / S_));
    states_.assign(static_cast<std::size_t>(S_), Eigen::VectorXd(nx_));
    for (int j = 0; j < S_; ++j) {
      states_[j].head(n_) = sm_.q.row(bounds_[j]).transpose();
      states_[j].tail(n_) = sm_.qd.row(bounds_[j]).transpose();
    }
    theta_ = theta_start;
    res_.segments = S_;
    if (S_ < 2) break;
    ceres::Problem problem;
    addThetaBlocks(problem, map_, theta_);
    // Squared loss here even when the robust loss is asked for: far from the optimum nearly every
    // residual exceeds Huber's threshold (a few sigma) and Levenberg-Marquardt on the linear part
    // of the loss crawls. This stage only has to reach the basin, which outliers barely move.
    const detail::Weights w = weightsFor(sigma_q_, sigma_qd_, false);
    std::vector<const detail::ShootingCost*> costs;
    for (int j = 0; j < S_; ++j) {
      const bool continuity = j + 1 < S_;
      auto* cost = new detail::ShootingCost(map_, log_, bounds_[j], bounds_[j + 1], continuity, w, ms_substep,
                                            options_.derivatives);
      std::vector<double*> blocks = blocksOf(theta_, states_[j].data(), map_);
      if (continuity) blocks.push_back(states_[j + 1].data());
      problem.AddResidualBlock(cost, nullptr, blocks);
      costs.push_back(cost);
    }
    ceres::Solver::Options o;
    configureCommon(o, options_);
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    o.initial_trust_region_radius = options_.multiple_shooting_radius;
    // The polish that follows converges tightly; here a good basin is enough.
    o.function_tolerance = 1e-6;
    o.parameter_tolerance = 1e-6;
    o.gradient_tolerance = 1e-10;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    res_.iterations_multiple_shooting += iterationsOf(summary);
    res_.jacobian_evaluations += static_cast<int>(costs[0]->simulations(true));  // each segment once per evaluation
    if (summary.termination_type == ceres::FAILURE) {
      res_.warnings.push_back("the multiple-shooting stage failed (" + summary.message +
                              "); the single-shooting fit started from the equation-error estimate");
      theta_ = theta_start;
      break;
    }
    const Residuals r = residualsOf(map_, log_, theta_, bounds_, states_, ms_substep);
    const double rms_q = std::sqrt(r.q.squaredNorm() / static_cast<double>(r.q.size()));
    const bool stuck = rms_q > options_.stuck_factor * std::max(sm_.sigma_q, kSigmaFloor);
    const bool shorter = (N_ - 1) / (2 * S_) >= std::max(2, options_.min_segment_samples);
    if (!stuck || !shorter) {
      updateSigmas(r);
      ms_ok_ = true;
      theta_ms_ = theta_;
      ms_residuals_ = r;
      break;
    }
  }
}

void Estimation::makeSingle(bool bounded) {
  if (single_) res_.jacobian_evaluations += static_cast<int>(single_->simulations(true));
  problem_ = std::make_unique<ceres::Problem>();
  addThetaBlocks(*problem_, map_, theta_, bounded);
  single_ = new detail::ShootingCost(map_, log_, 0, N_ - 1, false, weightsFor(sigma_q_, sigma_qd_, robust_),
                                     options_.max_substep, options_.derivatives);
  problem_->AddResidualBlock(single_, nullptr, blocksOf(theta_, x0_.data(), map_));
  for (int j = 0; j < nf_; ++j)
    if (held_[j]) problem_->SetParameterBlockConstant(&theta_[j]);
  problem_bounded_ = bounded;
}

// The Jacobian of the current problem at the current point (answered by the memo when there).
Eigen::MatrixXd Estimation::jacobianNow() {
  if (const Eigen::MatrixXd* kept = single_->jacobianAt(theta_, x0_)) return *kept;
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocksOf(theta_, x0_.data(), map_);
  double c = 0.0;
  ceres::CRSMatrix crs;
  problem_->Evaluate(eo, &c, nullptr, nullptr, &crs);
  if (const Eigen::MatrixXd* kept = single_->jacobianAt(theta_, x0_)) return *kept;
  return Eigen::MatrixXd();  // the evaluation failed
}

// Information of theta (scaled = relative to the model's values) with x0 marginalised out: the
// part of J_theta orthogonal to the columns of J_x0, divided by the residual variance.
Eigen::MatrixXd Estimation::informationOf(const Eigen::MatrixXd& Jfull, double s2) const {
  Eigen::MatrixXd Jt = Jfull.leftCols(nf_);
  const Eigen::MatrixXd Js = Jfull.rightCols(nx_);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Js);
  Jt -= Js * qr.solve(Jt);
  return (Jt.transpose() * Jt) / s2;
}

// Bounds cost this stage one simulation with sensitivities per iteration (Ceres evaluates the
// Jacobian at every candidate of a bounded problem, even the one that ends the fit), so they
// are set only when a parameter starts near its bound or the unbounded fit crosses one, in
// which case the fit is redone with them from the clamped point. `fresh`: new weights.
void Estimation::solveSingle(bool fresh) {
  const bool bounded = nearBound(map_, theta_);
  if (fresh || !problem_ || bounded != problem_bounded_) makeSingle(bounded);
  ceres::Solver::Options o;
  configureCommon(o, options_);
  o.linear_solver_type = ceres::DENSE_QR;
  // From the multiple-shooting optimum Gauss-Newton steps are safe: start with negligible
  // Levenberg-Marquardt damping (Ceres' default radius 1e4 damps the weakly determined
  // directions and turns quadratic convergence into linear convergence at ~0.1 per iteration).
  o.initial_trust_region_radius = 1e10;
  o.function_tolerance = options_.function_tolerance;
  o.parameter_tolerance = options_.parameter_tolerance;
  o.gradient_tolerance = options_.gradient_tolerance;
  ceres::Solve(o, problem_.get(), &summary_);
  res_.iterations_single_shooting += iterationsOf(summary_);
  if (!bounded && (theta_.array() < map_.lowerBounds().array()).any()) {
    theta_ = theta_.cwiseMax(map_.lowerBounds());
    makeSingle(true);
    ceres::Solve(o, problem_.get(), &summary_);
    res_.iterations_single_shooting += iterationsOf(summary_);
  }
}

// The solve's last Jacobian, if it was taken at the optimum (the memo of the cost function):
// reused for the information matrix instead of another simulation.
void Estimation::keepJacobian() {
  const Eigen::MatrixXd* kept = single_->jacobianAt(theta_, x0_);
  J_ = kept ? *kept : Eigen::MatrixXd();
}

void Estimation::finalResiduals() {
  r_ = residualsOf(map_, log_, theta_, {0, N_ - 1}, {x0_}, options_.max_substep);
}

// ---- 3. single shooting ----
void Estimation::singleShooting() {
  x0_ = states_[0];
  // Which parameters does the log excite? Checked at the start of this stage, from the Jacobian
  // that its first iteration needs anyway (the memo keeps it for Ceres).
  makeSingle(nearBound(map_, theta_));
  // How much the simulated angles amplify a change of the initial state over the log (from the
  // same Jacobian): max_k |dq_k/dx0|_F / |dq_0/dx0|_F. It grows about linearly on a regular
  // motion (~10-100 over 10 s on the default arm) and exponentially on a chaotic one.
  {
    const Eigen::MatrixXd J0 = jacobianNow();
    if (J0.size() > 0) {
      const int rps = has_qd_ ? nx_ : n_;
      const double first = J0.block(0, nf_, n_, nx_).norm();
      for (int k = 0; k < N_; ++k)
        amplification_ =
            std::max(amplification_, J0.block(static_cast<Eigen::Index>(k) * rps, nf_, n_, nx_).norm());
      amplification_ = first > 0.0 ? amplification_ / first : std::numeric_limits<double>::infinity();
      const Identifiability pre =
          checkIdentifiability(map_.names(), informationOf(J0, 1.0), Eigen::MatrixXd(), options_);
      const Eigen::VectorXd nominal = map_.nominalTheta();
      bool any = false;
      for (int j = 0; j < nf_; ++j)
        if (!pre.excited[j]) {
          held_[j] = any = true;
          theta_[j] = nominal[j];
        }
      if (any) makeSingle(nearBound(map_, theta_));
    }
  }
  // Single shooting over the whole log cannot be trusted when the motion is too sensitive to its
  // start (chaotic, or fast and barely damped): beyond `max_amplification` the estimator's own
  // integration error (~1e-9 rad at 2 ms steps) grows past realistic noise levels, the basin of the
  // fit shrinks below any start, and the fit wanders off (on the chaotic test log, to a bound). The
  // multiple-shooting estimates are reported instead, without standard errors: its continuity
  // penalties make its covariance no honest error bar, and the single-shooting one is not
  // available.
  single_failed_ = ms_ok_ && !(amplification_ <= options_.max_amplification);
  if (!single_failed_) solveSingle(false);
  finalResiduals();
  keepJacobian();
  // The weights of this fit come from the multiple-shooting residuals. A common factor on every
  // weight does not move the optimum (the covariance is rescaled by s^2 below), but a changed
  // ratio of the angle and velocity weights does: when the final residuals move that ratio by
  // more than 30 %, polish once more (a few iterations). Smaller changes cost well under 1 % of
  // efficiency.
  // With the robust loss the noise level also sets Huber's threshold, so any change of it moves
  // the optimum: repeat until it settles (to 5 %; at most three more polishes).
  for (int round = 0; round < 4 && !single_failed_; ++round) {
    const double sq = sigma_q_, sqd = sigma_qd_;
    updateSigmas(r_);
    const bool moved =
        robust_ ? (std::abs(sigma_q_ / sq - 1.0) > 0.05 || (has_qd_ && std::abs(sigma_qd_ / sqd - 1.0) > 0.05))
                : (has_qd_ && std::abs((sigma_q_ / sigma_qd_) / (sq / sqd) - 1.0) > 0.3);
    if (!moved || round == 3) break;
    solveSingle(true);
    finalResiduals();
    keepJacobian();
  }
  if (single_failed_) {
    theta_ = theta_ms_;
    x0_ = states_[0];
    r_ = ms_residuals_;
    makeSingle(nearBound(map_, theta_));
    res_.warnings.push_back(
        "the log's motion is too sensitive to its initial state for one simulation of the whole " +
        fmt(log_.duration(), "%.3g") + " s (a change of the initial state grows " + fmt(amplification_, "%.2g") +
        "-fold: chaotic, or fast and barely damped), so the single-shooting fit was skipped: the estimates are "
        "those of multiple shooting over " + std::to_string(S_) + " segments and have no standard errors; fit "
        "shorter pieces of the log (a few seconds each) for them");
    summary_ = ceres::Solver::Summary();
  }
  res_.termination = single_failed_ ? std::string("multiple shooting only") : summary_.message;
  res_.converged = !single_failed_ && summary_.termination_type == ceres::CONVERGENCE;
  res_.iterations = res_.iterations_multiple_shooting + res_.iterations_single_shooting;
  res_.sigma_q = sigma_q_;
  res_.sigma_qd = sigma_qd_;
}

// ---- covariance and identifiability ----
void Estimation::covarianceAndIdentifiability() {
  const std::vector<double*> blocks = blocksOf(theta_, x0_.data(), map_);
  if (J_.size() == 0) J_ = jacobianNow();
  double cost = 0.0;
  {
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = blocks;
    problem_->Evaluate(eo, &cost, nullptr, nullptr, nullptr);  // answered by the memo
  }
  const bool scale_by_residuals = (res_.sigma_q_estimated || res_.sigma_qd_estimated) && !robust_;
  s2_ = scale_by_residuals ? 2.0 * cost / (m_ - p_) : 1.0;
  if (single_failed_) J_ = Eigen::MatrixXd();  // no information to trust (see above)
  F_ = J_.size() > 0 ? informationOf(J_, s2_) : Eigen::MatrixXd::Zero(nf_, nf_);
  Identifiability first = single_failed_
                              ? Identifiability{std::vector<bool>(static_cast<std::size_t>(nf_), true), {}, 0.0}
                              : checkIdentifiability(map_.names(), F_, Eigen::MatrixXd(), options_);
  if (!single_failed_) {
    // A parameter found unexcited only now (rare: the start check passed it) is held too, and
    // the fit redone once without it.
    bool newly = false;
    const Eigen::VectorXd nominal = map_.nominalTheta();
    for (int j = 0; j < nf_; ++j)
      if (!first.excited[j] && !held_[j]) {
        held_[j] = newly = true;
        theta_[j] = nominal[j];
      }
    if (newly) {
      makeSingle(nearBound(map_, theta_));
      solveSingle(false);
      finalResiduals();
      res_.termination = summary_.message;
      res_.converged = summary_.termination_type == ceres::CONVERGENCE;
      res_.iterations = res_.iterations_multiple_shooting + res_.iterations_single_shooting;
      J_ = jacobianNow();
      ceres::Problem::EvaluateOptions eo;
      eo.parameter_blocks = blocks;
      problem_->Evaluate(eo, &cost, nullptr, nullptr, nullptr);
      F_ = J_.size() > 0 ? informationOf(J_, s2_) : Eigen::MatrixXd::Zero(nf_, nf_);
      first = checkIdentifiability(map_.names(), F_, Eigen::MatrixXd(), options_);
    }
    for (int j = 0; j < nf_; ++j)
      if (held_[j]) first.excited[j] = false;
  }
  res_.excited = first.excited;
  res_.rms_residual = std::sqrt(r_.q.squaredNorm() / static_cast<double>(r_.q.size()));
  res_.rms_residual_qd = has_qd_ ? std::sqrt(r_.qd.squaredNorm() / static_cast<double>(r_.qd.size())) : 0.0;
  {
    // Reduced chi-square with the final noise levels (1 when they are estimated).
    double chi = r_.q.squaredNorm() / (sigma_q_ * sigma_q_);
    if (has_qd_) chi += r_.qd.squaredNorm() / (sigma_qd_ * sigma_qd_);
    res_.residual_variance = chi / (m_ - p_);
  }

  res_.joint_covariance = Eigen::MatrixXd::Constant(nf_ + nx_, nf_ + nx_, kNaN);
  const bool covariance_ok = !single_failed_ && (ceresCovariance(blocks, s2_) || scaledSvdCovariance(s2_));
  if (!covariance_ok && !single_failed_)
    res_.warnings.push_back("the covariance could not be computed (the information matrix is singular to working "
                            "precision): no standard errors are given");
  res_.covariance = res_.joint_covariance.topLeftCorner(nf_, nf_);
  res_.std = res_.covariance.diagonal().cwiseSqrt();
  res_.correlation = Eigen::MatrixXd::Constant(nf_, nf_, kNaN);
  for (int a = 0; a < nf_; ++a)
    for (int b = 0; b < nf_; ++b)
      if (covariance_ok && res_.excited[a] && res_.excited[b])
        res_.correlation(a, b) = a == b ? 1.0 : res_.covariance(a, b) / (res_.std[a] * res_.std[b]);
  const Identifiability second =
      single_failed_ ? Identifiability{} : checkIdentifiability(map_.names(), F_, res_.correlation, options_);
  res_.min_normalized_eigenvalue = second.min_normalized_eigenvalue;
  res_.warnings.insert(res_.warnings.end(), second.warnings.begin(), second.warnings.end());
}

// ceres::Covariance (dense SVD) at the optimum, parameters not excited held constant.
bool Estimation::ceresCovariance(const std::vector<double*>& blocks, double s2) {
  for (int j = 0; j < nf_; ++j)
    if (!res_.excited[j]) problem_->SetParameterBlockConstant(&theta_[j]);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.num_threads = std::max(1, options_.threads);
  ceres::Covariance covariance(co);
  const std::vector<const double*> cblocks(blocks.begin(), blocks.end());
  bool ok = false;
  if (covariance.Compute(cblocks, problem_.get())) {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(nf_ + nx_, nf_ + nx_);
    if (covariance.GetCovarianceMatrix(cblocks, C.data())) {
      Eigen::VectorXd d = Eigen::VectorXd::Ones(nf_ + nx_);
      d.head(nf_) = map_.scale();
      res_.joint_covariance = s2 * d.asDiagonal() * Eigen::MatrixXd(C) * d.asDiagonal();
      for (int j = 0; j < nf_; ++j)
        if (!res_.excited[j]) {
          res_.joint_covariance.row(j).setConstant(kNaN);
          res_.joint_covariance.col(j).setConstant(kNaN);
        }
      ok = true;
    }
  }
  for (int j = 0; j < nf_; ++j)
    if (!res_.excited[j]) problem_->SetParameterBlockVariable(&theta_[j]);
  return ok;
}

// Ceres refuses a Jacobian whose reciprocal condition number (of J^T J) is below 1e-14, which
// columns of very different scale reach without any identifiability problem: e.g. a log with
// exact (noise-free) velocities next to noisy angles weights one channel 1e6x the other. The
// same covariance, (J^T J)^-1 at the optimum, is then taken here with the columns of J scaled to
// unit norm first (Jacobi scaling, which removes that imbalance), by SVD, with the same test on
// the scaled singular values.
bool Estimation::scaledSvdCovariance(double s2) {
  if (J_.rows() == 0) return false;
  std::vector<int> cols;
  for (int j = 0; j < nf_; ++j)
    if (res_.excited[j]) cols.push_back(j);
  for (int i = 0; i < nx_; ++i) cols.push_back(nf_ + i);
  const int c = static_cast<int>(cols.size());
  Eigen::MatrixXd Js(J_.rows(), c);
  Eigen::VectorXd norms(c);
  for (int k = 0; k < c; ++k) {
    Js.col(k) = J_.col(cols[k]);
    norms[k] = Js.col(k).norm();
    if (norms[k] > 0.0) Js.col(k) /= norms[k];
  }
  if (!(norms.array() > 0.0).all() || !Js.allFinite()) return false;
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (!(sv.minCoeff() > 1e-7 * sv.maxCoeff())) return false;
  const Eigen::MatrixXd W = norms.cwiseInverse().asDiagonal() * svd.matrixV() * sv.cwiseInverse().asDiagonal();
  const Eigen::MatrixXd Cs = W * W.transpose();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(nf_ + nx_);
  d.head(nf_) = map_.scale();
  for (int a = 0; a < c; ++a)
    for (int b = 0; b < c; ++b) res_.joint_covariance(cols[a], cols[b]) = s2 * d[cols[a]] * Cs(a, b) * d[cols[b]];
  return true;
}

// ---- other warnings, and the residual diagnostics (diagnostics.hpp) ----
void Estimation::otherWarnings() {
  const Eigen::VectorXd lb = map_.lowerBounds();
  for (int j = 0; j < nf_; ++j)
    if (theta_[j] <= lb[j] * (1.0 + 1e-9) + 1e-15)
      res_.warnings.push_back(map_.names()[j] + " ended at its lower bound (" + fmt(map_.physical(lb)[j], "%.6g") +
                              "): the log asks for a non-physical value; its standard error is not meaningful");
  if (!res_.converged && !single_failed_)
    res_.warnings.push_back("the fit did not converge (" + summary_.message + "): the estimates are not final");
  // An estimated noise level at the scale of the estimator's own integration error (RK4 at 2 ms:
  // ~1e-8 rad over 10 s on the default arm) means the channel is noise-free (a simulated log):
  // the fit then explains it to that error, and the standard errors treat that error, which is
  // not random, as noise.
  constexpr double kNoiseFree = 1e-7;
  const bool clean_q = res_.sigma_q_estimated && sigma_q_ < kNoiseFree;
  const bool clean_qd = res_.sigma_qd_estimated && sigma_qd_ < kNoiseFree;
  {
    std::vector<std::string> clean;
    if (clean_q) clean.push_back("angles (" + fmt(sigma_q_) + " rad)");
    if (clean_qd) clean.push_back("velocities (" + fmt(sigma_qd_) + " rad/s)");
    if (!clean.empty())
      res_.warnings.push_back("the residuals of the logged " + joinNames(clean) +
                              " are at the level of the estimator's own integration error: the log looks "
                              "noise-free there (simulated?); the estimates are as exact as that, but the standard "
                              "errors, which treat that error as noise, are too small to mean much");
  }
  // The multiple-shooting fallback's residuals are not those of a maximum-likelihood fit.
  if (single_failed_) return;
  DiagnosticsInput in;
  in.t = &log_.t;
  in.measured_q = &log_.q;
  in.measured_qd = &log_.qd;
  in.residual_q = &r_.q;
  in.residual_qd = &r_.qd;
  in.sigma_q = sigma_q_;
  in.sigma_qd = sigma_qd_;
  in.sigma_q_given = !res_.sigma_q_estimated;
  in.sigma_qd_given = has_qd_ && !res_.sigma_qd_estimated;
  in.skip_q = clean_q;
  in.skip_qd = clean_qd;
  in.dof_fraction = 1.0 - static_cast<double>(p_) / m_;
  in.false_alarm_rate = options_.false_alarm_rate;
  in.clip = robust_ ? options_.huber_threshold : 0.0;
  res_.diagnostics = diagnoseResiduals(in);
  res_.warnings.insert(res_.warnings.end(), res_.diagnostics.warnings.begin(), res_.diagnostics.warnings.end());
}

// ---- results ----
void Estimation::fillResults() {
  res_.estimate = map_.physical(theta_);
  for (int j = 0; j < nf_; ++j)
    if (!res_.excited[j]) res_.std[j] = kNaN;
  res_.initial_state = x0_;
  res_.initial_state_std = res_.joint_covariance.bottomRightCorner(nx_, nx_).diagonal().cwiseSqrt();
  const Eigen::VectorXd pfull = map_.full(theta_);
  res_.densities = pfull.head(n_);
  res_.density_std = Eigen::VectorXd::Constant(n_, kNaN);
  res_.density_fitted.assign(static_cast<std::size_t>(n_), false);
  if (spec_.friction == FrictionFit::Shared) {
    res_.friction = Eigen::VectorXd::Constant(1, pfull[n_]);
  } else if (spec_.friction == FrictionFit::PerJoint) {
    res_.friction = pfull.tail(n_);
  } else {
    res_.friction =
        Eigen::Map<const Eigen::VectorXd>(model_.friction.data(), static_cast<Eigen::Index>(model_.friction.size()));
  }
  res_.friction_std = Eigen::VectorXd::Constant(res_.friction.size(), kNaN);
  res_.friction_fitted.assign(static_cast<std::size_t>(res_.friction.size()), false);
  int friction_index = 0;
  for (int j = 0; j < nf_; ++j) {
    if (map_.densityLink(j) >= 0) {
      res_.density_std[map_.densityLink(j)] = res_.std[j];
      res_.density_fitted[map_.densityLink(j)] = true;
    } else {
      res_.friction_std[friction_index] = res_.std[j];
      res_.friction_fitted[friction_index] = true;
      ++friction_index;
    }
  }
  res_.jacobian_evaluations += static_cast<int>(single_->simulations(true));
  res_.model = model_;
  for (int i = 0; i < n_; ++i) res_.model.links[i].density = res_.densities[i];
  res_.model.friction.assign(res_.friction.data(), res_.friction.data() + res_.friction.size());
  res_.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start_).count();
}

}  // namespace

FitResult identify(const dynamics::Model& model, const Log& log, const FitSpec& spec, const EstimatorOptions& options) {
  return Estimation(model, log, spec, options).run();
}

}  // namespace armopt::identification
