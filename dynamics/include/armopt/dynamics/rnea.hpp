// Inverse dynamics in reduced coordinates: the recursive Newton-Euler algorithm.
//
// Source: J. Y. S. Luh, M. W. Walker, R. P. Paul, "On-line computational scheme for mechanical
// manipulators", J. Dyn. Sys., Meas., Control 102 (1980); in the spatial form of Featherstone,
// Rigid Body Dynamics Algorithms (2008), Table 5.1. O(n).
//
// inverseDynamics returns data.tau: the motor torques u that produce qdd at (q, qd), friction
// included (u = M qdd + b + k qd). It also leaves in data.force the spatial force each joint
// transmits, from which jointReactions derives the reaction loads f_i, r_i of docs/formats.md: an
// independent route to the loads that the constraint formulation solves for.
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

namespace armopt::dynamics {

template <class S, class VecQ, class VecV, class VecA>
const typename DataTpl<S>::VecX& inverseDynamics(const Model& model, DataTpl<S>& data,
                                                 const Eigen::MatrixBase<VecQ>& q,
                                                 const Eigen::MatrixBase<VecV>& qd,
                                                 const Eigen::MatrixBase<VecA>& qdd);

// After inverseDynamics: data.f[i] (force of link i-1 on link i, frame i-1) and
// data.r[i] = S_i^T tau_i (constraint torque about pin_i, frame i-1).
template <class S>
void jointReactions(const Model& model, DataTpl<S>& data);

// Joint-space inertia matrix M(q) by the composite rigid body algorithm (one backward pass of
// composite inertias, one forward projection per column).
// Source: Featherstone (2008), Table 6.2 (CRBA). Writes the n x n matrix into `M`.
template <class S, class VecQ>
void massMatrix(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& M);

// Kinetic energy sum(1/2 m |v|^2 + 1/2 w^T J w) and potential energy sum(m g z) of the arm.
template <class S, class VecQ, class VecV>
S kineticEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                const Eigen::MatrixBase<VecV>& qd);
template <class S, class VecQ>
S potentialEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);

}  // namespace armopt::dynamics

#include "armopt/dynamics/rnea.hxx"
