#pragma once

#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/spatial.hxx"

#include <stdexcept>
#include <string>

namespace armopt::dynamics {

namespace detail {
// Spatial cross products ([angular; linear]): m1 x m2 = [w1 x w2; w1 x v2 + v1 x w2] (motion) and
// m x* f = [w x n + v x f; w x f] (force). Mixed scalars allowed (the motion subspace is double).
template <class S, class A, class B>
inline Eigen::Matrix<S, 6, 1> crossMotion(const A& m1, const B& m2) {
  Eigen::Matrix<S, 6, 1> out;
  out.template head<3>() = spatial::cross<S>(m1.template head<3>(), m2.template head<3>());
  out.template tail<3>() = spatial::cross<S>(m1.template head<3>(), m2.template tail<3>()) +
                           spatial::cross<S>(m1.template tail<3>(), m2.template head<3>());
  return out;
}
template <class S, class A, class B>
inline Eigen::Matrix<S, 6, 1> crossForce(const A& m, const B& f) {
  Eigen::Matrix<S, 6, 1> out;
  out.template head<3>() = spatial::cross<S>(m.template head<3>(), f.template head<3>()) +
                           spatial::cross<S>(m.template tail<3>(), f.template tail<3>());
  out.template tail<3>() = spatial::cross<S>(m.template head<3>(), f.template tail<3>());
  return out;
}
// Lanes: an L x 3 block, row c the 3-vector of direction c. out = R^T in and out = R in for a
// joint rotation (coordinate axes: four entries depend on q), in and out distinct.
template <class S, class In, class Out>
inline void rotateLanesT(const JointRotation<S>& R, const In& in, Out&& out) {
  const S c = R.c, s = R.s;
  switch (R.kind) {
    case 0:
      out.col(0) = in.col(0);
      out.col(1) = c * in.col(1) + s * in.col(2);
      out.col(2) = c * in.col(2) - s * in.col(1);
      return;
    case 1:
      out.col(0) = c * in.col(0) - s * in.col(2);
      out.col(1) = in.col(1);
      out.col(2) = s * in.col(0) + c * in.col(2);
      return;
    case 2:
      out.col(0) = c * in.col(0) + s * in.col(1);
      out.col(1) = c * in.col(1) - s * in.col(0);
      out.col(2) = in.col(2);
      return;
    default:
      for (int r = 0; r < 3; ++r) out.col(r) = R.R(0, r) * in.col(0) + R.R(1, r) * in.col(1) + R.R(2, r) * in.col(2);
  }
}
template <class S, class In, class Out>
inline void rotateLanes(const JointRotation<S>& R, const In& in, Out&& out) {
  const S c = R.c, s = R.s;
  switch (R.kind) {
    case 0:
      out.col(0) = in.col(0);
      out.col(1) = c * in.col(1) - s * in.col(2);
      out.col(2) = s * in.col(1) + c * in.col(2);
      return;
    case 1:
      out.col(0) = c * in.col(0) + s * in.col(2);
      out.col(1) = in.col(1);
      out.col(2) = c * in.col(2) - s * in.col(0);
      return;
    case 2:
      out.col(0) = c * in.col(0) - s * in.col(1);
      out.col(1) = s * in.col(0) + c * in.col(1);
      out.col(2) = in.col(2);
      return;
    default:
      for (int r = 0; r < 3; ++r) out.col(r) = R.R(r, 0) * in.col(0) + R.R(r, 1) * in.col(1) + R.R(r, 2) * in.col(2);
  }
}
// out += sign (a x in) for a 3-vector a of values, lane by lane (out and in distinct).
template <class A, class In, class Out>
inline void addCrossLanes(const A& a, const In& in, Out&& out, double sign) {
  out.col(0) += sign * (a[1] * in.col(2) - a[2] * in.col(1));
  out.col(1) += sign * (a[2] * in.col(0) - a[0] * in.col(2));
  out.col(2) += sign * (a[0] * in.col(1) - a[1] * in.col(0));
}
// The recursions over all 2n directions at once, with L = 2n lanes at compile time (or Dynamic).
template <int L, class S, class VecV, class VecA, class Out>
void rneaDerivativeLanes(DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                         const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd, Out& dtau) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  using Mat3 = typename DataTpl<S>::Mat3;
  using LaneMap = Eigen::Map<Eigen::Matrix<S, L, 6>>;
  const int n = data.n, lanes = 2 * n;
  const auto lanesOf = [lanes](typename RneaDerivativeWorkspace<S>::Lanes& m) { return LaneMap(m.data(), lanes, 6); };
  int cur = 0;
  lanesOf(ws.dV[0]).setZero();
  lanesOf(ws.dA[0]).setZero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix<double, 6, 1>& s = ws.s[i];
    const Vec3 s_w = s.template head<3>().template cast<S>(), s_v = s.template tail<3>().template cast<S>();
    const auto& R = data.rot[i];
    const Vec3& p = data.o_in_parent[i];
    if (i > 0) {
      // X_i m = [R^T w; R^T (v - p x w)] on every lane, from one buffer into the other.
      LaneMap V = lanesOf(ws.dV[cur]), A = lanesOf(ws.dA[cur]);
      LaneMap Vn = lanesOf(ws.dV[1 - cur]), An = lanesOf(ws.dA[1 - cur]);
      addCrossLanes(p, V.template leftCols<3>(), V.template rightCols<3>(), -1.0);
      addCrossLanes(p, A.template leftCols<3>(), A.template rightCols<3>(), -1.0);
      rotateLanesT(R, V.template leftCols<3>(), Vn.template leftCols<3>());
      rotateLanesT(R, V.template rightCols<3>(), Vn.template rightCols<3>());
      rotateLanesT(R, A.template leftCols<3>(), An.template leftCols<3>());
      rotateLanesT(R, A.template rightCols<3>(), An.template rightCols<3>());
      cur = 1 - cur;
    }
    LaneMap V = lanesOf(ws.dV[cur]), A = lanesOf(ws.dA[cur]);
    // The seeds of joint i's two directions (q_i: lane i, qd_i: lane n + i), from the values.
    Vec6 Vi;
    Vi << data.w[i], data.v[i];
    ws.vxs[i] = detail::crossMotion<S>(Vi, s);
    Vec6 Xa = data.acc[i] - ws.vxs[i] * S(qd[i]);  // X_i a_(i-1) = a_i - s_i qdd_i - (v_i x s_i) qd_i
    for (int k = 0; k < 6; ++k) Xa[k] -= s[k] * qdd[i];
    V.row(i) += ws.vxs[i].transpose();
    V.row(n + i) += s.template cast<S>().transpose();
    A.row(i) += detail::crossMotion<S>(Xa, s).transpose();
    A.row(n + i) += ws.vxs[i].transpose();
    // a += (dv x s_i) qd_i, dv x s = -[s_w x dw; s_w x dv_lin + s_v x dw].
    const S qdi = S(qd[i]);
    addCrossLanes(Vec3(qdi * s_w), V.template leftCols<3>(), A.template leftCols<3>(), -1.0);
    addCrossLanes(Vec3(qdi * s_w), V.template rightCols<3>(), A.template rightCols<3>(), -1.0);
    addCrossLanes(Vec3(qdi * s_v), V.template leftCols<3>(), A.template rightCols<3>(), -1.0);
    // df_i = [J da_w + dw x Jw + w x J dw; m (da_v + dw x v + w x dv)]
    //      = [J da_w + C dw; m da_v + D dw + E dv], C = [w]x J - [Jw]x, D = -m [v]x, E = m [w]x.
    const S m = data.mass[i];
    const Vec3& J = data.inertia[i];
    const Vec3& w = data.w[i];
    const Vec3& v = data.v[i];
    const Vec3 Jw = J.cwiseProduct(w);
    Mat3 C = spatial::skew<S>(w) * J.asDiagonal();
    C -= spatial::skew<S>(Jw);
    const Mat3 D = -m * spatial::skew<S>(v), E = m * spatial::skew<S>(w);
    LaneMap df(ws.df.data() + 6 * lanes * i, lanes, 6);
    for (int r = 0; r < 3; ++r) {
      df.col(r) = J[r] * A.col(r) + C(r, 0) * V.col(0) + C(r, 1) * V.col(1) + C(r, 2) * V.col(2);
      df.col(3 + r) = m * A.col(3 + r) + D(r, 0) * V.col(0) + D(r, 1) * V.col(1) + D(r, 2) * V.col(2) +
                      E(r, 0) * V.col(3) + E(r, 1) * V.col(4) + E(r, 2) * V.col(5);
    }
  }
  // Backward: dF_i = df_i + X_(i+1)^T dF_(i+1) (+ the transform's own derivative on lane q_(i+1)).
  cur = 0;
  lanesOf(ws.dF[0]).setZero();
  for (int i = n - 1; i >= 0; --i) {
    if (i + 1 < n) {
      const int c = i + 1;
      const auto& R = data.rot[c];
      const Vec3& p = data.o_in_parent[c];
      // X^T f = [R n + p x (R f); R f] on every lane, from one buffer into the other.
      LaneMap G = lanesOf(ws.dF[cur]), Gn = lanesOf(ws.dF[1 - cur]);
      rotateLanes(R, G.template rightCols<3>(), Gn.template rightCols<3>());
      rotateLanes(R, G.template leftCols<3>(), Gn.template leftCols<3>());
      addCrossLanes(p, Gn.template rightCols<3>(), Gn.template leftCols<3>(), 1.0);
      cur = 1 - cur;
      const Vec6 fq = spatial::forceToParent<S>(R, p, detail::crossForce<S>(ws.s[c], data.force[c]));
      Gn.row(c) += fq.transpose();
    }
    LaneMap G = lanesOf(ws.dF[cur]);
    G += LaneMap(ws.df.data() + 6 * lanes * i, lanes, 6);
    const Eigen::Matrix<double, 6, 1>& s = ws.s[i];
    for (int d = 0; d < lanes; ++d) {
      S a = s[0] * G(d, 0);
      for (int k = 1; k < 6; ++k) a += s[k] * G(d, k);
      dtau(i, d) = a;
    }
    dtau(i, n + i) += data.friction[i];
  }
}

// Fixed lanes, flattened: GCC otherwise leaves the lane helpers out of line (a call per column
// operation, a quarter of the instructions); the run-time lanes are left as they are (compile
// time).
template <int L, class S, class VecV, class VecA, class Out>
[[gnu::flatten]] void rneaDerivativeFixedLanes(DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                               const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd,
                                               Out& dtau) {
  rneaDerivativeLanes<L>(data, ws, qd, qdd, dtau);
}

// data holds the RNEA at (q, qd, 0): add the accelerations' share, a_i += X_i da_(i-1) + s_i qdd_i,
// f_i += I_i da_i, F_i += df_i + X_c^T dF_c, and tau from the new F.
template <class S, class VecV, class VecA>
void addAccelerations(DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                      const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd) {
  using Vec6 = typename DataTpl<S>::Vec6;
  const int n = data.n;
  Vec6 da = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    if (i > 0) da = spatial::motionToChild<S>(data.rot[i], data.o_in_parent[i], da);
    for (int k = 0; k < 6; ++k) da[k] += ws.s[i][k] * qdd[i];
    data.acc[i] += da;
    ws.dforce[i].template head<3>() = data.inertia[i].cwiseProduct(da.template head<3>());
    ws.dforce[i].template tail<3>() = data.mass[i] * da.template tail<3>();
  }
  Vec6 dF = Vec6::Zero();
  for (int i = n - 1; i >= 0; --i) {
    if (i + 1 < n) dF = spatial::forceToParent<S>(data.rot[i + 1], data.o_in_parent[i + 1], dF);
    dF += ws.dforce[i];
    data.force[i] += dF;
    S t = data.friction[i] * S(qd[i]);
    for (int k = 0; k < 6; ++k) t += ws.s[i][k] * data.force[i][k];
    data.tau[i] = t;
  }
}

template <class S, class VecV, class VecA, class Out>
void lanesFor(DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
              const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd, Eigen::MatrixBase<Out>& dtau) {
  switch (data.n) {
    case 3: return detail::rneaDerivativeFixedLanes<6>(data, ws, qd, qdd, dtau);
    default: return detail::rneaDerivativeLanes<Eigen::Dynamic>(data, ws, qd, qdd, dtau);
  }
}

template <class S, class VecV, class VecA, class Out>
void checkDerivativeSizes(const DataTpl<S>& data, const RneaDerivativeWorkspace<S>& ws, const VecV& qd,
                          const VecA& qdd, const Out& dtau, long q_size) {
  const int n = data.n;
  if (q_size != n || qd.size() != n || qdd.size() != n || dtau.rows() != n || dtau.cols() != 2 * n ||
      static_cast<int>(ws.s.size()) != n)
    throw std::invalid_argument("inverseDynamicsDerivatives: q, qd, qdd need " + std::to_string(n) +
                                " entries, dtau " + std::to_string(n) + " x " + std::to_string(2 * n) +
                                " and the workspace the model's size");
}

}  // namespace detail

namespace generic {

template <class S, class VecQ, class VecV, class VecA, class Out>
void inverseDynamicsDerivatives(const Model& model, DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                const Eigen::MatrixBase<VecQ>& q, const Eigen::MatrixBase<VecV>& qd,
                                const Eigen::MatrixBase<VecA>& qdd, Eigen::MatrixBase<Out>& dtau) {
  detail::checkDerivativeSizes(data, ws, qd, qdd, dtau, static_cast<long>(q.size()));
  // The values: rotations, velocities v_i = [w_i; v_i], accelerations a_i and the transmitted
  // forces F_i (data.force, children included) at (q, qd, qdd).
  generic::inverseDynamics(model, data, q, qd, qdd);
  detail::lanesFor(data, ws, qd, qdd, dtau);
}

template <class S, class VecV, class VecA, class Out>
void inverseDynamicsDerivativesFromBias(const Model& model, DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                        const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd,
                                        Eigen::MatrixBase<Out>& dtau) {
  detail::checkDerivativeSizes(data, ws, qd, qdd, dtau, static_cast<long>(model.nq()));  // the model's data
  detail::addAccelerations(data, ws, qd, qdd);
  detail::lanesFor(data, ws, qd, qdd, dtau);
}

}  // namespace generic
}  // namespace armopt::dynamics
