// Forward kinematics of the chain: orientation and position of every link frame, joint locations,
// body points (the seed's p_in0) and link velocities.
//
// Source: the seed document, section "position and orientation of each link":
//   R_i^0 = R_(i-1)^0 R_i^(i-1),  o_i^0 = o_(i-1)^0 + R_(i-1)^0 (a_i + R_i^(i-1) b_i),
//   omega_{0,i}^i = R_i^(i-1)^T omega_{0,i-1}^(i-1) + axis_i qd_i.
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <type_traits>

namespace armopt::dynamics {

// Rot(axis, angle) for a unit axis (Rodrigues' formula), templated on the angle's scalar.
template <class S>
Eigen::Matrix<S, 3, 3> axisRotation(const Eigen::Vector3d& axis, const S& angle);

// Fills data.R_in_parent, o_in_parent, R_in0 and o_in0 from q.
namespace generic {
template <class S, class VecQ>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);
template <class S, class VecQ, class VecV>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                       const Eigen::MatrixBase<VecV>& qd);
template <class S, class VecQ>
void worldPlacements(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);
template <class S, class VecQ>
void worldPlacementsAndInertias(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);
}  // namespace generic

// double: compiled once in the library (see aba.hpp for the two forms).
void forwardKinematics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q);
void forwardKinematics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& qd);
void worldPlacements(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q);
void worldPlacementsAndInertias(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q);

template <class S, class VecQ>
  requires(!std::is_same_v<S, double>)
inline void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  generic::forwardKinematics(model, data, q);
}
template <class S, class VecQ, class VecV>
  requires(!std::is_same_v<S, double>)
inline void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                              const Eigen::MatrixBase<VecV>& qd) {
  generic::forwardKinematics(model, data, q, qd);
}
template <class S, class VecQ>
  requires(!std::is_same_v<S, double>)
inline void worldPlacements(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  generic::worldPlacements(model, data, q);
}
template <class S, class VecQ>
  requires(!std::is_same_v<S, double>)
inline void worldPlacementsAndInertias(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  generic::worldPlacementsAndInertias(model, data, q);
}

template <class S>
Eigen::Matrix<S, 3, 1> jointPosition(const Model& model, const DataTpl<S>& data, int i);
template <class S>
Eigen::Matrix<S, 3, 1> bodyPoint(const DataTpl<S>& data, int i, const Eigen::Matrix<S, 3, 1>& p_in_i);

}  // namespace armopt::dynamics

#include "armopt/dynamics/kinematics.hxx"
