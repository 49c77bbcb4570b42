// The fit's last stages (estimation.hpp): covariance and identifiability, warnings, results.
#include "estimation.hpp"

#include <ceres/covariance.h>

#include <Eigen/Dense>

#include <numeric>
#include <stdexcept>

namespace armopt::identification::detail {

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
    res_.warnings.emplace_back("the covariance could not be computed (the information matrix is singular to working "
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
  // Jacobi (one-sided, after a column-pivoting QR of the tall J): accurate to the small singular
  // values this test is about, and J has only as many columns as parameters.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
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
      res_.warnings.push_back(map_.names()[j] + " ended at its lower bound (" + core::shortNumber(map_.physical(lb)[j], 6) +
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
    if (clean_q) clean.push_back("angles (" + core::shortNumber(sigma_q_, 3) + " rad)");
    if (clean_qd) clean.push_back("velocities (" + core::shortNumber(sigma_qd_, 3) + " rad/s)");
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

}  // namespace armopt::identification::detail
