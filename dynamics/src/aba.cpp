// The double-precision articulated-body algorithm, compiled once (aba.hpp).
#include "armopt/dynamics/aba.hpp"

namespace armopt::dynamics {

const Eigen::VectorXd& aba(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& u) {
  return generic::aba(model, data, q, qd, u);
}

}  // namespace armopt::dynamics
