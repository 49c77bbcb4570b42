// An independent reference for the forward dynamics: Lagrange's equations in the world frame.
//
// It shares no code with armopt's algorithms (nor with its kinematics, spatial algebra or mass
// properties); it reads only the raw fields of the Model (density, size, axis, a, b, friction,
// gravity) and re-derives everything from the conventions of docs/formats.md:
//   R_i = R_(i-1) Rot(axis_i, q_i)            Rot by Rodrigues: I + sin q K + (1 - cos q) K^2
//   p_i = c_(i-1) + R_(i-1) a_i               joint i in the world (c_0 = 0, R_0 = I)
//   c_i = p_i + R_i b_i                       centre of mass of link i
//   z_i = R_(i-1) axis_i                      joint i's axis in the world
//   J_v,i = [z_j x (c_i - p_j)]_(j<=i),  J_w,i = [z_j]_(j<=i)     geometric Jacobians
//   M(q) = sum_i m_i J_v,i^T J_v,i + J_w,i^T R_i diag(J_i) R_i^T J_w,i
//   V(q) = sum_i m_i g (c_i)_z
// Lagrange: d/dt dL/dqd - dL/dq = u - k qd with L = 1/2 qd^T M qd - V gives
//   M qdd + b = u - k qd,   b = Mdot qd - 1/2 d(qd^T M qd)/dq + dV/dq,
// where Mdot qd = (d/de M(q + e qd)) qd. Both derivatives are taken EXACTLY (to rounding) with
// forward-mode automatic differentiation (ceres::Jet): one Jet evaluation with the single direction
// qd for Mdot, one with the n unit directions for the gradients. No finite differences, so the
// reference agrees with an exact algorithm to rounding error only.
//
// The Jet has kLanes = 6 derivative lanes (enough for chains of up to 6 links); it is only ever
// instantiated in test_formulations.cpp, the one Jet-heavy test file.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace armopt::test::lagrange {

constexpr int kLanes = 6;
using Jet = ceres::Jet<double, kLanes>;

template <class T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <class T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
template <class T>
using VecX = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T>
using MatX = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

// Rodrigues' formula in matrix form (deliberately not the expanded form used by the library).
template <class T>
Mat3<T> rodrigues(const Eigen::Vector3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  Mat3<T> K;
  K << T(0), T(-axis.z()), T(axis.y()), T(axis.z()), T(0), T(-axis.x()), T(-axis.y()), T(axis.x()), T(0);
  return Mat3<T>::Identity() + sin(angle) * K + (T(1) - cos(angle)) * (K * K);
}

// Mass and principal inertias of a uniform prism, from the raw link fields.
inline double prismMass(const dynamics::Link& l) { return l.density * l.size[0] * l.size[1] * l.size[2]; }
inline Eigen::Vector3d prismInertia(const dynamics::Link& l) {
  const double m = prismMass(l), x = l.size[0], y = l.size[1], z = l.size[2];
  return m / 12.0 * Eigen::Vector3d(y * y + z * z, x * x + z * z, x * x + y * y);
}

// M(q) and V(q) in the world frame, for any scalar type T.
template <class T>
void massAndPotential(const dynamics::Model& model, const VecX<T>& q, MatX<T>& M, T& V) {
  const int n = model.nq();
  std::vector<Vec3<T>> p(n), c(n), z(n);
  std::vector<Mat3<T>> R(n);
  Mat3<T> R_prev = Mat3<T>::Identity();
  Vec3<T> c_prev = Vec3<T>::Zero();
  for (int i = 0; i < n; ++i) {
    const dynamics::Link& l = model.links[i];
    p[i] = c_prev + R_prev * l.a.cast<T>();
    z[i] = R_prev * l.axis.cast<T>();
    R[i] = R_prev * rodrigues<T>(l.axis, q[i]);
    c[i] = p[i] + R[i] * l.b.cast<T>();
    R_prev = R[i];
    c_prev = c[i];
  }
  M = MatX<T>::Zero(n, n);
  V = T(0);
  for (int i = 0; i < n; ++i) {
    const dynamics::Link& l = model.links[i];
    const double m = prismMass(l);
    MatX<T> Jv = MatX<T>::Zero(3, n), Jw = MatX<T>::Zero(3, n);
    for (int j = 0; j <= i; ++j) {
      Jv.col(j) = z[j].cross(c[i] - p[j]);
      Jw.col(j) = z[j];
    }
    const Mat3<T> Iworld = R[i] * prismInertia(l).cast<T>().asDiagonal() * R[i].transpose();
    M += T(m) * (Jv.transpose() * Jv) + Jw.transpose() * Iworld * Jw;
    V += T(m * model.gravity) * c[i].z();
  }
}

struct Terms {
  Eigen::MatrixXd M;     // joint-space inertia
  Eigen::VectorXd bias;  // b = Mdot qd - 1/2 d(qd^T M qd)/dq + dV/dq
  Eigen::VectorXd gravity;  // dV/dq
};

inline Terms lagrangeTerms(const dynamics::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  const int n = model.nq();
  if (n > kLanes) throw std::invalid_argument("lagrange reference: at most 6 links");
  Terms t;
  // Mdot qd: one directional derivative along qd (lane 0).
  VecX<Jet> q_dir(n);
  for (int i = 0; i < n; ++i) {
    q_dir[i] = Jet(q[i]);
    q_dir[i].v[0] = qd[i];
  }
  MatX<Jet> Mj;
  Jet Vj;
  massAndPotential(model, q_dir, Mj, Vj);
  t.M.resize(n, n);
  Eigen::MatrixXd Mdot(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      t.M(i, j) = Mj(i, j).a;
      Mdot(i, j) = Mj(i, j).v[0];
    }
  // Gradients of qd^T M qd and of V: lane j is the unit direction e_j.
  VecX<Jet> q_grad(n);
  for (int i = 0; i < n; ++i) q_grad[i] = Jet(q[i], i);
  massAndPotential(model, q_grad, Mj, Vj);
  const VecX<Jet> qdj = qd.cast<Jet>();
  const Jet T2 = qdj.dot(Mj * qdj);
  Eigen::VectorXd gradT2(n);
  t.gravity.resize(n);
  for (int j = 0; j < n; ++j) {
    gradT2[j] = T2.v[j];
    t.gravity[j] = Vj.v[j];
  }
  t.bias = Mdot * qd - 0.5 * gradT2 + t.gravity;
  return t;
}

// qdd = M^-1 (u - k qd - b).
inline Eigen::VectorXd forwardDynamics(const dynamics::Model& model, const Eigen::VectorXd& q,
                                       const Eigen::VectorXd& qd, const Eigen::VectorXd& u) {
  const int n = model.nq();
  const Terms t = lagrangeTerms(model, q, qd);
  Eigen::VectorXd k(n);
  for (int i = 0; i < n; ++i) k[i] = model.friction.size() == 1 ? model.friction[0] : model.friction[i];
  return t.M.ldlt().solve(u - k.cwiseProduct(qd) - t.bias);
}

}  // namespace armopt::test::lagrange
