#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"


namespace armopt::dynamics {
namespace detail {

// Fills data.C[i] (the qdd columns of link i's six rows) and data.hrow[i] (their right-hand
// side) for every link. Shared by the structured solve and the dense assembly.
template <class S, class VecQ, class VecV, class VecU>
void constraintRows(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                    const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  const int n = data.n;
  generic::forwardKinematics(model, data, q, qd);
  // Running quantities of the parent link, in the world: bias angular and linear accelerations
  // (those at qdd = 0) and the angular velocity.
  Vec3 alpha_bias_parent0 = Vec3::Zero(), a_bias_parent0 = Vec3::Zero(), w_parent0 = Vec3::Zero();
  Vec3 alpha_bias_parent_local = Vec3::Zero();
  const Vec3 g_z(S(0), S(0), S(model.gravity));
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    const Vec3 axis = l.axis.template cast<S>();
    const auto& R = data.R_in_parent[i];
    const auto& R0 = data.R_in0[i];
    const S qdi = S(qd[i]);
    // wdot_{0,i}^i = R^T wdot_{0,i-1} + (R^T w_{0,i-1}) x axis qd_i + axis qdd_i.
    const Vec3 w_parent_local = i == 0 ? Vec3::Zero() : Vec3(data.w[i] - axis * qdi);
    const Vec3 alpha_bias = R.transpose() * alpha_bias_parent_local + w_parent_local.cross(axis) * qdi;
    const Vec3 w0 = R0 * data.w[i];
    const Vec3 alpha_bias0 = R0 * alpha_bias;
    const Vec3 d1 = i == 0 ? l.a.template cast<S>() : Vec3(data.R_in0[i - 1] * l.a.template cast<S>());
    const Vec3 d2 = R0 * l.b.template cast<S>();
    // vdot_i = vdot_(i-1) + wdot_(i-1) x d1 + w_(i-1) x (w_(i-1) x d1) + wdot_i x d2 + w_i x (w_i x d2).
    const Vec3 a_bias0 = a_bias_parent0 + alpha_bias_parent0.cross(d1) + w_parent0.cross(w_parent0.cross(d1)) +
                         alpha_bias0.cross(d2) + w0.cross(w0.cross(d2));
    auto& C = data.C[i];
    const Vec3& J = data.inertia[i];
    const Vec3 z_i = R0 * axis;  // joint i's axis in the world
    for (int j = 0; j < n; ++j) {
      if (j > i) {
        C.col(j).setZero();
        continue;
      }
      const Vec3 z_j = j == i ? z_i : Vec3(data.R_in0[j] * model.links[j].axis.template cast<S>());
      const Vec3 lin = j == i ? Vec3(z_i.cross(d2)) : Vec3(data.C[i - 1].col(j).template head<3>() + z_j.cross(d1 + d2));
      C.col(j).template head<3>() = lin;
      C.col(j).template tail<3>() = J.cwiseProduct(R0.transpose() * z_j);
    }
    const S tm_i = S(u[i]) - data.friction[i] * qdi;
    auto& h = data.hrow[i];
    h.template head<3>() = -a_bias0 - g_z;
    Vec3 euler = axis * tm_i - J.cwiseProduct(alpha_bias) - data.w[i].cross(J.cwiseProduct(data.w[i]));
    if (i + 1 < n) euler -= model.links[i + 1].axis.template cast<S>() * (S(u[i + 1]) - data.friction[i + 1] * S(qd[i + 1]));
    h.template tail<3>() = euler;
    alpha_bias_parent_local = alpha_bias;
    alpha_bias_parent0 = alpha_bias0;
    a_bias_parent0 = a_bias0;
    w_parent0 = w0;
  }
}

// Coefficients of link i's own loads y_i = (f_i, r_i) in its rows (A) and of its child's loads
// y_(i+1) (B).
template <class S>
Eigen::Matrix<S, 6, 5> ownLoadBlock(const Model& model, const DataTpl<S>& data, int i) {
  using Vec3 = typename DataTpl<S>::Vec3;
  const Link& l = model.links[i];
  Eigen::Matrix<S, 6, 5> A = Eigen::Matrix<S, 6, 5>::Zero();
  const S inv_m = S(1) / data.mass[i];
  if (i == 0)
    A.template block<3, 3>(0, 0).diagonal().setConstant(-inv_m);
  else
    A.template block<3, 3>(0, 0) = -inv_m * data.R_in0[i - 1];
  const Vec3 p_i = (l.pin - l.a - l.b).template cast<S>();  // pin_i about CoM i, frame i
  const auto Rt = data.R_in_parent[i].transpose();
  A.template block<3, 3>(3, 0) = -spatial::skew<S>(p_i) * Rt;
  A.template block<3, 2>(3, 3) = -Rt * reactionBasis(l.axis).template cast<S>();
  return A;
}

template <class S>
Eigen::Matrix<S, 6, 5> childLoadBlock(const Model& model, const DataTpl<S>& data, int i) {
  const Link& child = model.links[i + 1];
  Eigen::Matrix<S, 6, 5> B = Eigen::Matrix<S, 6, 5>::Zero();
  B.template block<3, 3>(0, 0) = data.R_in0[i] / data.mass[i];
  B.template block<3, 3>(3, 0) = spatial::skew<S>(child.pin.template cast<S>());
  B.template block<3, 2>(3, 3) = reactionBasis(child.axis).template cast<S>();
  return B;
}

}  // namespace detail

namespace generic {

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& constraintDynamics(const Model& model, DataTpl<S>& data,
                                                    const Eigen::MatrixBase<VecQ>& q,
                                                    const Eigen::MatrixBase<VecV>& qd,
                                                    const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Vec6 = typename DataTpl<S>::Vec6;
  using Mat3 = typename DataTpl<S>::Mat3;
  using Mat65 = Eigen::Matrix<S, 6, 5>;
  const int n = data.n;
  detail::constraintRows(model, data, q, qd, u);
  for (int i = n - 1; i >= 0; --i) {
    const Link& l = model.links[i];
    auto& G = data.C[i];  // becomes C_i + B_i Z_(i+1): link i's rows in terms of qdd and y_i only
    Vec6 g = data.hrow[i];
    if (i + 1 < n) {
      const Mat65 B = detail::childLoadBlock(model, data, i);
      G.noalias() += B * data.Z[i + 1];
      g.noalias() -= B * data.z[i + 1];
    }
    // Link i's block in y_i = (f_i, r_i) is [-R_(i-1)^0 / m, 0; -p^ R^T, -R^T S] (ownLoadBlock).
    // Its pivots are orthogonal, so the elimination is exact and perfectly conditioned:
    // Newton rows:  f_i = m R_(i-1)^0^T (G_N qdd - g_N);
    // Euler rows, with f_i substituted: -R^T S r_i + H qdd = eta, H = G_E - m p^ R_i^0^T G_N,
    //   eta = g_E - m p^ R_i^0^T g_N; multiplied by R and projected on the orthonormal basis
    //   [S | axis] of frame i-1: r_i = S^T R (H qdd - eta) and, along the axis (R^T axis = axis),
    //   the one row free of loads, axis^T H qdd = axis^T eta.
    const S m = data.mass[i];
    const Mat3 Rp0t = i == 0 ? Mat3(Mat3::Identity()) : Mat3(data.R_in0[i - 1].transpose());
    const Mat3 mPR0t = m * spatial::skew<S>((l.pin - l.a - l.b).template cast<S>()) * data.R_in0[i].transpose();
    data.work6.template topRows<3>().noalias() = G.template bottomRows<3>() - mPR0t * G.template topRows<3>();  // H
    const Vec3 eta = g.template tail<3>() - mPR0t * g.template head<3>();
    const Eigen::Matrix<S, 2, 3> StR = reactionBasis(l.axis).transpose() * data.R_in_parent[i];
    data.Z[i].template topRows<3>().noalias() = m * Rp0t * G.template topRows<3>();
    data.z[i].template head<3>() = -m * (Rp0t * g.template head<3>());
    data.Z[i].template bottomRows<2>().noalias() = StR * data.work6.template topRows<3>();
    data.z[i].template tail<2>() = -(StR * eta);
    data.reduced_system.row(i).noalias() = l.axis.transpose() * data.work6.template topRows<3>();
    data.reduced_rhs[i] = l.axis.dot(eta);
  }
  data.lu.compute(data.reduced_system);
  data.qdd = data.lu.solve(data.reduced_rhs);
  for (int i = 0; i < n; ++i) {
    const typename DataTpl<S>::Vec5 y = data.z[i] + data.Z[i] * data.qdd;
    data.f[i] = y.template head<3>();
    data.r[i] = y.template tail<2>();
  }
  return data.qdd;
}

template <class S, class VecQ, class VecV, class VecU>
void assembleConstraintSystem(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                              const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u,
                              Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& F,
                              Eigen::Matrix<S, Eigen::Dynamic, 1>& h) {
  const int n = data.n;
  detail::constraintRows(model, data, q, qd, u);
  F.setZero(6 * n, 6 * n);
  h.resize(6 * n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= i; ++j) F.col(6 * j).template segment<6>(6 * i) = data.C[i].col(j);
    F.template block<6, 5>(6 * i, 6 * i + 1) = detail::ownLoadBlock(model, data, i);
    if (i + 1 < n) F.template block<6, 5>(6 * i, 6 * (i + 1) + 1) = detail::childLoadBlock(model, data, i);
    h.template segment<6>(6 * i) = data.hrow[i];
  }
}

}  // namespace generic
}  // namespace armopt::dynamics
