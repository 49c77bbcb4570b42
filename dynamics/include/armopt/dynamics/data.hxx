#pragma once

#include <stdexcept>
#include <string>

namespace armopt::dynamics {

template <class S>
DataTpl<S>::DataTpl(const Model& model) : n(model.nq()) {
  const auto sz = static_cast<std::size_t>(n);
  mass.assign(sz, S(0));
  inertia.assign(sz, Vec3::Zero());
  friction = VecX::Zero(n);
  rot.assign(sz, JointRotation<S>());
  R_in_parent.assign(sz, Mat3::Identity());
  o_in_parent.assign(sz, Vec3::Zero());
  R_in0.assign(sz, Mat3::Identity());
  o_in0.assign(sz, Vec3::Zero());
  w.assign(sz, Vec3::Zero());
  v.assign(sz, Vec3::Zero());
  c.assign(sz, Vec6::Zero());
  pA.assign(sz, Vec6::Zero());
  IA.assign(sz, Mat6::Zero());
  U.assign(sz, Vec6::Zero());
  Dinv.assign(sz, S(0));
  uu.assign(sz, S(0));
  acc.assign(sz, Vec6::Zero());
  force.assign(sz, Vec6::Zero());
  C.assign(sz, Mat6X::Zero(6, n));
  hrow.assign(sz, Vec6::Zero());
  Z.assign(sz, Mat5X::Zero(5, n));
  z.assign(sz, Vec5::Zero());
  work6 = Mat6X::Zero(6, n);
  reduced_system = MatX::Zero(n, n);
  reduced_rhs = VecX::Zero(n);
  lu = Eigen::PartialPivLU<MatX>(n);
  qdd = VecX::Zero(n);
  tau = VecX::Zero(n);
  f.assign(sz, Vec3::Zero());
  r.assign(sz, Vec2::Zero());
  resetParameters(model, *this);
}

namespace detail {
// Flattened: for ceres::Jet scalars GCC otherwise leaves the Eigen kernels of every Jet operation
// out of line. Separate from setParameters so that its error paths are not inlined too.
template <class S>
[[gnu::flatten]] void assignParameters(const Model& model, DataTpl<S>& data,
                                       const Eigen::Matrix<S, Eigen::Dynamic, 1>& densities,
                                       const Eigen::Matrix<S, Eigen::Dynamic, 1>& friction) {
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    data.mass[i] = densities[i] * l.volume();
    data.inertia[i] = data.mass[i] * l.unitInertia().template cast<S>();
    data.friction[i] = friction.size() == 1 ? friction[0] : friction[i];
  }
}
}  // namespace detail

template <class S>
void setParameters(const Model& model, DataTpl<S>& data, const Eigen::Matrix<S, Eigen::Dynamic, 1>& densities,
                   const Eigen::Matrix<S, Eigen::Dynamic, 1>& friction) {
  const int n = model.nq();
  if (densities.size() != n)
    throw std::invalid_argument("setParameters: " + std::to_string(densities.size()) + " densities for " +
                                std::to_string(n) + " links");
  if (friction.size() != 1 && friction.size() != n)
    throw std::invalid_argument("setParameters: friction needs 1 or " + std::to_string(n) + " entries, got " +
                                std::to_string(friction.size()));
  detail::assignParameters(model, data, densities, friction);
}

template <class S>
void resetParameters(const Model& model, DataTpl<S>& data) {
  const int n = model.nq();
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[i];
    data.mass[i] = S(l.mass());
    data.inertia[i] = l.inertiaDiagonal().template cast<S>();
    data.friction[i] = S(model.frictionOf(i));
  }
}

// Compiled once in the library (src/data.cpp) for double; other scalars instantiate where used.
extern template struct DataTpl<double>;
extern template void setParameters<double>(const Model&, DataTpl<double>&, const Eigen::VectorXd&,
                                           const Eigen::VectorXd&);
extern template void resetParameters<double>(const Model&, DataTpl<double>&);

}  // namespace armopt::dynamics
