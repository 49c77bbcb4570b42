#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

namespace armopt::dynamics {

namespace detail {
// a += s x for a constant s. Entry by entry, so that when x is a plain double (the accelerations
// of the exact Jacobian are constants) an AD scalar type only shifts its values.
template <class S, class X>
inline void addScaled(Eigen::Matrix<S, 6, 1>& a, const Eigen::Matrix<double, 6, 1>& s, const X& x) {
  for (int k = 0; k < 6; ++k) a[k] += s[k] * x;
}
}  // namespace detail

namespace generic {

// Flattened: GCC otherwise leaves the small Eigen kernels inside each ceres::Jet operation out of
// line (a call and ~40 instructions per Jet product, three quarters of a Jet RNEA's time).
template <class S, class VecQ, class VecV, class VecA>
[[gnu::flatten]] const typename DataTpl<S>::VecX& inverseDynamics(const Model& model, DataTpl<S>& data,
                                                 const Eigen::MatrixBase<VecQ>& q,
                                                 const Eigen::MatrixBase<VecV>& qd,
                                                 const Eigen::MatrixBase<VecA>& qdd) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;
  // Gravity as a fictitious upward base acceleration; a double, so an AD scalar type rotates it
  // at the cost of scalings rather than full products.
  const Eigen::Vector3d g0(0.0, 0.0, model.gravity);
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    auto& R = data.rot[i];
    auto& p = data.o_in_parent[i];
    R.set(l.axis, S(q[i]));
    p = R.apply(l.b) + l.a;
    // The motion subspace is constant: kept in double, so a Jet scalar type multiplies it at the
    // cost of a scaling, not of a full Jet product.
    const Eigen::Matrix<double, 6, 1> s = spatial::motionSubspace<double>(l.axis, l.b);
    const Eigen::Vector3d s_w = s.template head<3>(), s_v = s.template tail<3>();
    const S qdi = S(qd[i]);
    Vec3& w = data.w[i];
    Vec3& v = data.v[i];
    Vec6& a = data.acc[i];
    if (i == 0) {
      w = s_w * qdi;
      v = s_v * qdi;
      // The base's acceleration is the fictitious upward g: no angular part, no lever arm.
      a.template head<3>().setZero();
      a.template tail<3>() = R.applyT(g0);
      detail::addScaled(a, s, qdd[i]);
    } else {
      w = R.applyT(data.w[i - 1]);
      v = R.applyT(Vec3(data.v[i - 1] + spatial::cross<S>(data.w[i - 1], p)));
      a = spatial::motionToChild<S>(R, p, data.acc[i - 1]);
      detail::addScaled(a, s, qdd[i]);
      // Velocity product (v_parent x S qd).
      const Vec3 wJ = s_w * qdi, vJ = s_v * qdi;
      a.template head<3>() += spatial::cross<S>(w, wJ);
      a.template tail<3>() += spatial::cross<S>(w, vJ) + spatial::cross<S>(v, wJ);
      w += wJ;
      v += vJ;
    }
    const S m = data.mass[i];
    const Vec3& J = data.inertia[i];
    Vec6& f = data.force[i];
    f.template head<3>() = J.cwiseProduct(a.template head<3>()) + spatial::cross<S>(w, Vec3(J.cwiseProduct(w)));
    f.template tail<3>() = m * (a.template tail<3>() + spatial::cross<S>(w, v));
  }
  for (int i = n - 1; i >= 0; --i) {
    const Link& l = model.links[i];
    const Eigen::Matrix<double, 6, 1> s = spatial::motionSubspace<double>(l.axis, l.b);
    data.tau[i] = s.dot(data.force[i]) + data.friction[i] * S(qd[i]);
    if (i > 0) data.force[i - 1] += spatial::forceToParent<S>(data.rot[i], data.o_in_parent[i], data.force[i]);
  }
  return data.tau;
}

template <class S>
void jointReactions(const Model& model, DataTpl<S>& data) {
  using Vec3 = typename DataTpl<S>::Vec3;
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    const auto& R = data.rot[i];  // set by inverseDynamics
    const Vec3 n_O = data.force[i].template head<3>();
    const Vec3 F = data.force[i].template tail<3>();
    // The pin relative to link i's centre, in frame i: R^T (pin - a) - b, and pin - a lies on the
    // axis, which R leaves unchanged.
    const Vec3 pin_in_i = (l.pin - l.a - l.b).template cast<S>();
    const Vec3 n_P = n_O - pin_in_i.cross(F);
    data.f[i] = R.apply(F);
    const Vec3 tau = R.apply(n_P);
    data.r[i].noalias() = reactionBasis(l.axis).transpose().template cast<S>() * tau;
  }
}

template <class S, class VecQ>
void massMatrix(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& M) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Mat3 = typename DataTpl<S>::Mat3;
  const int n = data.n;
  M.resize(n, n);
  // World-frame composite inertias need no change of frame: Ic_j = I_j + Ic_(j+1), and
  // M_ij = S_i^T Ic_j S_j for i <= j. They are kept compact, about the world origin:
  // Ic = [Jc, h^; -h^, mc 1] with Jc = sum (Jw + m (|c|^2 1 - c c^T)), h = sum m c, mc = sum m,
  // so Ic [z; v] = [Jc z + h x v; mc v - h x z] costs a few dozen products, not a 6x6 one.
  generic::worldPlacements(model, data, q);
  Mat3 Jc = Mat3::Zero();
  Vec3 h = Vec3::Zero();
  S mc(0);
  for (int j = n - 1; j >= 0; --j) {
    const S m = data.mass[j];
    const Vec3& c = data.o_in0[j];
    const Mat3& R0 = data.R_in0[j];
    const Vec3& J = data.inertia[j];
    const S cc = c.squaredNorm();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) {
        S e = R0(a, 0) * J[0] * R0(b, 0) + R0(a, 1) * J[1] * R0(b, 1) + R0(a, 2) * J[2] * R0(b, 2) -
              m * c[a] * c[b];
        if (a == b) e += m * cc;
        Jc(a, b) += e;
        if (a != b) Jc(b, a) = Jc(a, b);
      }
    h += m * c;
    mc += m;
    const Vec3 z = data.acc[j].template head<3>(), v = data.acc[j].template tail<3>();
    typename DataTpl<S>::Vec6 F;
    F.template head<3>() = Jc * z + h.cross(v);
    F.template tail<3>() = mc * v - h.cross(z);
    for (int i = 0; i <= j; ++i) M(i, j) = M(j, i) = data.acc[i].dot(F);
  }
}

template <class S, class VecQ, class VecV>
S kineticEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                const Eigen::MatrixBase<VecV>& qd) {
  generic::forwardKinematics(model, data, q, qd);
  S T(0);
  for (int i = 0; i < data.n; ++i)
    T += S(0.5) * (data.mass[i] * data.v[i].squaredNorm() + data.w[i].dot(data.inertia[i].cwiseProduct(data.w[i])));
  return T;
}

template <class S, class VecQ>
S potentialEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  generic::forwardKinematics(model, data, q);
  S V(0);
  for (int i = 0; i < data.n; ++i) V += data.mass[i] * S(model.gravity) * data.o_in0[i].z();
  return V;
}

}  // namespace generic
}  // namespace armopt::dynamics
