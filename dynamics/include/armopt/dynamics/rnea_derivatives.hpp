// First derivatives of the recursive Newton-Euler algorithm (rnea.hpp) at fixed accelerations:
//
//   dtau = d tau_ID(q, qd, qdd) / d(q, qd)   (n x 2n, viscous friction included),
//
// exact to rounding, by ceres::Jet forward differentiation with DifferentiableStep's lanes
// (step.hpp), so the one compiled Jet recursion serves both. With the identity of the forward and
// the inverse dynamics (Carpentier & Mansard, "Analytical derivatives of rigid body dynamics
// algorithms", RSS 2018) this gives dqdd/d(q, qd) = -M^-1 dtau at qdd = FD(q, qd, u).
//
// The parameters are the model's nominal densities and friction. Allocation-free after
// construction; one object serves one thread at a time.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <memory>

namespace armopt::dynamics {

class InverseDynamicsDerivatives {
 public:
  // Keeps a reference to `model`, which must outlive this object.
  explicit InverseDynamicsDerivatives(const Model& model);
  InverseDynamicsDerivatives(Model&&) = delete;  // would dangle
  ~InverseDynamicsDerivatives();
  InverseDynamicsDerivatives(InverseDynamicsDerivatives&&) noexcept;
  InverseDynamicsDerivatives& operator=(InverseDynamicsDerivatives&&) noexcept;

  // dtau (resized to n x 2n on first use) at x = (q, qd) and the accelerations qdd (n).
  void compute(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::MatrixXd& dtau);

 private:
  struct Workspace;
  const Model* model_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace armopt::dynamics
