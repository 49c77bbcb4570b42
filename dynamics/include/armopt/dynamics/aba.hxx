#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

namespace armopt::dynamics {

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;

  // Pass 1, base to tip: link velocities, velocity-product accelerations, isolated inertias.
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    auto& R = data.R_in_parent[i];
    auto& p = data.o_in_parent[i];
    R = axisRotation<S>(l.axis, S(q[i]));
    p = l.a.template cast<S>() + R * l.b.template cast<S>();
    const Vec6 s = spatial::motionSubspace<S>(l.axis, l.b);
    const S qdi = S(qd[i]);
    Vec3& w = data.w[i];
    Vec3& v = data.v[i];
    if (i == 0) {
      w = s.template head<3>() * qdi;
      v = s.template tail<3>() * qdi;
      data.c[i].setZero();  // the base is fixed: v x vJ = 0 for the first link
    } else {
      w.noalias() = R.transpose() * data.w[i - 1];
      v.noalias() = R.transpose() * (data.v[i - 1] + data.w[i - 1].cross(p));
      // c = v_parent(in child) x vJ, with vJ = s qd (the joint's own motion adds nothing).
      const Vec3 wJ = s.template head<3>() * qdi;
      const Vec3 vJ = s.template tail<3>() * qdi;
      data.c[i].template head<3>() = w.cross(wJ);
      data.c[i].template tail<3>() = w.cross(vJ) + v.cross(wJ);
      w += wJ;
      v += vJ;
    }
    const S m = data.mass[i];
    const Vec3& J = data.inertia[i];
    auto& IA = data.IA[i];
    IA.setZero();
    IA.template topLeftCorner<3, 3>().diagonal() = J;
    IA.template bottomRightCorner<3, 3>().diagonal().setConstant(m);
    data.pA[i].template head<3>() = w.cross(J.cwiseProduct(w));
    data.pA[i].template tail<3>() = m * w.cross(v);
  }

  // Pass 2, tip to base: articulated inertias and bias forces.
  for (int i = n - 1; i >= 0; --i) {
    const Link& l = model.links[i];
    const Vec6 s = spatial::motionSubspace<S>(l.axis, l.b);
    auto& IA = data.IA[i];
    data.U[i].noalias() = IA * s;
    const S D = s.dot(data.U[i]);
    data.Dinv[i] = S(1) / D;
    data.uu[i] = S(u[i]) - data.friction[i] * S(qd[i]) - s.dot(data.pA[i]);
    if (i > 0) {
      const Vec6& Ui = data.U[i];
      IA.noalias() -= (Ui * data.Dinv[i]) * Ui.transpose();
      const Vec6 pa = data.pA[i] + IA * data.c[i] + Ui * (data.Dinv[i] * data.uu[i]);
      spatial::addInertiaToParent<S>(data.R_in_parent[i], data.o_in_parent[i], IA, data.IA[i - 1]);
      data.pA[i - 1] += spatial::forceToParent<S>(data.R_in_parent[i], data.o_in_parent[i], pa);
    }
  }

  // Pass 3, base to tip: accelerations. The base accelerates upward at g (gravity).
  Vec6 a0 = Vec6::Zero();
  a0[5] = S(model.gravity);
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    const Vec6 s = spatial::motionSubspace<S>(l.axis, l.b);
    const Vec6& ap = i == 0 ? a0 : data.acc[i - 1];
    Vec6 a = spatial::motionToChild<S>(data.R_in_parent[i], data.o_in_parent[i], ap) + data.c[i];
    data.qdd[i] = (data.uu[i] - data.U[i].dot(a)) * data.Dinv[i];
    a += s * data.qdd[i];
    data.acc[i] = a;
  }
  return data.qdd;
}

}  // namespace armopt::dynamics
