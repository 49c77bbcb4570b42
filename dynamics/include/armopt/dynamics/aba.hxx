#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

namespace armopt::dynamics {

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  using Mat3 = typename DataTpl<S>::Mat3;
  const int n = data.n;

  // Pass 1, base to tip: placements, world motion subspaces S_i = [z_i; j_i x z_i], velocities,
  // velocity-product accelerations c_i = V_i x S_i qd_i, world inertias and bias forces.
  Vec6 V = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    auto& R = data.R_in_parent[i];
    R = axisRotation<S>(l.axis, S(q[i]));
    data.o_in_parent[i].noalias() = R * l.b;
    data.o_in_parent[i] += l.a;
    Vec3 joint, z;  // joint i's location and axis in the world
    if (i == 0) {
      data.R_in0[i] = R;
      joint = l.a.template cast<S>();
      z = l.axis.template cast<S>();
      data.o_in0[i] = data.o_in_parent[i];
    } else {
      const Mat3& Rp = data.R_in0[i - 1];
      joint.noalias() = Rp * l.a;
      joint += data.o_in0[i - 1];
      z.noalias() = Rp * l.axis;
      data.R_in0[i].noalias() = Rp * R;
      data.o_in0[i].noalias() = Rp * data.o_in_parent[i];
      data.o_in0[i] += data.o_in0[i - 1];
    }
    Vec6& s = data.U[i];  // holds S_i until pass 2 overwrites it with IA S_i
    s.template head<3>() = z;
    s.template tail<3>() = joint.cross(z);
    const S qdi = S(qd[i]);
    V += s * qdi;
    // c_i = V_i x (S_i qd_i) with the spatial cross product [w; v] x [w'; v'] = [w x w'; w x v' + v x w'].
    const Vec3 w = V.template head<3>(), v = V.template tail<3>();
    data.c[i].template head<3>() = w.cross(z) * qdi;
    data.c[i].template tail<3>() = (w.cross(s.template tail<3>()) + v.cross(z)) * qdi;
    data.w[i] = w;  // world angular velocity (scratch: not forwardKinematics' frame-i value)
    data.v[i] = v;  // velocity of the body point at the world origin
    // World spatial inertia about the origin: [Jw - m c^ c^, m c^; -m c^, m 1], Jw = R J R^T.
    const S m = data.mass[i];
    const Vec3& c = data.o_in0[i];
    const Mat3& R0 = data.R_in0[i];
    const Mat3 Jw = R0 * data.inertia[i].asDiagonal() * R0.transpose();
    const Mat3 C = spatial::skew<S>(c);
    auto& IA = data.IA[i];
    IA.template topLeftCorner<3, 3>() = Jw - m * C * C;
    IA.template topRightCorner<3, 3>() = m * C;
    IA.template bottomLeftCorner<3, 3>() = -m * C;
    IA.template bottomRightCorner<3, 3>() = Mat3::Identity() * m;
    // pA = V x* (I V), with [w; v] x* [n; f] = [w x n + v x f; w x f].
    const Vec6 h = IA * V;
    data.pA[i].template head<3>() = w.cross(h.template head<3>()) + v.cross(h.template tail<3>());
    data.pA[i].template tail<3>() = w.cross(h.template tail<3>());
  }

  // Pass 2, tip to base: articulated inertias and bias forces, all in the world frame.
  for (int i = n - 1; i >= 0; --i) {
    const Vec6 s = data.U[i];
    auto& IA = data.IA[i];
    Vec6& Ui = data.U[i];
    Ui.noalias() = IA * s;
    data.Dinv[i] = S(1) / s.dot(Ui);
    data.uu[i] = S(u[i]) - data.friction[i] * S(qd[i]) - s.dot(data.pA[i]);
    data.acc[i] = s;  // keep S_i for pass 3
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

}  // namespace armopt::dynamics
