// The double-precision recursive Newton-Euler algorithm and its relatives (the analytic
// derivatives of rnea_derivatives.hpp among them), compiled once (rnea.hpp).
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_derivatives.hpp"

namespace armopt::dynamics {

const Eigen::VectorXd& inverseDynamics(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd,
                                       const ConstVectorRef& qdd) {
  return generic::inverseDynamics(model, data, q, qd, qdd);
}
void jointReactions(const Model& model, Data& data) { generic::jointReactions(model, data); }
void massMatrix(const Model& model, Data& data, const ConstVectorRef& q, Eigen::MatrixXd& M) {
  generic::massMatrix(model, data, q, M);
}
double kineticEnergy(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd) {
  return generic::kineticEnergy(model, data, q, qd);
}
double potentialEnergy(const Model& model, Data& data, const ConstVectorRef& q) {
  return generic::potentialEnergy(model, data, q);
}
void inverseDynamicsDerivatives(const Model& model, Data& data, RneaDerivativeWorkspace<double>& ws,
                                const ConstVectorRef& q, const ConstVectorRef& qd, const ConstVectorRef& qdd,
                                Eigen::Ref<Eigen::MatrixXd> dtau) {
  generic::inverseDynamicsDerivatives(model, data, ws, q, qd, qdd, dtau);
}
void inverseDynamicsDerivativesFromBias(const Model& model, Data& data, RneaDerivativeWorkspace<double>& ws,
                                        const ConstVectorRef& qd, const ConstVectorRef& qdd,
                                        Eigen::Ref<Eigen::MatrixXd> dtau) {
  generic::inverseDynamicsDerivativesFromBias(model, data, ws, qd, qdd, dtau);
}

}  // namespace armopt::dynamics
