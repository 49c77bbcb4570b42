// The arm's variational right-hand side in one fused pass, for the period map (period_map.hpp):
//
//   z = (x, vec Phi_x, vec Phi_u)  ->  zdot = (f(x, u), F_x Phi_x, F_x Phi_u + F_u),
//
// x = (q, qd), f = (qd, qdd(q, qd, u)) at the model's nominal parameters, vec column-major. The
// Jacobians come from the identity of the forward and the inverse dynamics (Carpentier & Mansard,
// "Analytical derivatives of rigid body dynamics algorithms", RSS 2018): dqdd/du = M^-1 and
// dqdd/d(q, qd) = -M^-1 dtau_ID/d(q, qd) at qdd fixed, with dtau_ID from the analytic derivatives
// of the recursive Newton-Euler algorithm (dynamics/rnea_derivatives.hpp: the forward-mode
// recursion over the revolute joints, with the Jet pass as its test's reference). What is fused:
// one Cholesky factor of M(q) serves qdd, the u columns and every sensitivity column, and the
// sensitivity products use the structure of f (the qd rows of F_x are [0 I]), so no F_x is formed:
//   dPhi_top = Phi_bottom,   dPhi_bottom = M^-1 (E_u - dtau_ID/dx Phi),
// E_u the unit columns of the u block. The same numbers as ArmDynamics::jacobian followed by the
// products, to rounding (tests/control/test_tvlqr_period_map.cpp), for about half the work.
//
// Returns zdot; allocation-free after construction; one object serves one thread at a time.
// Refuses (std::domain_error) a state whose mass matrix is not positive definite.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <memory>

namespace armopt::control {

class ArmVariationalRhs {
 public:
  // Keeps a reference to `model`, which must outlive this object.
  explicit ArmVariationalRhs(const dynamics::Model& model);
  ArmVariationalRhs(dynamics::Model&&) = delete;  // would dangle
  ~ArmVariationalRhs();
  ArmVariationalRhs(ArmVariationalRhs&&) noexcept;
  ArmVariationalRhs& operator=(ArmVariationalRhs&&) noexcept;

  int nx() const { return 2 * n_; }
  int nu() const { return n_; }
  // The length of z: nx (1 + nx + nu).
  int size() const { return 2 * n_ * (1 + 3 * n_); }

  // zdot = the right-hand side at z under the torques u; z and zdot of length size().
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, const Eigen::Ref<const Eigen::VectorXd>& u,
                Eigen::Ref<Eigen::VectorXd> zdot);

 private:
  struct Workspace;
  const dynamics::Model* model_;
  int n_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace armopt::control
