#include "shooting_cost.hpp"

#include <cmath>
#include <exception>

namespace armopt::identification::detail {

ShootingCost::ShootingCost(const ParameterMap& map, const Log& log, int first, int last, bool continuity,
                           const Weights& weights, double max_substep, dynamics::DerivativeMethod derivatives)
    : map_(&map),
      log_(&log),
      first_(first),
      last_(last),
      measured_(continuity ? last - first : last - first + 1),
      continuity_(continuity),
      w_(weights),
      nx_(2 * map.joints()),
      n_(map.joints()),
      nf_(map.nf()),
      rows_per_sample_(log.hasVelocities() ? 2 * map.joints() : map.joints()),
      ncols_(map.nf() + (continuity ? 4 : 2) * map.joints()),
      sim_(map, max_substep, derivatives) {
  for (int j = 0; j < nf_; ++j) mutable_parameter_block_sizes()->push_back(1);
  mutable_parameter_block_sizes()->push_back(nx_);
  if (continuity_) mutable_parameter_block_sizes()->push_back(nx_);
  set_num_residuals(measured_ * rows_per_sample_ + (continuity_ ? nx_ : 0));
  zj_ = zv_ = z_new_ = Eigen::VectorXd::Zero(ncols_);
  rj_ = rv_ = Eigen::VectorXd::Zero(num_residuals());
  J_ = Eigen::MatrixXd::Zero(num_residuals(), ncols_);
}

bool ShootingCost::compute(const Eigen::VectorXd& z, bool with_jacobian, Eigen::VectorXd& r_) const {
  const Eigen::VectorXd theta = z.head(nf_);
  const auto s = z.segment(nf_, nx_);
  sim_.setTheta(theta);
  if (with_jacobian) {
    sim_.simulate(*log_, first_, last_, s, X_, S_);
    ++sens_runs_;
  } else {
    sim_.simulate(*log_, first_, last_, s, X_);
    ++value_runs_;
  }
  if (!X_.allFinite()) return false;
  const int nc = nx_ + nf_;
  // Jacobian row r with respect to (theta, s) is `factor * (row of S)`, S's columns being (s, theta).
  auto writeRow = [&](int r, double factor, int k, int state_row) {
    if (!with_jacobian) return;
    const auto Sk = S_.middleCols(static_cast<Eigen::Index>(k) * nc, nc);
    J_.row(r).head(nf_) = factor * Sk.row(state_row).tail(nf_);
    J_.row(r).segment(nf_, nx_) = factor * Sk.row(state_row).head(nx_);
    if (continuity_) J_.row(r).tail(nx_).setZero();
  };
  int r = 0;
  for (int k = 0; k < measured_; ++k) {
    const int sample = first_ + k;
    for (int i = 0; i < rows_per_sample_; ++i, ++r) {
      const bool velocity = i >= n_;
      const int joint = velocity ? i - n_ : i;
      const double w = velocity ? w_.qd : w_.q;
      const double measured = velocity ? log_->qd(sample, joint) : log_->q(sample, joint);
      const double e = w * (measured - X_(i, k));  // measured minus simulated, weighted
      double factor = -w;
      if (w_.huber) {
        // Pseudo-residual with square rho(e^2) (ceres::HuberLoss), so the sum of squares is
        // exactly the robust cost; d/de = rho'(s) e / r~ (= 1 in the quadratic region).
        double rho[3];
        ceres::HuberLoss(*w_.huber).Evaluate(e * e, rho);
        const double rt = std::copysign(std::sqrt(rho[0]), e);
        r_[r] = rt;
        if (rt != 0.0) factor *= rho[1] * e / rt;
      } else {
        r_[r] = e;
      }
      writeRow(r, factor, k, i);
    }
  }
  if (continuity_) {
    const auto next = z.tail(nx_);
    const int k = last_ - first_;
    for (int i = 0; i < nx_; ++i, ++r) {
      const double w = i < n_ ? w_.continuity_q : w_.continuity_qd;
      r_[r] = w * (X_(i, k) - next[i]);
      writeRow(r, w, k, i);
      if (with_jacobian) J_(r, nf_ + nx_ + i) = -w;
    }
  }
  return r_.allFinite() && (!with_jacobian || J_.allFinite());
}

bool ShootingCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  try {
    for (int j = 0; j < nf_; ++j) z_new_[j] = parameters[j][0];
    z_new_.segment(nf_, nx_) = Eigen::Map<const Eigen::VectorXd>(parameters[nf_], nx_);
    if (continuity_) z_new_.tail(nx_) = Eigen::Map<const Eigen::VectorXd>(parameters[nf_ + 1], nx_);
    const bool want_jacobian = jacobians != nullptr;
    const Eigen::VectorXd* r = nullptr;
    if (has_j_ && z_new_ == zj_) {
      r = &rj_;
    } else if (!want_jacobian && has_v_ && z_new_ == zv_) {
      r = &rv_;
    } else if (want_jacobian) {
      has_j_ = false;
      zj_ = z_new_;
      if (!compute(zj_, true, rj_)) return false;
      has_j_ = true;
      r = &rj_;
    } else {
      has_v_ = false;
      zv_ = z_new_;
      if (!compute(zv_, false, rv_)) return false;
      has_v_ = true;
      r = &rv_;
    }
    Eigen::Map<Eigen::VectorXd>(residuals, num_residuals()) = *r;
    if (want_jacobian) {
      const int m = num_residuals();
      for (int j = 0; j < nf_; ++j)
        if (jacobians[j]) Eigen::Map<Eigen::VectorXd>(jacobians[j], m) = J_.col(j);
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
      if (jacobians[nf_]) Eigen::Map<RowMajor>(jacobians[nf_], m, nx_) = J_.middleCols(nf_, nx_);
      if (continuity_ && jacobians[nf_ + 1]) Eigen::Map<RowMajor>(jacobians[nf_ + 1], m, nx_) = J_.rightCols(nx_);
    }
    return true;
  } catch (const std::exception&) {
    return false;  // e.g. a singular mass matrix at absurd parameters: Ceres shrinks the step
  }
}

const Eigen::MatrixXd* ShootingCost::jacobianAt(const Eigen::VectorXd& theta, const Eigen::VectorXd& s) const {
  if (!has_j_ || theta.size() != nf_ || s.size() != nx_) return nullptr;
  if (zj_.head(nf_) != theta || zj_.segment(nf_, nx_) != s) return nullptr;
  return &J_;
}

}  // namespace armopt::identification::detail
