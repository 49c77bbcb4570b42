// Forward dynamics in reduced coordinates: the articulated-body algorithm, the fast path.
//
// Source: R. Featherstone, Rigid Body Dynamics Algorithms, Springer 2008, Table 7.1 (ABA), written
// in link frames at the centres of mass with spatial vectors ordered [angular; linear]. Gravity
// enters as a fictitious upward acceleration of the base. O(n) in the number of links.
//
// Returns data.qdd: the joint accelerations of  M(q) qdd + b(q, qd) = u - k qd.
// Uses the inertial parameters and friction held in `data` (see setParameters).
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

namespace armopt::dynamics {

template <class S, class VecQ, class VecV, class VecU>
const typename DataTpl<S>::VecX& aba(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                                     const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecU>& u);

}  // namespace armopt::dynamics

#include "armopt/dynamics/aba.hxx"
