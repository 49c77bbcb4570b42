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

namespace armopt::dynamics {

// Rot(axis, angle) for a unit axis (Rodrigues' formula), templated on the angle's scalar.
template <class S>
Eigen::Matrix<S, 3, 3> axisRotation(const Eigen::Vector3d& axis, const S& angle);

// Fills data.R_in_parent, o_in_parent, R_in0 and o_in0 from q.
template <class S, class VecQ>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);

// Also fills data.w (angular velocity of link i in frame i) and data.v (velocity of its centre of
// mass, in frame i).
template <class S, class VecQ, class VecV>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                       const Eigen::MatrixBase<VecV>& qd);

// World placements for the world-frame recursions (ABA, CRBA): data.rot, o_in_parent, R_in0,
// o_in0 and the world motion subspaces S_i = [z_i; j_i x z_i] (about the world origin, z_i the
// joint axis and j_i the joint location in the world) in data.acc[i]; ...AndInertias adds the
// links' spatial inertias about the world origin [Jw - m c^c^, m c^; -m c^, m 1] in data.IA[i].
template <class S, class VecQ>
void worldPlacements(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);
template <class S, class VecQ>
void worldPlacementsAndInertias(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);

// World position of joint i (0-based) and of a point fixed in link i given in frame i
// (call forwardKinematics first).
template <class S>
Eigen::Matrix<S, 3, 1> jointPosition(const Model& model, const DataTpl<S>& data, int i);
template <class S>
Eigen::Matrix<S, 3, 1> bodyPoint(const DataTpl<S>& data, int i, const Eigen::Matrix<S, 3, 1>& p_in_i);

}  // namespace armopt::dynamics

#include "armopt/dynamics/kinematics.hxx"
