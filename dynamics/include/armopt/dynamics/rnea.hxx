#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

namespace armopt::dynamics {

template <class S, class VecQ, class VecV, class VecA>
const typename DataTpl<S>::VecX& inverseDynamics(const Model& model, DataTpl<S>& data,
                                                 const Eigen::MatrixBase<VecQ>& q,
                                                 const Eigen::MatrixBase<VecV>& qd,
                                                 const Eigen::MatrixBase<VecA>& qdd) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;
  Vec6 a0 = Vec6::Zero();
  a0[5] = S(model.gravity);
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    auto& R = data.R_in_parent[i];
    auto& p = data.o_in_parent[i];
    R = axisRotation<S>(l.axis, S(q[i]));
    p = l.a.template cast<S>() + R * l.b.template cast<S>();
    const Vec6 s = spatial::motionSubspace<S>(l.axis, l.b);
    const S qdi = S(qd[i]);
    const Vec3 wJ = s.template head<3>() * qdi;
    const Vec3 vJ = s.template tail<3>() * qdi;
    Vec3& w = data.w[i];
    Vec3& v = data.v[i];
    Vec6& a = data.acc[i];
    if (i == 0) {
      w = wJ;
      v = vJ;
      a = spatial::motionToChild<S>(R, p, a0) + s * S(qdd[i]);
    } else {
      w.noalias() = R.transpose() * data.w[i - 1];
      v.noalias() = R.transpose() * (data.v[i - 1] + data.w[i - 1].cross(p));
      a = spatial::motionToChild<S>(R, p, data.acc[i - 1]) + s * S(qdd[i]);
      a.template head<3>() += w.cross(wJ);
      a.template tail<3>() += w.cross(vJ) + v.cross(wJ);
      w += wJ;
      v += vJ;
    }
    const S m = data.mass[i];
    const Vec3& J = data.inertia[i];
    Vec6& f = data.force[i];
    f.template head<3>() = J.cwiseProduct(a.template head<3>()) + w.cross(J.cwiseProduct(w));
    f.template tail<3>() = m * (a.template tail<3>() + w.cross(v));
  }
  for (int i = n - 1; i >= 0; --i) {
    const Link& l = model.links[i];
    const Vec6 s = spatial::motionSubspace<S>(l.axis, l.b);
    data.tau[i] = s.dot(data.force[i]) + data.friction[i] * S(qd[i]);
    if (i > 0) data.force[i - 1] += spatial::forceToParent<S>(data.R_in_parent[i], data.o_in_parent[i], data.force[i]);
  }
  return data.tau;
}

template <class S>
void jointReactions(const Model& model, DataTpl<S>& data) {
  using Vec3 = typename DataTpl<S>::Vec3;
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    const auto& R = data.R_in_parent[i];
    const Vec3 n_O = data.force[i].template head<3>();
    const Vec3 F = data.force[i].template tail<3>();
    // The pin relative to link i's centre, in frame i: R^T (pin - a) - b, and pin - a lies on the
    // axis, which R leaves unchanged.
    const Vec3 pin_in_i = (l.pin - l.a - l.b).template cast<S>();
    const Vec3 n_P = n_O - pin_in_i.cross(F);
    data.f[i].noalias() = R * F;
    const Vec3 tau = R * n_P;
    data.r[i].noalias() = reactionBasis(l.axis).transpose().template cast<S>() * tau;
  }
}

template <class S, class VecQ>
void massMatrix(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& M) {
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;
  M.resize(n, n);
  forwardKinematics(model, data, q);
  // Composite inertias, tip to base, in each link's CoM frame.
  for (int i = 0; i < n; ++i) {
    data.IA[i].setZero();
    data.IA[i].template topLeftCorner<3, 3>().diagonal() = data.inertia[i];
    data.IA[i].template bottomRightCorner<3, 3>().diagonal().setConstant(data.mass[i]);
  }
  for (int i = n - 1; i > 0; --i)
    spatial::addInertiaToParent<S>(data.R_in_parent[i], data.o_in_parent[i], data.IA[i], data.IA[i - 1]);
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    Vec6 F = data.IA[i] * spatial::motionSubspace<S>(l.axis, l.b);
    M(i, i) = spatial::motionSubspace<S>(l.axis, l.b).dot(F);
    for (int j = i; j > 0; --j) {
      F = spatial::forceToParent<S>(data.R_in_parent[j], data.o_in_parent[j], F);
      const Link& lj = model.links[j - 1];
      M(i, j - 1) = M(j - 1, i) = spatial::motionSubspace<S>(lj.axis, lj.b).dot(F);
    }
  }
}

template <class S, class VecQ, class VecV>
S kineticEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                const Eigen::MatrixBase<VecV>& qd) {
  forwardKinematics(model, data, q, qd);
  S T(0);
  for (int i = 0; i < data.n; ++i)
    T += S(0.5) * (data.mass[i] * data.v[i].squaredNorm() + data.w[i].dot(data.inertia[i].cwiseProduct(data.w[i])));
  return T;
}

template <class S, class VecQ>
S potentialEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  forwardKinematics(model, data, q);
  S V(0);
  for (int i = 0; i < data.n; ++i) V += data.mass[i] * S(model.gravity) * data.o_in0[i].z();
  return V;
}

}  // namespace armopt::dynamics
