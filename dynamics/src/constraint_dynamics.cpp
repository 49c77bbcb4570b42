// The double-precision constraint formulation, compiled once (constraint_dynamics.hpp).
#include "armopt/dynamics/constraint_dynamics.hpp"

namespace armopt::dynamics {

const Eigen::VectorXd& constraintDynamics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                                          const Eigen::Ref<const Eigen::VectorXd>& qd,
                                          const Eigen::Ref<const Eigen::VectorXd>& u) {
  return generic::constraintDynamics(model, data, q, qd, u);
}
void assembleConstraintSystem(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                              const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& u,
                              Eigen::MatrixXd& F, Eigen::VectorXd& h) {
  generic::assembleConstraintSystem(model, data, q, qd, u, F, h);
}

}  // namespace armopt::dynamics
