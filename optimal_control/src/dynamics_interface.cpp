#include "armopt/optimal_control/dynamics_interface.hpp"

#include "armopt/core/differences.hpp"

namespace armopt::optimal_control {
namespace {

// H = sum_k lambda_k d2 y_k/dz2 by central differences of the Jacobian [Jx Ju] of y(x, u),
// column by column, then symmetrized. jac(x, u, Jx, Ju) evaluates the Jacobian.
template <class Jac>
void centralDifferenceHessian(const ConstVectorRef& x, const ConstVectorRef& u,
                                const ConstVectorRef& lambda, MatrixRef H, Jac&& jac) {
  const Eigen::Index nx = x.size(), nu = u.size(), ny = lambda.size();
  Eigen::VectorXd xp = x, up = u, xm = x, um = u;
  Eigen::MatrixXd Jxp(ny, nx), Jup(ny, nu), Jxm(ny, nx), Jum(ny, nu);
  for (Eigen::Index i = 0; i < nx + nu; ++i) {
    double& cp = i < nx ? xp(i) : up(i - nx);
    double& cm = i < nx ? xm(i) : um(i - nx);
    const double c = cp;
    const double step = core::differenceStep(c);
    cp = c + step;
    cm = c - step;
    const double h2 = cp - cm;  // the step actually taken
    jac(xp, up, Jxp, Jup);
    jac(xm, um, Jxm, Jum);
    cp = c;
    cm = c;
    H.col(i).head(nx).noalias() = (Jxp - Jxm).transpose() * lambda / h2;
    H.col(i).tail(nu).noalias() = (Jup - Jum).transpose() * lambda / h2;
  }
  const Eigen::MatrixXd sym = 0.5 * (H + H.transpose());
  H = sym;
}

}  // namespace

void ContinuousDynamics::hessian(const ConstVectorRef& x, const ConstVectorRef& u,
                                 const ConstVectorRef& lambda, MatrixRef H) const {
  Eigen::VectorXd xdot(nx());
  centralDifferenceHessian(x, u, lambda, H,
                             [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& uu,
                                 Eigen::MatrixXd& A, Eigen::MatrixXd& B) { jacobian(xx, uu, xdot, A, B); });
}

BoolMatrix ContinuousDynamics::jacobianPattern() const {
  return BoolMatrix::Constant(nx(), nx() + nu(), true);
}

void PathConstraint::hessian(const ConstVectorRef& x, const ConstVectorRef& u,
                             const ConstVectorRef& lambda, MatrixRef H) const {
  Eigen::VectorXd g(ng());
  centralDifferenceHessian(x, u, lambda, H,
                             [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& uu,
                                 Eigen::MatrixXd& Gx, Eigen::MatrixXd& Gu) { jacobian(xx, uu, g, Gx, Gu); });
}

}  // namespace armopt::optimal_control
