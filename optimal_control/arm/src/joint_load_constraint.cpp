#include "armopt/arm_optimal_control/joint_load_constraint.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <ceres/jet.h>

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/optimal_control/replay.hpp"

namespace armopt::arm_optimal_control {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

namespace {
constexpr int kLoadLanes = 9;  // one Jet pass for the 3-link arm's (q, qd, u)
using LoadJet = ceres::Jet<double, kLoadLanes>;
}  // namespace

struct JointLoadConstraint::Workspace {
  dynamics::Data data;
  dynamics::DataTpl<LoadJet> jet;
  Eigen::Matrix<LoadJet, Eigen::Dynamic, 1> q, qd, u;
  // Second derivatives: qdd and its derivatives, and its Hessian, through the arm's dynamics.
  ArmDynamics dynamics;
  Eigen::VectorXd xdot, a, dG_da, lambda_dyn;
  Eigen::MatrixXd A, B, W, Z, Hq, Gy;
  explicit Workspace(const dynamics::Model& m)
      : data(m), jet(m), q(m.nq()), qd(m.nq()), u(m.nq()), dynamics(m), xdot(2 * m.nq()), a(m.nq()),
        dG_da(m.nq()), lambda_dyn(Eigen::VectorXd::Zero(2 * m.nq())), A(2 * m.nq(), 2 * m.nq()),
        B(2 * m.nq(), m.nq()), Z(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())), Hq(3 * m.nq(), 3 * m.nq()) {}
};

bool JointLoadConstraint::hessianIsExact() const { return model_->nq() <= dynamics::kSecondOrderMaxLinks; }

void JointLoadConstraint::hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                                  const oc::ConstVectorRef& lambda, oc::MatrixRef H) const {
  if (!hessianIsExact()) {
    oc::PathConstraint::hessian(x, u, lambda, H);  // central differences of the exact Jacobian
    return;
  }
  const int n = model_->nq(), nx = 2 * n;
  auto& w = *ws_;
  // g(z) = G(q, qd, qdd(z)):  H = Z' W Z + sum_k dG/da_k d2 qdd_k/dz2, Z = d(q, qd, a)/d(x, u).
  w.dynamics.jacobian(x, u, w.xdot, w.A, w.B);
  w.a = w.xdot.tail(n);
  dynamics::squaredLoadHessian(*model_, w.data, squared_, x, w.a, lambda, w.W, w.dG_da);
  w.Z.setZero();
  w.Z.topLeftCorner(nx, nx).setIdentity();
  w.Z.bottomLeftCorner(n, nx) = w.A.bottomRows(n);
  w.Z.bottomRightCorner(n, n) = w.B.bottomRows(n);
  H.noalias() = w.Z.transpose() * w.W * w.Z;
  w.lambda_dyn.tail(n) = w.dG_da;
  w.dynamics.hessian(x, u, w.lambda_dyn, w.Hq);
  H += w.Hq;
  for (Eigen::Index r = 0; r < H.rows(); ++r)
    for (Eigen::Index c = 0; c < r; ++c) H(r, c) = H(c, r) = 0.5 * (H(r, c) + H(c, r));
}

JointLoadConstraint::JointLoadConstraint(const dynamics::Model& model, const Eigen::VectorXd& force_limit,
                                         const Eigen::VectorXd& torque_limit)
    : model_(&model) {
  const int n = model.nq();
  if (force_limit.size() != n || torque_limit.size() != n)
    throw std::invalid_argument("JointLoadConstraint: one force and one torque limit per joint (+inf = none)");
  for (int i = 0; i < n; ++i) {
    if (!(force_limit(i) > 0.0) || !(torque_limit(i) > 0.0))
      throw std::invalid_argument("JointLoadConstraint: limits must be positive (joint " + std::to_string(i + 1) + ")");
    if (std::isfinite(force_limit(i))) rows_.push_back({i, false, force_limit(i)});
  }
  for (int i = 0; i < n; ++i)
    if (std::isfinite(torque_limit(i))) rows_.push_back({i, true, torque_limit(i)});
  for (const Row& r : rows_) squared_.push_back({r.joint, r.torque, 1.0 / (r.limit * r.limit)});
  ws_ = std::make_unique<Workspace>(model);
}

JointLoadConstraint::~JointLoadConstraint() = default;

void JointLoadConstraint::bounds(oc::VectorRef lower, oc::VectorRef upper) const {
  lower.setConstant(-kInf);
  upper.setOnes();
}

void JointLoadConstraint::eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g) const {
  const int n = model_->nq();
  auto& d = ws_->data;
  dynamics::constraintDynamics(*model_, d, x.head(n), x.tail(n), u);
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const Row& row = rows_[r];
    const double v = row.torque ? d.r[static_cast<std::size_t>(row.joint)].squaredNorm()
                                : d.f[static_cast<std::size_t>(row.joint)].squaredNorm();
    g(static_cast<Eigen::Index>(r)) = v / (row.limit * row.limit);
  }
}

void JointLoadConstraint::jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g,
                                   oc::MatrixRef Gx, oc::MatrixRef Gu) const {
  const int n = model_->nq(), nx = 2 * n, nz = 3 * n;
  auto& w = *ws_;
  if (n <= dynamics::kSecondOrderMaxLinks) {
    // The values from constraintDynamics; the derivatives through the RNEA route (the same loads
    // at a = qdd): dg/dz = dG/dy E + dG/da qdd_z, first-order forward differentiation.
    eval(x, u, g);
    w.dynamics.jacobian(x, u, w.xdot, w.A, w.B);
    w.a = w.xdot.tail(n);
    dynamics::squaredLoadGradient(*model_, w.data, squared_, x, w.a, w.Gy);
    const auto Ga = w.Gy.rightCols(n);
    Gx = w.Gy.leftCols(nx);
    Gx.noalias() += Ga * w.A.bottomRows(n);
    Gu.noalias() = Ga * w.B.bottomRows(n);
    return;
  }
  for (int c0 = 0; c0 < nz; c0 += kLoadLanes) {
    const int lanes = std::min(kLoadLanes, nz - c0);
    auto seed = [&](int index, double value) {
      LoadJet v(value);
      const int l = index - c0;
      if (l >= 0 && l < lanes) v.v[l] = 1.0;
      return v;
    };
    for (int k = 0; k < n; ++k) {
      w.q[k] = seed(k, x(k));
      w.qd[k] = seed(n + k, x(n + k));
      w.u[k] = seed(nx + k, u(k));
    }
    dynamics::constraintDynamics(*model_, w.jet, w.q, w.qd, w.u);
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      const Row& row = rows_[r];
      const std::size_t j = static_cast<std::size_t>(row.joint);
      LoadJet v(0.0);
      if (row.torque)
        for (int c = 0; c < 2; ++c) v += w.jet.r[j][c] * w.jet.r[j][c];
      else
        for (int c = 0; c < 3; ++c) v += w.jet.f[j][c] * w.jet.f[j][c];
      v *= 1.0 / (row.limit * row.limit);
      const auto ri = static_cast<Eigen::Index>(r);
      g(ri) = v.a;
      for (int l = 0; l < lanes; ++l) {
        const int col = c0 + l;
        if (col < nx)
          Gx(ri, col) = v.v[l];
        else
          Gu(ri, col - nx) = v.v[l];
      }
    }
  }
}

void JointLoadConstraint::loadNorms(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                                    Eigen::VectorXd& force, Eigen::VectorXd& torque) const {
  const int n = model_->nq();
  auto& d = ws_->data;
  dynamics::constraintDynamics(*model_, d, x.head(n), x.tail(n), u);
  force.resize(n);
  torque.resize(n);
  for (int i = 0; i < n; ++i) {
    force(i) = d.f[static_cast<std::size_t>(i)].norm();
    torque(i) = d.r[static_cast<std::size_t>(i)].norm();
  }
}

PeakLoads replayedPeakLoads(const oc::Transcription& tr, const Eigen::VectorXd& z, const JointLoadConstraint& probe,
                            int samples_per_interval, double rtol) {
  if (samples_per_interval < 1) throw std::invalid_argument("replayedPeakLoads: samples_per_interval must be >= 1");
  const int n = tr.nu();
  PeakLoads peak{Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
  Eigen::VectorXd fn(n), rn(n);
  const auto observe = [&](double, const Eigen::VectorXd& x, const Eigen::VectorXd& u) {
    probe.loadNorms(x, u, fn, rn);
    peak.force = peak.force.cwiseMax(fn);
    peak.torque = peak.torque.cwiseMax(rn);
  };
  for (int k = 0; k < tr.intervals(); ++k) {
    if (!oc::sampleInterval(tr, z, k, samples_per_interval, observe, rtol)) {
      peak.force.setConstant(kInf);
      peak.torque.setConstant(kInf);
      return peak;
    }
  }
  // A non-finite state gives NaN norms, which cwiseMax may drop: say so as +inf.
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(peak.force(i))) peak.force(i) = kInf;
    if (!std::isfinite(peak.torque(i))) peak.torque(i) = kInf;
  }
  return peak;
}

}  // namespace armopt::arm_optimal_control
