// Forward dynamics with the joint reaction loads as unknowns: the seed's constraint formulation.
//
// Source: the seed document ("Homework 6 Solution", the worked solution armopt starts from; see docs/derivation.md), parts (a)-(d): for every link
// Newton's equation in frame 0 (divided by m_i, as the seed does) and Euler's equation in frame i,
//   m_i vdot_i = R_(i-1)^0 f_i - R_i^0 f_(i+1) - m_i g z0,
//   J_i wdot_i + w_i x J_i w_i = R_i^(i-1)^T tau_i - tau_(i+1) + p_i^i x R_i^(i-1)^T f_i - p_(i+1)^i x f_(i+1),
//   tau_i = S_i r_i + axis_i (u_i - k_i qd_i),
// with vdot_i and wdot_i expanded as (known) + sum_j (column_j) qdd_j, generalized from the seed's
// 3 links to n links and any unit axes, with the seed's errata corrected (docs/derivation.md).
// The unknowns gamma = [qdd_1, f_1, r_1, ..., qdd_n, f_n, r_n] (6n) solve F gamma = h.
//
// constraintDynamics solves that system by block elimination from the tip: link i's six rows
// involve only qdd, y_i = (f_i, r_i) and y_(i+1); link i's 6x5 block in y_i has orthogonal pivots
// (R_(i-1)^0 for the force, R and the orthonormal basis [S | axis] for the torque), so an explicit
// elimination with them expresses y_i in terms of qdd and leaves one row in qdd alone. The n rows so left are solved by
// LU, then every y_i follows. It is the same linear system as assembleConstraintSystem's dense F
// (the tests check the two solutions agree), solved in O(n^3) small blocks instead of (6n)^3.
//
// Outputs: data.qdd, data.f[i] (force of link i-1 on link i, frame i-1), data.r[i] = S_i^T tau_i
// (constraint torque about pin_i, frame i-1, S_i = reactionBasis(axis_i)).
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

#include <type_traits>

namespace armopt::dynamics {

namespace generic {
template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& constraintDynamics(const Model& model, DataTpl<S>& data,
                                                    const Eigen::MatrixBase<VecQ>& q,
                                                    const Eigen::MatrixBase<VecV>& qd,
                                                    const Eigen::MatrixBase<VecU>& u);
template <class S, class VecQ, class VecV, class VecU>
void assembleConstraintSystem(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                              const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u,
                              Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& F,
                              Eigen::Matrix<S, Eigen::Dynamic, 1>& h);
}  // namespace generic

// double: compiled once in the library (see aba.hpp for the two forms).
const Eigen::VectorXd& constraintDynamics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                                          const Eigen::Ref<const Eigen::VectorXd>& qd,
                                          const Eigen::Ref<const Eigen::VectorXd>& u);
void assembleConstraintSystem(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                              const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& u,
                              Eigen::MatrixXd& F, Eigen::VectorXd& h);

template <class S, class VecQ, class VecV, class VecU>
  requires(!std::is_same_v<S, double>)
inline const typename DataTpl<S>::VecX& constraintDynamics(const Model& model, DataTpl<S>& data,
                                                           const Eigen::MatrixBase<VecQ>& q,
                                                           const Eigen::MatrixBase<VecV>& qd,
                                                           const Eigen::MatrixBase<VecU>& u) {
  return generic::constraintDynamics(model, data, q, qd, u);
}
template <class S, class VecQ, class VecV, class VecU>
  requires(!std::is_same_v<S, double>)
inline void assembleConstraintSystem(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u,
                                     Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& F,
                                     Eigen::Matrix<S, Eigen::Dynamic, 1>& h) {
  generic::assembleConstraintSystem(model, data, q, qd, u, F, h);
}

}  // namespace armopt::dynamics

#include "armopt/dynamics/constraint_dynamics.hxx"
