// The double-precision kinematics, compiled once (kinematics.hpp).
#include "armopt/dynamics/kinematics.hpp"

namespace armopt::dynamics {

void forwardKinematics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  generic::forwardKinematics(model, data, q);
}
void forwardKinematics(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& qd) {
  generic::forwardKinematics(model, data, q, qd);
}
void worldPlacements(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  generic::worldPlacements(model, data, q);
}
void worldPlacementsAndInertias(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  generic::worldPlacementsAndInertias(model, data, q);
}

}  // namespace armopt::dynamics
