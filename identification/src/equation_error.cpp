#include "armopt/identification/equation_error.hpp"

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/identification/local_polynomial.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace armopt::identification {

SmoothedLog smoothLog(const Log& log, const SmoothingOptions& options) {
  const int N = log.samples(), n = log.joints();
  const int d = options.degree;
  if (d < 2) throw std::invalid_argument("smoothLog: the polynomial degree must be >= 2 (for qdd)");
  if (N < d + 1)
    throw std::invalid_argument(log.source + ": " + std::to_string(N) + " samples are too few for the first estimate (need " +
                                std::to_string(d + 1) + ")");
  // Half window in samples from the median interval.
  std::vector<double> dts(static_cast<std::size_t>(N - 1));
  for (int k = 0; k + 1 < N; ++k) dts[k] = log.t[k + 1] - log.t[k];
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  const double dt_median = dts[dts.size() / 2];
  int w = static_cast<int>(std::lround(options.half_window / dt_median));
  w = std::max(w, d / 2 + 1);
  const int width = std::min(2 * w + 1, N);

  SmoothedLog s;
  s.half_window_samples = w;
  s.q.resize(N, n);
  s.qd.resize(N, n);
  s.qdd.resize(N, n);
  s.u.resize(N, n);
  const bool has_qd = log.hasVelocities();
  double ssr_q = 0.0, ssr_qd = 0.0, dof = 0.0;
  std::vector<double> abs_q, abs_qd;  // |residual| / sqrt(1 - leverage), for the MAD
  abs_q.reserve(static_cast<std::size_t>(N) * n);
  if (has_qd) abs_qd.reserve(static_cast<std::size_t>(N) * n);
  // Two fits per sample: the angles at the sample times, and the held torques at their intervals'
  // midpoints (the torque of row r acts on [t_r, t_(r+1))).
  LocalPolynomialFit fit(d, 2, width), fit_u(d, 0, width);
  Eigen::VectorXd x(width), xu(width);
  Eigen::RowVectorXd rq(n), rqd(n);
  for (int k = 0; k < N; ++k) {
    const int a = windowStart(k, width, N);
    const double tk = log.t[k];
    const double tau = std::max(log.t[a + width - 1] - log.t[a], 1e-12) / 2.0;
    for (int r = 0; r < width; ++r) {
      x[r] = (log.t[a + r] - tk) / tau;
      const double t_next = a + r + 1 < N ? log.t[a + r + 1] : log.t[a + r] + dt_median;
      xu[r] = (0.5 * (log.t[a + r] + t_next) - tk) / tau;
    }
    const Eigen::MatrixXd& P = fit.weights(x);
    const auto qw = log.q.middleRows(a, width);
    s.q.row(k).noalias() = P.row(0) * qw;
    s.qdd.row(k).noalias() = (2.0 / (tau * tau)) * (P.row(2) * qw);
    if (has_qd)
      s.qd.row(k).noalias() = P.row(0) * log.qd.middleRows(a, width);
    else
      s.qd.row(k).noalias() = (1.0 / tau) * (P.row(1) * qw);
    s.u.row(k).noalias() = fit_u.weights(xu).row(0) * log.u.middleRows(a, width);
    // Residual at the fit's own sample, where x = 0: the fitted value is row 0's, and the
    // leverage (the hat matrix's diagonal entry) is row 0's weight on that sample.
    const double lev = std::max(1.0 - P(0, k - a), 1e-3);
    const double root = std::sqrt(lev);
    rq = log.q.row(k) - s.q.row(k);
    ssr_q += rq.squaredNorm();
    for (int i = 0; i < n; ++i) abs_q.push_back(std::abs(rq[i]) / root);
    if (has_qd) {
      rqd = log.qd.row(k) - s.qd.row(k);
      ssr_qd += rqd.squaredNorm();
      for (int i = 0; i < n; ++i) abs_qd.push_back(std::abs(rqd[i]) / root);
    }
    dof += lev;
  }
  s.sigma_q = std::sqrt(ssr_q / (dof * n));
  s.sigma_qd = has_qd ? std::sqrt(ssr_qd / (dof * n)) : 0.0;
  auto mad = [](std::vector<double>& v) {
    if (v.empty()) return 0.0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return 1.4826 * *mid;  // the residuals have median ~0: |r| needs no centring
  };
  s.sigma_q_robust = mad(abs_q);
  s.sigma_qd_robust = mad(abs_qd);
  return s;
}

namespace {

void regressorWith(const dynamics::Model& model, dynamics::Data& data, bool friction_per_joint,
                   const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& qd,
                   const Eigen::Ref<const Eigen::VectorXd>& qdd, Eigen::MatrixXd& Y) {
  const int n = model.nq();
  const int nk = friction_per_joint ? n : 1;
  Y.resize(n, n + nk);
  Eigen::VectorXd rho = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd k0 = Eigen::VectorXd::Zero(nk);
  for (int j = 0; j < n; ++j) {
    rho.setZero();
    rho[j] = 1.0;
    dynamics::setParameters(model, data, rho, k0);
    Y.col(j) = dynamics::inverseDynamics(model, data, q, qd, qdd);
  }
  if (friction_per_joint) {
    Y.rightCols(n) = qd.asDiagonal();
  } else {
    Y.col(n) = qd;
  }
}

}  // namespace

void regressor(const dynamics::Model& model, bool friction_per_joint, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::MatrixXd& Y) {
  dynamics::Data data(model);
  regressorWith(model, data, friction_per_joint, q, qd, qdd, Y);
}

EquationErrorResult equationError(const ParameterMap& map, const Log& log, const SmoothedLog& s) {
  const dynamics::Model& model = map.model();
  const int N = log.samples(), n = log.joints(), nf = map.nf();
  // Skip the samples whose windows are cut by the ends of the log (one-sided fits are the least
  // accurate) when enough remain.
  int k0 = s.half_window_samples, k1 = N - s.half_window_samples;
  if ((k1 - k0) * n < 4 * std::max(nf, 1)) {
    k0 = 0;
    k1 = N;
  }
  const int rows = (k1 - k0) * n;
  const Eigen::VectorXd p_fixed = map.full(Eigen::VectorXd::Zero(nf));
  const Eigen::MatrixXd& G = map.jacobian();
  Eigen::MatrixXd A(rows, nf);
  Eigen::VectorXd b(rows);
  Eigen::MatrixXd Y;
  dynamics::Data data(model);
  for (int k = k0; k < k1; ++k) {
    regressorWith(model, data, map.stepFrictionPerJoint(), s.q.row(k).transpose(), s.qd.row(k).transpose(),
              s.qdd.row(k).transpose(), Y);
    const int r = (k - k0) * n;
    A.middleRows(r, n) = Y * G;
    b.segment(r, n) = s.u.row(k).transpose() - Y * p_fixed;
  }
  EquationErrorResult res;
  const Eigen::VectorXd theta_nominal = map.nominalTheta();
  // Minimum-norm change from the model's values; directions below 1e-8 of the largest singular
  // value count as undetermined and keep the model's value.
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  cod.setThreshold(1e-8);
  cod.compute(A);
  res.rank = static_cast<int>(cod.rank());
  res.theta = theta_nominal + cod.solve(b - A * theta_nominal);
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < nf; ++j) {
    const bool undetermined = A.col(j).norm() <= 1e-8 * std::max(A.norm(), 1e-300);
    // A non-physical or absurd value (noise on an unexcited parameter) is no start either.
    const bool bad = !std::isfinite(res.theta[j]) || res.theta[j] <= std::max(10.0 * lb[j], 1e-2 * theta_nominal[j]) ||
                     res.theta[j] > 100.0 * std::max(theta_nominal[j], 1.0);
    if (undetermined || bad) {
      res.theta[j] = theta_nominal[j];
      res.reset.push_back(map.names()[j]);
    }
  }
  res.rms_torque_residual = std::sqrt((b - A * res.theta).squaredNorm() / std::max(rows, 1));
  return res;
}

}  // namespace armopt::identification
