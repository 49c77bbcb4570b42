// LQR for (A, B) and at an equilibrium of the arm; the zero-order-hold discretization.
#include "armopt/control/lqr.hpp"
#include "riccati_internal.hpp"

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/step.hpp"

#include <Eigen/Cholesky>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace {

std::string formatVector(const Eigen::VectorXd& v) {
  std::ostringstream s;
  s.precision(10);
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  return s.str();
}

struct Linearization {
  Eigen::VectorXd x, u;
  Eigen::MatrixXd A, B;
};

// Checks the equilibrium, finds u*, and linearizes exactly there.
Linearization linearizeAtEquilibrium(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                                     const EquilibriumLqrOptions& options, const std::string& who) {
  const int nq = model.nq(), nx = model.nx();
  if (x.size() != nx)
    throw std::invalid_argument(who + ": the equilibrium state must have " + std::to_string(nx) +
                                " entries (q, qd) for the model's " + std::to_string(nq) + " joints, not " +
                                std::to_string(x.size()));
  if (!x.allFinite()) throw std::invalid_argument(who + ": the equilibrium state must be finite");
  // With viscous friction a moving arm is never at rest: refuse before anything is computed.
  for (int i = 0; i < nq; ++i)
    if (x[nq + i] != 0.0)
      throw std::invalid_argument(who + ": x = (q, qd) with qd" + std::to_string(i + 1) + " = " +
                                  internal::shortNumber(x[nq + i]) +
                                  " is not an equilibrium; an equilibrium of the arm is at rest: set qd = 0");
  if (!(options.equilibrium_tolerance > 0.0))
    throw std::invalid_argument(who + ": equilibrium_tolerance must be positive");
  Linearization lin;
  lin.x = x;
  const Eigen::VectorXd hold = holdingTorque(model, x.head(nq));
  if (options.u_equilibrium) {
    if (options.u_equilibrium->size() != nq)
      throw std::invalid_argument(who + ": u_equilibrium must have " + std::to_string(nq) + " entries, not " +
                                  std::to_string(options.u_equilibrium->size()));
    lin.u = *options.u_equilibrium;
  } else {
    lin.u = hold;
  }
  dynamics::DifferentiableStep step(model, {dynamics::DerivativeMethod::Jet});
  Eigen::VectorXd f(nx);
  lin.A.resize(nx, nx);
  lin.B.resize(nx, nq);
  step.jacobian(lin.x, lin.u, f, lin.A, lin.B);
  const double imbalance = f.cwiseAbs().maxCoeff();
  if (!(imbalance <= options.equilibrium_tolerance))
    throw std::invalid_argument(who + ": u = (" + formatVector(lin.u) + ") does not hold the arm at q = (" +
                                formatVector(x.head(nq)) + "): ||f(x, u)||_inf = " + internal::shortNumber(imbalance) + " > " +
                                internal::shortNumber(options.equilibrium_tolerance) + "; the holding torque there is (" +
                                formatVector(hold) + "): pass it, or leave u_equilibrium unset");
  return lin;
}

EquilibriumLqr assemble(const Linearization& lin, const LinearQuadraticRegulatorResult& design) {
  EquilibriumLqr result;
  result.x_equilibrium = lin.x;
  result.u_equilibrium = lin.u;
  result.A = lin.A;
  result.B = lin.B;
  result.K = design.K;
  result.S = design.S;
  result.closed_loop_eigenvalues = design.closed_loop_eigenvalues;
  result.riccati_residual = design.riccati_residual;
  return result;
}

}  // namespace

LinearQuadraticRegulatorResult linearQuadraticRegulator(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                        const CareOptions& options) {
  const RiccatiSolution care = continuousAlgebraicRiccatiEquation(A, B, Q, R, options);
  LinearQuadraticRegulatorResult result;
  result.S = care.S;
  // R was checked symmetric positive definite by the solver; symmetrize as it did.
  const Eigen::MatrixXd Rs = 0.5 * (R + R.transpose());
  result.K = Rs.llt().solve(B.transpose() * care.S);
  result.closed_loop_eigenvalues = sortedEigenvalues(A - B * result.K);
  result.riccati_residual = care.relative_residual;
  result.riccati_iterations = care.iterations;
  return result;
}

LinearQuadraticRegulatorResult discreteTimeLinearQuadraticRegulator(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                                    const DareOptions& options) {
  const RiccatiSolution dare = discreteAlgebraicRiccatiEquation(A, B, Q, R, options);
  LinearQuadraticRegulatorResult result;
  result.S = dare.S;
  const Eigen::MatrixXd Rs = 0.5 * (R + R.transpose());
  const Eigen::MatrixXd BtS = B.transpose() * dare.S;
  result.K = (Rs + BtS * B).llt().solve(BtS * A);
  result.closed_loop_eigenvalues = sortedEigenvalues(A - B * result.K);
  result.riccati_residual = dare.relative_residual;
  result.riccati_iterations = dare.iterations;
  return result;
}

ZeroOrderHold zeroOrderHold(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                            double period) {
  const Eigen::Index n = A.rows(), m = B.cols();
  if (A.cols() != n || B.rows() != n)
    throw std::invalid_argument("zeroOrderHold: A must be square and B must have A's rows");
  if (!(period > 0.0) || !std::isfinite(period))
    throw std::invalid_argument("zeroOrderHold: the period must be positive and finite, not " + internal::shortNumber(period));
  if (!A.allFinite() || !B.allFinite()) throw std::invalid_argument("zeroOrderHold: A and B must be finite");
  // Van Loan: expm([A B; 0 0] h) = [expm(A h), int_0^h expm(A s) ds B; 0, I].
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * period;
  M.topRightCorner(n, m) = B * period;
  const Eigen::MatrixXd E = M.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

Eigen::VectorXd holdingTorque(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (q.size() != model.nq())
    throw std::invalid_argument("holdingTorque: q must have " + std::to_string(model.nq()) + " entries, not " +
                                std::to_string(q.size()));
  dynamics::Data data(model);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nq());
  return dynamics::inverseDynamics(model, data, q, zero, zero);
}

Eigen::VectorXd EquilibriumLqr::control(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  return u_equilibrium - K * (x - x_equilibrium);
}

EquilibriumLqr linearQuadraticRegulator(const dynamics::Model& model,
                                        const Eigen::Ref<const Eigen::VectorXd>& x_equilibrium,
                                        const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                        const Eigen::Ref<const Eigen::MatrixXd>& R,
                                        const EquilibriumLqrOptions& options) {
  const Linearization lin = linearizeAtEquilibrium(model, x_equilibrium, options, "linearQuadraticRegulator");
  return assemble(lin, linearQuadraticRegulator(lin.A, lin.B, Q, R, options.care));
}

EquilibriumLqr discreteTimeLinearQuadraticRegulator(const dynamics::Model& model,
                                                    const Eigen::Ref<const Eigen::VectorXd>& x_equilibrium,
                                                    double period, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                    const EquilibriumLqrOptions& options) {
  if (!(period > 0.0) || !std::isfinite(period))
    throw std::invalid_argument(
        "discreteTimeLinearQuadraticRegulator: the controller period must be positive and "
        "finite (s), not " +
        internal::shortNumber(period));
  const Linearization lin =
      linearizeAtEquilibrium(model, x_equilibrium, options, "discreteTimeLinearQuadraticRegulator");
  const ZeroOrderHold zoh = zeroOrderHold(lin.A, lin.B, period);
  EquilibriumLqr result = assemble(lin, discreteTimeLinearQuadraticRegulator(zoh.A, zoh.B, Q, R, options.dare));
  result.period = period;
  result.A_d = zoh.A;
  result.B_d = zoh.B;
  return result;
}

}  // namespace armopt::control
