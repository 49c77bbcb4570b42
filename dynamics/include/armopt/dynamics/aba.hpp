// Forward dynamics in reduced coordinates: the articulated-body algorithm, the fast path.
//
// Source: R. Featherstone, Rigid Body Dynamics Algorithms, Springer 2008, Table 7.1 (ABA), here in
// world coordinates (spatial vectors [angular; linear] about the world origin), as Pinocchio's
// aba does: the motion subspaces move with the links but the articulated inertias and bias forces
// of the children add to their parents' without any change of frame, which removes the 6x6
// inertia transform per link. Gravity enters as a fictitious upward acceleration of the base.
// O(n) in the number of links.
//
// Returns data.qdd: the joint accelerations of  M(q) qdd + b(q, qd) = u - k qd.
// Also leaves data.rot, R_in0, o_in0 and o_in_parent as forwardKinematics would (not R_in_parent).
// Uses the inertial parameters and friction held in `data` (see setParameters).
//
// Two forms of each algorithm (as Pinocchio's explicit instantiation does, without its macros):
// for double, a plain function over Eigen::Ref arguments, compiled once in the library (blocks,
// maps and fixed-size vectors bind without a copy; an expression argument is evaluated into a
// temporary first); for any other scalar (ceres::Jet, long double, ...), a template that callers
// instantiate themselves. Both run the one implementation in namespace generic (the .hxx), which
// a caller may also use directly.
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

#include <type_traits>

namespace armopt::dynamics {

namespace generic {
template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u);
}  // namespace generic

const Eigen::VectorXd& aba(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& u);

template <class S, class VecQ, class VecV, class VecU>
  requires(!std::is_same_v<S, double>)
inline const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                            const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u) {
  return generic::aba(model, data, q, qd, u);
}

}  // namespace armopt::dynamics

#include "armopt/dynamics/aba.hxx"
