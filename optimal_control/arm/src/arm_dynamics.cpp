#include "armopt/arm_optimal_control/arm_dynamics.hpp"

#include <algorithm>

#include <Eigen/Cholesky>
#include <ceres/jet.h>

#include "armopt/core/differences.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_second_order.hpp"

namespace armopt::arm_optimal_control {

namespace {
constexpr int kHessianLanes = 6;  // (q, qd) of the 3-link arm in one pass
}  // namespace
using HessianJet = ceres::Jet<double, kHessianLanes>;

struct ArmDynamics::Workspace {
  dynamics::Data data;
  dynamics::DataTpl<HessianJet> jet;
  Eigen::Matrix<HessianJet, Eigen::Dynamic, 1> yj, aj;
  Eigen::MatrixXd M, Mp, W, Z;
  Eigen::LLT<Eigen::MatrixXd> llt;
  Eigen::VectorXd a, mu, gp, gm;
  explicit Workspace(const dynamics::Model& m)
      : data(m), jet(m), yj(2 * m.nq()), aj(m.nq()), M(m.nq(), m.nq()), Mp(m.nq(), m.nq()),
        W(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())), Z(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())),
        llt(m.nq()), a(m.nq()), mu(m.nq()), gp(3 * m.nq()), gm(3 * m.nq()) {}
};

ArmDynamics::ArmDynamics(const dynamics::Model& model, dynamics::DerivativeMethod method)
    : model_(&model), nq_(model.nq()), step_(model, dynamics::StepOptions{method, dynamics::DynamicsPath::Reduced, false}),
      ws_(std::make_unique<Workspace>(model)) {
  const int nx = 2 * nq_;
  xp_ = fp_ = Eigen::VectorXd::Zero(nx);
  Ap_ = Eigen::MatrixXd::Zero(nx, nx);
  Bp_ = Eigen::MatrixXd::Zero(nx, nq_);
}

ArmDynamics::~ArmDynamics() = default;

void ArmDynamics::eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot) const {
  ++counters_.eval;
  step_.dynamics(x, u, xdot);
}

void ArmDynamics::jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot,
                           oc::MatrixRef A, oc::MatrixRef B) const {
  ++counters_.jacobian;
  step_.jacobian(x, u, xdot, A, B);
}

void ArmDynamics::hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                          const oc::ConstVectorRef& lambda, oc::MatrixRef H) const {
  ++counters_.hessian;
  const int n = nq_, nx = 2 * n;
  H.setZero();
  const auto lq = lambda.tail(n);  // multipliers of the qdd rows; the qd rows of f are linear
  if (lq.cwiseAbs().maxCoeff() == 0.0) return;
  auto& w = *ws_;
  // qdd and its exact first derivatives (the Z of the header's formula).
  step_.jacobian(x, u, fp_, Ap_, Bp_);
  w.a = fp_.tail(n);
  // mu = M(q)^-1 lambda_qdd.
  dynamics::massMatrix(*model_, w.data, x.head(n), w.M);
  w.llt.compute(w.M);
  w.mu = w.llt.solve(lq);
  if (hessianIsExact()) {
    // W = Hessian of g(q, qd, a) = mu' tau_ID(q, qd, a) in y = (q, qd, a), exactly.
    dynamics::inverseDynamicsHessian(*model_, w.data, x, w.a, w.mu, w.W);
  } else {
    // The same W by central differences of g's exact gradient in the q and qd coordinates; g is
    // linear in a, so the a-a block is zero.
    w.W.setZero();
    xp_ = x;
    for (int i = 0; i < nx; ++i) {
      const double step = core::differenceStep(x(i));
      xp_(i) = x(i) + step;
      gradientG(xp_, w.gp);
      xp_(i) = x(i) - step;
      gradientG(xp_, w.gm);
      const double h2 = (x(i) + step) - (x(i) - step);
      xp_(i) = x(i);
      w.W.col(i) = (w.gp - w.gm) / h2;
    }
    // Symmetrize the (q, qd) block, mirror the a rows into the a columns.
    const Eigen::MatrixXd Wyy = 0.5 * (w.W.topLeftCorner(nx, nx) + w.W.topLeftCorner(nx, nx).transpose());
    w.W.topLeftCorner(nx, nx) = Wyy;
    w.W.topRightCorner(nx, n) = w.W.bottomLeftCorner(n, nx).transpose();
  }
  // Z = d(q, qd, a)/d(x, u): [I 0; qdd_x qdd_u].
  w.Z.setZero();
  w.Z.topLeftCorner(nx, nx).setIdentity();
  w.Z.bottomLeftCorner(n, nx) = Ap_.bottomRows(n);
  w.Z.bottomRightCorner(n, n) = Bp_.bottomRows(n);
  H.noalias() = -(w.Z.transpose() * w.W * w.Z);
  if (!hessianIsExact()) {
    // The u-x block is d(lambda' qdd_u)/dx = d mu/dx with mu(q) = M(q)^-1 lambda_qdd: differences
    // of mu itself keep their error relative to |mu| (through Z it would be amplified by |M^-1|).
    H.bottomLeftCorner(n, nx).setZero();
    for (int i = 0; i < n; ++i) {
      const double step = core::differenceStep(x(i));
      xp_ = x;
      xp_(i) = x(i) + step;
      dynamics::massMatrix(*model_, w.data, xp_.head(n), w.Mp);
      w.gp.head(n) = w.Mp.llt().solve(lq);
      xp_(i) = x(i) - step;
      dynamics::massMatrix(*model_, w.data, xp_.head(n), w.Mp);
      w.gm.head(n) = w.Mp.llt().solve(lq);
      H.bottomLeftCorner(n, nx).col(i) = (w.gp.head(n) - w.gm.head(n)) / ((x(i) + step) - (x(i) - step));
    }
    H.topRightCorner(nx, n) = H.bottomLeftCorner(n, nx).transpose();
  }
  // Symmetric up to rounding: make it exactly so. Exact structure: qdd is affine in u.
  for (Eigen::Index r = 0; r < H.rows(); ++r)
    for (Eigen::Index c = 0; c < r; ++c) H(r, c) = H(c, r) = 0.5 * (H(r, c) + H(c, r));
  H.bottomRightCorner(n, n).setZero();
}

// grad = d/d(q, qd, a) of mu' tau_ID(q, qd, a) at a = ws_->a, mu = ws_->mu: the (q, qd) part by
// Jets through the RNEA, the a part = M(q) mu.
void ArmDynamics::gradientG(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const {
  const int n = nq_, nx = 2 * n;
  auto& w = *ws_;
  for (int c0 = 0; c0 < nx; c0 += kHessianLanes) {
    const int lanes = std::min(kHessianLanes, nx - c0);
    for (int k = 0; k < nx; ++k) {
      HessianJet v(x(k));
      const int l = k - c0;
      if (l >= 0 && l < lanes) v.v[l] = 1.0;
      w.yj[k] = v;
    }
    for (int k = 0; k < n; ++k) w.aj[k] = HessianJet(w.a(k));
    dynamics::inverseDynamics(*model_, w.jet, w.yj.head(n), w.yj.tail(n), w.aj);
    for (int l = 0; l < lanes; ++l) {
      double s = 0.0;
      for (int r = 0; r < n; ++r) s += w.mu(r) * w.jet.tau[r].v[l];
      grad(c0 + l) = s;
    }
  }
  dynamics::massMatrix(*model_, w.data, x.head(n), w.Mp);
  grad.tail(n).noalias() = w.Mp * w.mu;
}

bool ArmDynamics::hessianIsExact() const { return nq_ <= dynamics::kSecondOrderMaxLinks && !force_difference_hessian_; }

oc::BoolMatrix ArmDynamics::jacobianPattern() const {
  const int n = nq_, nx = 2 * n;
  oc::BoolMatrix p = oc::BoolMatrix::Constant(nx, nx + n, false);
  for (int i = 0; i < n; ++i) p(i, n + i) = true;
  p.bottomRows(n).setConstant(true);
  return p;
}
}  // namespace armopt::arm_optimal_control
