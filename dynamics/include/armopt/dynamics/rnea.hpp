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

#include <type_traits>

namespace armopt::dynamics {

namespace generic {
template <class S, class VecQ, class VecV, class VecA>
const typename DataTpl<S>::VecX& inverseDynamics(const Model& model, DataTpl<S>& data,
                                                 const Eigen::MatrixBase<VecQ>& q,
                                                 const Eigen::MatrixBase<VecV>& qd,
                                                 const Eigen::MatrixBase<VecA>& qdd);
template <class S>
void jointReactions(const Model& model, DataTpl<S>& data);
template <class S, class VecQ>
void massMatrix(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& M);
template <class S, class VecQ, class VecV>
S kineticEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                const Eigen::MatrixBase<VecV>& qd);
template <class S, class VecQ>
S potentialEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q);
}  // namespace generic

// double: compiled once in the library (see aba.hpp for the two forms).
using ConstVectorRef = Eigen::Ref<const Eigen::VectorXd>;
const Eigen::VectorXd& inverseDynamics(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd,
                                       const ConstVectorRef& qdd);
void jointReactions(const Model& model, Data& data);
void massMatrix(const Model& model, Data& data, const ConstVectorRef& q, Eigen::MatrixXd& M);
double kineticEnergy(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd);
double potentialEnergy(const Model& model, Data& data, const ConstVectorRef& q);

// Other scalars (the accelerations may be of another scalar type than the data: a double qdd
// with Jet data differentiates at fixed accelerations).
template <class S, class VecQ, class VecV, class VecA>
  requires(!std::is_same_v<S, double>)
inline const typename DataTpl<S>::VecX& inverseDynamics(const Model& model, DataTpl<S>& data,
                                                        const Eigen::MatrixBase<VecQ>& q,
                                                        const Eigen::MatrixBase<VecV>& qd,
                                                        const Eigen::MatrixBase<VecA>& qdd) {
  return generic::inverseDynamics(model, data, q, qd, qdd);
}
template <class S>
  requires(!std::is_same_v<S, double>)
inline void jointReactions(const Model& model, DataTpl<S>& data) {
  generic::jointReactions(model, data);
}
template <class S, class VecQ>
  requires(!std::is_same_v<S, double>)
inline void massMatrix(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                       Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& M) {
  generic::massMatrix(model, data, q, M);
}
template <class S, class VecQ, class VecV>
  requires(!std::is_same_v<S, double>)
inline S kineticEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                       const Eigen::MatrixBase<VecV>& qd) {
  return generic::kineticEnergy(model, data, q, qd);
}
template <class S, class VecQ>
  requires(!std::is_same_v<S, double>)
inline S potentialEnergy(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  return generic::potentialEnergy(model, data, q);
}

}  // namespace armopt::dynamics

#include "armopt/dynamics/rnea.hxx"
