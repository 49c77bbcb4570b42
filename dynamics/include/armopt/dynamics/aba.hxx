#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

namespace armopt::dynamics::generic {

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;

  // Pass 1, base to tip: placements, world motion subspaces S_i (in data.acc), world inertias
  // (in data.IA), then velocities, velocity-product accelerations c_i = V_i x S_i qd_i and bias
  // forces pA_i = V_i x* (I_i V_i).
  generic::worldPlacementsAndInertias(model, data, q);
  Vec6 V = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec6& s = data.acc[i];
    const S qdi = S(qd[i]);
    V += s * qdi;
    // Spatial cross product [w; v] x [w'; v'] = [w x w'; w x v' + v x w'].
    const Vec3 w = V.template head<3>(), v = V.template tail<3>();
    const Vec3 z = s.template head<3>();
    data.c[i].template head<3>() = w.cross(z) * qdi;
    data.c[i].template tail<3>() = (w.cross(s.template tail<3>()) + v.cross(z)) * qdi;
    data.w[i] = w;  // world angular velocity (scratch: not forwardKinematics' frame-i value)
    data.v[i] = v;  // velocity of the body point at the world origin
    // [w; v] x* [n; f] = [w x n + v x f; w x f].
    const Vec6 h = data.IA[i] * V;
    data.pA[i].template head<3>() = w.cross(h.template head<3>()) + v.cross(h.template tail<3>());
    data.pA[i].template tail<3>() = w.cross(h.template tail<3>());
  }

  // Pass 2, tip to base: articulated inertias and bias forces, all in the world frame.
  for (int i = n - 1; i >= 0; --i) {
    const Vec6& s = data.acc[i];
    auto& IA = data.IA[i];
    Vec6& Ui = data.U[i];
    Ui.noalias() = IA * s;
    data.Dinv[i] = S(1) / s.dot(Ui);
    data.uu[i] = S(u[i]) - data.friction[i] * S(qd[i]) - s.dot(data.pA[i]);
    if (i > 0) {
      IA.noalias() -= (Ui * data.Dinv[i]) * Ui.transpose();
      data.pA[i - 1] += data.pA[i] + IA * data.c[i] + Ui * (data.Dinv[i] * data.uu[i]);
      data.IA[i - 1] += IA;
    }
  }

  // Pass 3, base to tip: accelerations. The base accelerates upward at g (gravity).
  Vec6 a = Vec6::Zero();
  a[5] = S(model.gravity);
  for (int i = 0; i < n; ++i) {
    a += data.c[i];
    data.qdd[i] = (data.uu[i] - data.U[i].dot(a)) * data.Dinv[i];
    a += data.acc[i] * data.qdd[i];
  }
  return data.qdd;
}

}  // namespace armopt::dynamics::generic
