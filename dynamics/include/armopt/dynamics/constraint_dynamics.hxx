#pragma once

#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/spatial.hxx"

#include <Eigen/QR>

namespace armopt::dynamics {
namespace detail {

// Fills data.C[i] (the qdd columns of link i's six rows) and data.hrow[i] (their right-hand
// side) for every link. Shared by the structured solve and the dense assembly.
template <class S, class VecQ, class VecV, class VecU>
void constraintRows(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                    const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  using Vec3 = typename DataTpl<S>::Vec3;
  const int n = data.n;
  forwardKinematics(model, data, q, qd);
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

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& constraintDynamics(const Model& model, DataTpl<S>& data,
                                                    const Eigen::MatrixBase<VecQ>& q,
                                                    const Eigen::MatrixBase<VecV>& qd,
                                                    const Eigen::MatrixBase<VecU>& u) {
  using Mat65 = Eigen::Matrix<S, 6, 5>;
  using Vec6 = typename DataTpl<S>::Vec6;
  using Mat6 = typename DataTpl<S>::Mat6;
  const int n = data.n;
  detail::constraintRows(model, data, q, qd, u);
  Eigen::HouseholderQR<Mat65> qr;
  for (int i = n - 1; i >= 0; --i) {
    auto& G = data.C[i];  // becomes C_i + B_i Z_(i+1): the rows in terms of qdd and y_i only
    Vec6 g = data.hrow[i];
    if (i + 1 < n) {
      const Mat65 B = detail::childLoadBlock(model, data, i);
      G.noalias() += B * data.Z[i + 1];
      g.noalias() -= B * data.z[i + 1];
    }
    qr.compute(detail::ownLoadBlock(model, data, i));
    // Q^T [G g]: rows 0..4 give R y_i = (Q^T g) - (Q^T G) qdd; row 5 is free of y_i.
    const Mat6 Qt = qr.householderQ().transpose();
    data.work6.noalias() = Qt * G;
    G = data.work6;
    g = Qt * g;
    data.M.row(i) = G.row(5);
    data.rhs[i] = g[5];
    const auto Rtri = qr.matrixQR().template topLeftCorner<5, 5>().template triangularView<Eigen::Upper>();
    data.z[i] = g.template head<5>();
    Rtri.solveInPlace(data.z[i]);
    data.Z[i] = -G.template topRows<5>();
    Rtri.solveInPlace(data.Z[i]);
  }
  data.lu.compute(data.M);
  data.qdd = data.lu.solve(data.rhs);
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

}  // namespace armopt::dynamics
