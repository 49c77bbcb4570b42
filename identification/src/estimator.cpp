// identify() and the public helpers of estimator.hpp; the fit's first stages (estimation.hpp).
#include "estimation.hpp"

#include <Eigen/Dense>

#include <numeric>
#include <stdexcept>

namespace armopt::identification {

using detail::joinNames;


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
                            (std::isfinite(rel) ? core::shortNumber(100.0 * rel, 3) + " %" : std::string("unbounded")) +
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
                            " (eigenvalue " + core::shortNumber(std::max(lambda, 0.0), 3) +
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
                                 core::fixedNumber(rho, 4) + ")";
        if (named) {
          // Already named by its eigenvalue: add the correlation to that warning.
          for (auto& w : id.warnings)
            if (w.rfind("the log barely separates " + names[a] + " and " + names[b] + " ", 0) == 0)
              w += "; correlation " + core::fixedNumber(rho, 4);
        } else {
          id.warnings.push_back(text);
        }
      }
  }
  return id;
}

namespace detail {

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
        core::shortNumber(log_.duration(), 3) + " s (a change of the initial state grows " + core::shortNumber(amplification_, 2) +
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

}  // namespace detail


FitResult identify(const dynamics::Model& model, const Log& log, const FitSpec& spec, const EstimatorOptions& options) {
  return detail::Estimation(model, log, spec, options).run();
}

}  // namespace armopt::identification
