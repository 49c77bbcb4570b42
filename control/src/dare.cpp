// The discrete algebraic Riccati equation: structure-preserving doubling and Hewer-Newton.
#include "armopt/control/riccati.hpp"

#include "riccati_internal.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace armopt::control {
namespace {

constexpr double kTiny = std::numeric_limits<double>::min();

// As in care.cpp: the tolerance, or a small change that no longer shrinks (the rounding floor).
bool converged(double change, double previous_change, double tolerance) {
  return change <= tolerance || (change < 1e-8 && change >= 0.5 * previous_change);
}

RiccatiSolution dareDoubling(const Eigen::MatrixXd& A, const Eigen::MatrixXd& G, const Eigen::MatrixXd& Q,
                             const RiccatiOptions& options) {
  const Eigen::Index n = A.rows();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd Ak = A, Gk = G, Hk = Q;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(n);
  const double a_scale = std::max(A.norm(), kTiny);
  double previous_change = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool done = false;
  while (!done) {
    if (++iterations > options.max_iterations)
      throw std::runtime_error("discreteAlgebraicRiccatiEquation: the doubling iteration did not converge in " +
                               std::to_string(options.max_iterations) +
                               " iterations: the closed loop has eigenvalues on or near the unit circle "
                               "(the problem is at the edge of stabilizability or detectability)");
    // I + G_k H_k has eigenvalues >= 1 (G_k, H_k >= 0): LU with partial pivoting is safe.
    lu.compute(I + Gk * Hk);
    const Eigen::MatrixXd W_A = lu.solve(Ak);  // (I + G H)^-1 A_k
    const Eigen::MatrixXd W_G = lu.solve(Gk);  // (I + G H)^-1 G_k
    Eigen::MatrixXd H_next = Hk + Ak.transpose() * (Hk * W_A);
    Eigen::MatrixXd G_next = Gk + Ak * W_G * Ak.transpose();
    Eigen::MatrixXd A_next = Ak * W_A;
    // Symmetry is the structure that makes the iterates converge to the symmetric S; restore it
    // against rounding every step.
    H_next = internal::symmetricPart(H_next);
    G_next = internal::symmetricPart(G_next);
    const double change = internal::relativeChange(H_next, Hk);
    Hk.swap(H_next);
    Gk.swap(G_next);
    Ak.swap(A_next);
    // A_k ~ (A - B K)^(2^k): once it is below rounding relative to A, H no longer moves.
    done = converged(change, previous_change, options.convergence_tolerance) ||
           Ak.norm() <= std::numeric_limits<double>::epsilon() * a_scale;
    previous_change = change;
  }
  RiccatiSolution solution;
  solution.S = Hk;
  solution.iterations = iterations;
  return solution;
}

// A'SA - S - A'SB (R + B'SB)^-1 B'SA + Q, accumulated in extended precision and rounded once
// (iterative refinement: the correction is only as good as the residual it is solved from).
Eigen::MatrixXd residualMatrix(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                               const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  return internal::dareResidualExtended(A, B, Q, R, S).matrix;
}

// K = (R + B'SB)^-1 B'S A.
Eigen::MatrixXd discreteGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& R,
                             const Eigen::MatrixXd& S) {
  const Eigen::MatrixXd BtS = B.transpose() * S;
  return (R + BtS * B).llt().solve(BtS * A);
}

// The first stabilizing gain of the Riccati difference equation S_(k+1) = Q + A'S_k (A - B K_k)
// from S_0 = 0: the finite-horizon optimal gains converge to the stabilizing one.
Eigen::MatrixXd riccatiDifferenceGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                                      const Eigen::MatrixXd& R, int max_steps) {
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(A.rows(), A.rows());
  for (int step = 0; step <= max_steps; ++step) {
    const Eigen::MatrixXd K = discreteGain(A, B, R, S);
    if (internal::stabilityMeasure(A - B * K, TimeDomain::Discrete) < 1.0) return K;
    S = Q + A.transpose() * S * (A - B * K);
    S = internal::symmetricPart(S);
  }
  throw std::runtime_error("discreteAlgebraicRiccatiEquation (Newton): no stabilizing gain after " +
                           std::to_string(max_steps) +
                           " Riccati difference steps; pass DareOptions::initial_gain, or use doubling");
}

RiccatiSolution dareNewton(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                           const Eigen::MatrixXd& R, const RiccatiOptions& options) {
  Eigen::MatrixXd K;
  if (options.initial_gain) {
    K = internal::checkedInitialGain(A, B, *options.initial_gain, TimeDomain::Discrete,
                                     "discreteAlgebraicRiccatiEquation");
  } else if (internal::stabilityMeasure(A, TimeDomain::Discrete) < 1.0) {
    K = Eigen::MatrixXd::Zero(B.cols(), A.rows());
  } else {
    if (options.max_initial_steps < 0)
      throw std::invalid_argument("discreteAlgebraicRiccatiEquation: max_initial_steps must be >= 0");
    K = riccatiDifferenceGain(A, B, Q, R, options.max_initial_steps);
  }
  // The first step from K0, which need not come from any S; then Hewer's steps in increment form,
  // S <- S + D with A_c'D A_c - D = -Res(S) and A_c = A - B K(S), which is the textbook step
  // (A_c'S' A_c - S' + Q + K'R K = 0) rearranged: solving for the small D from the small residual
  // keeps the Stein solver's rounding relative to the residual instead of to S.
  Eigen::MatrixXd S = solveDiscreteLyapunov(A - B * K, Q + K.transpose() * R * K);
  S = internal::symmetricPart(S);
  Eigen::MatrixXd residual = residualMatrix(A, B, Q, R, S);
  // At the rounding floor the iterates wander by the Stein solver's error: keep the best.
  Eigen::MatrixXd best = S;
  double best_residual = residual.norm();
  int iterations = 1;
  for (;;) {
    if (++iterations > options.max_iterations)
      throw std::runtime_error("discreteAlgebraicRiccatiEquation (Newton): no convergence in " +
                               std::to_string(options.max_iterations) +
                               " iterations (the problem is at the edge of stabilizability or detectability)");
    K = discreteGain(A, B, R, S);
    Eigen::MatrixXd D = solveDiscreteLyapunov(A - B * K, residual);
    D = internal::symmetricPart(D);
    S += D;
    const double r_now = residual.norm();
    residual = residualMatrix(A, B, Q, R, S);
    const double r_next = residual.norm();
    if (r_next < best_residual) {
      best = S;
      best_residual = r_next;
    }
    const double change = D.norm() / std::max(S.norm(), kTiny);
    // As for the CARE: a step at the tolerance, or a small one that no longer lowers the residual.
    if (change <= options.convergence_tolerance || (change < 1e-8 && !(r_next < r_now))) break;
  }
  S = best;
  RiccatiSolution solution;
  solution.S = S;
  solution.iterations = iterations;
  return solution;
}

}  // namespace

double dareResidual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return internal::dareResidualExtended(A, B, Q, R, S).relative;
}

RiccatiSolution discreteAlgebraicRiccatiEquation(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                 const DareOptions& options) {
  const internal::CheckedWeights w =
      internal::checkRiccatiInputs(A, B, Q, R, TimeDomain::Discrete, options, "discreteAlgebraicRiccatiEquation");
  const Eigen::MatrixXd Am = A, Bm = B;
  RiccatiSolution solution;
  if (options.method == DareMethod::Doubling) {
    const Eigen::MatrixXd G = Bm * w.R.llt().solve(Bm.transpose());
    solution = dareDoubling(Am, 0.5 * (G + G.transpose()), w.Q, options);
  } else {
    solution = dareNewton(Am, Bm, w.Q, w.R, options);
  }
  solution.relative_residual = dareResidual(A, B, w.Q, w.R, solution.S);
  return solution;
}

}  // namespace armopt::control
