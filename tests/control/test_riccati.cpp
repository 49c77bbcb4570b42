// The Riccati solvers: closed forms, residuals and the agreement of two independent methods on
// random systems, the Lyapunov and Stein solvers, and the refusals.
//
// Tolerances. A backward-stable solver returns the exact solution of a problem perturbed by a few
// eps relative; its forward error is that times the equation's condition number. Two kinds of
// bound follow:
// - closed forms are well conditioned (condition O(1), stated per test), so each solver must match
//   them to 1e-13, about 500 eps: room for the O(n) rounding of each of the O(10) iterations;
// - on random systems the conditioning varies, so the agreement of two methods is judged against
//   the first-order forward error implied by each solution's own residual: with the closed loop
//   A_c = A - B K, S* - S = L^-1(Res(S)) + O(|S* - S|^2), where L(X) = A_c'X + X A_c (continuous)
//   or A_c'X A_c - X (discrete), so |S1 - S2| <= |L^-1(Res1)| + |L^-1(Res2)| to first order; the
//   test allows 10 times that (the second-order term and the rounding of the residual itself).
// The residual bar, 1e-10 relative, is asserted as it is.
#include "armopt/control/lqr.hpp"
#include "armopt/control/riccati.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "control/helpers.hpp"

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

namespace armopt::control {
namespace {

using armopt::control::test::gaussian;
using armopt::control::test::scientific;
using armopt::control::test::thrownMessage;
using armopt::control::test::relative;

CareOptions care(CareMethod method) {
  CareOptions o;
  o.method = method;
  return o;
}
DareOptions dare(DareMethod method) {
  DareOptions o;
  o.method = method;
  return o;
}

// The residual matrices, for the first-order forward-error estimate of the header comment.
Eigen::MatrixXd careResidualMatrix(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                                   const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  return A.transpose() * S + S * A - S * B * R.llt().solve(B.transpose()) * S + Q;
}
Eigen::MatrixXd dareResidualMatrix(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                                   const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  const Eigen::MatrixXd BtSA = B.transpose() * S * A;
  return A.transpose() * S * A - S - BtSA.transpose() * (R + B.transpose() * S * B).llt().solve(BtSA) + Q;
}
// |L^-1(Res)|_F / |S|_F for the continuous closed loop of S.
double careForwardError(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                        const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  const Eigen::MatrixXd K = R.llt().solve(B.transpose() * S);
  return solveContinuousLyapunov(A - B * K, careResidualMatrix(A, B, Q, R, S)).norm() / S.norm();
}
double dareForwardError(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                        const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  const Eigen::MatrixXd BtS = B.transpose() * S;
  const Eigen::MatrixXd K = (R + BtS * B).llt().solve(BtS * A);
  return solveDiscreteLyapunov(A - B * K, dareResidualMatrix(A, B, Q, R, S)).norm() / S.norm();
}

// A symmetric matrix function f(M) through the eigendecomposition.
template <class F>
Eigen::MatrixXd symmetricFunction(const Eigen::MatrixXd& M, F f) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
  return es.eigenvectors() * es.eigenvalues().unaryExpr(f).asDiagonal() * es.eigenvectors().transpose();
}

// ---------------------------------------------------------------------------------------------
// Closed forms.

TEST(Care, DoubleIntegratorClosedForm) {
  // xdot = (x2, u), Q = I, R = 1: S = [sqrt3 1; 1 sqrt3], K = [1 sqrt3]. Well conditioned: the
  // closed-loop poles -sqrt3/2 +- i/2 are O(1) from the axis.
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Identity(1, 1);
  const double r3 = std::sqrt(3.0);
  Eigen::MatrixXd S_exact(2, 2);
  S_exact << r3, 1, 1, r3;
  for (const CareMethod method : {CareMethod::SignFunction, CareMethod::Newton}) {
    const RiccatiSolution s = continuousAlgebraicRiccatiEquation(A, B, Q, R, care(method));
    EXPECT_LT(relative(s.S, S_exact), 1e-13) << static_cast<int>(method);
    EXPECT_LT(s.relative_residual, 1e-14);
  }
  const LinearQuadraticRegulatorResult lqr = linearQuadraticRegulator(A, B, Q, R);
  EXPECT_NEAR(lqr.K(0, 0), 1.0, 1e-13);
  EXPECT_NEAR(lqr.K(0, 1), r3, 1e-13);
  // Poles of s^2 + sqrt3 s + 1, sorted by (re, im).
  ASSERT_EQ(lqr.closed_loop_eigenvalues.size(), 2);
  EXPECT_NEAR(lqr.closed_loop_eigenvalues[0].real(), -r3 / 2, 1e-13);
  EXPECT_NEAR(lqr.closed_loop_eigenvalues[0].imag(), -0.5, 1e-13);
  EXPECT_NEAR(lqr.closed_loop_eigenvalues[1].imag(), 0.5, 1e-13);
}

TEST(Care, ScalarClosedForm) {
  // 2 a s - b^2 s^2 / r + q = 0, stabilizing root s = r (a + sqrt(a^2 + b^2 q / r)) / b^2; the
  // closed loop is -sqrt(a^2 + b^2 q / r). Condition O(1) for these O(1) data.
  struct Case {
    double a, b, q, r;
  };
  for (const Case c :
       {Case{1, 1, 1, 1}, Case{-2, 0.5, 3, 0.1}, Case{3, 2, 0.5, 4}, Case{-1, 1, 0, 1}, Case{0, 1, 1, 2}}) {
    const Eigen::MatrixXd A = Eigen::MatrixXd::Constant(1, 1, c.a), B = Eigen::MatrixXd::Constant(1, 1, c.b);
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Constant(1, 1, c.q), R = Eigen::MatrixXd::Constant(1, 1, c.r);
    const double s = c.r * (c.a + std::sqrt(c.a * c.a + c.b * c.b * c.q / c.r)) / (c.b * c.b);
    for (const CareMethod method : {CareMethod::SignFunction, CareMethod::Newton}) {
      const RiccatiSolution sol = continuousAlgebraicRiccatiEquation(A, B, Q, R, care(method));
      EXPECT_NEAR(sol.S(0, 0), s, 1e-13 * std::max(1.0, s)) << c.a << " " << c.b << " " << c.q << " " << c.r;
    }
    const LinearQuadraticRegulatorResult lqr = linearQuadraticRegulator(A, B, Q, R);
    EXPECT_NEAR(lqr.closed_loop_eigenvalues[0].real(), -std::sqrt(c.a * c.a + c.b * c.b * c.q / c.r), 1e-12);
  }
}

TEST(Dare, ScalarClosedForm) {
  // b^2 s^2 + (r - a^2 r - q b^2) s - q r = 0, the positive root (zero when q = 0 and |a| < 1).
  struct Case {
    double a, b, q, r;
  };
  for (const Case c : {Case{1, 1, 1, 1}, Case{0.5, 2, 3, 0.1}, Case{1.8, 0.7, 0.5, 4}, Case{0.9, 1, 0, 1},
                       Case{-1.3, 1, 2, 1}, Case{0, 1, 1, 1}}) {
    const Eigen::MatrixXd A = Eigen::MatrixXd::Constant(1, 1, c.a), B = Eigen::MatrixXd::Constant(1, 1, c.b);
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Constant(1, 1, c.q), R = Eigen::MatrixXd::Constant(1, 1, c.r);
    const double p = c.r - c.a * c.a * c.r - c.q * c.b * c.b;
    const double s = (-p + std::sqrt(p * p + 4 * c.b * c.b * c.q * c.r)) / (2 * c.b * c.b);
    for (const DareMethod method : {DareMethod::Doubling, DareMethod::Newton}) {
      const RiccatiSolution sol = discreteAlgebraicRiccatiEquation(A, B, Q, R, dare(method));
      EXPECT_NEAR(sol.S(0, 0), s, 1e-13 * std::max(1.0, s)) << c.a << " " << c.b << " " << c.q << " " << c.r;
    }
  }
}

TEST(Care, CommutingClosedFormInSeveralDimensions) {
  // B = R = Q = I and A symmetric: S commutes with A and S^2 - 2 A S - I = 0, so
  // S = A + sqrt(A^2 + I). The closed loop A - S = -sqrt(A^2 + I) has every pole at distance >= 1
  // from the axis: condition O(||A||).
  std::mt19937 rng(11);
  for (int n : {2, 4, 7}) {
    const Eigen::MatrixXd G = gaussian(n, n, rng);
    const Eigen::MatrixXd A = 0.5 * (G + G.transpose());
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    const Eigen::MatrixXd S_exact = A + symmetricFunction(A * A + I, [](double v) { return std::sqrt(v); });
    for (const CareMethod method : {CareMethod::SignFunction, CareMethod::Newton}) {
      const RiccatiSolution s = continuousAlgebraicRiccatiEquation(A, I, I, I, care(method));
      EXPECT_LT(relative(s.S, S_exact), 1e-13) << "n = " << n;
    }
  }
}

TEST(Dare, CommutingClosedFormInSeveralDimensions) {
  // B = R = Q = I and A symmetric: S commutes with A and S^2 - A^2 S - I = 0, so
  // S = (A^2 + sqrt(A^4 + 4 I)) / 2.
  std::mt19937 rng(12);
  for (int n : {2, 4, 7}) {
    const Eigen::MatrixXd G = gaussian(n, n, rng);
    const Eigen::MatrixXd A = 0.5 * (G + G.transpose());
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    const Eigen::MatrixXd A2 = A * A;
    const Eigen::MatrixXd S_exact =
        0.5 * (A2 + symmetricFunction(A2 * A2 + 4 * I, [](double v) { return std::sqrt(v); }));
    for (const DareMethod method : {DareMethod::Doubling, DareMethod::Newton}) {
      const RiccatiSolution s = discreteAlgebraicRiccatiEquation(A, I, I, I, dare(method));
      EXPECT_LT(relative(s.S, S_exact), 1e-13) << "n = " << n;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Random systems: residual and agreement of the two methods.

struct RandomProblem {
  Eigen::MatrixXd A, B, Q, R;
};

// A with unstable modes (Gaussian entries), B with m < n columns, Q = C'C of rank p <= n (so the
// detectability is generic, not by a full-rank Q), R a random SPD matrix.
RandomProblem randomProblem(int n, int m, int p, std::mt19937& rng) {
  RandomProblem P;
  P.A = gaussian(n, n, rng);
  P.B = gaussian(n, m, rng);
  const Eigen::MatrixXd C = gaussian(p, n, rng);
  P.Q = C.transpose() * C;
  const Eigen::MatrixXd W = gaussian(m, m, rng);
  P.R = W * W.transpose() + 0.1 * Eigen::MatrixXd::Identity(m, m);
  return P;
}

TEST(Care, RandomSystemsResidualAndSecondMethod) {
  // 60 plants of 2..8 states and 1..3 inputs; some are badly conditioned (||S|| up to ~1e7 when a
  // mode is barely controllable), which is where the plain sign function loses digits and the
  // refinement earns its keep. The agreement is checked with the plain sign function, so that the
  // two methods share no algebra (the refinement is a Newton step).
  std::mt19937 rng(2024);
  double worst_refined = 0, worst_plain = 0, worst_newton = 0, worst_ratio = 0;
  CareOptions plain = care(CareMethod::SignFunction);
  plain.refinement_steps = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 7, m = 1 + trial % 3, p = 1 + trial % n;
    const RandomProblem P = randomProblem(n, m, p, rng);
    const RiccatiSolution a = continuousAlgebraicRiccatiEquation(P.A, P.B, P.Q, P.R);
    const RiccatiSolution a0 = continuousAlgebraicRiccatiEquation(P.A, P.B, P.Q, P.R, plain);
    const RiccatiSolution b = continuousAlgebraicRiccatiEquation(P.A, P.B, P.Q, P.R, care(CareMethod::Newton));
    EXPECT_LE(a.relative_residual, 1e-10) << "trial " << trial;
    EXPECT_LE(b.relative_residual, 1e-10) << "trial " << trial;
    worst_refined = std::max(worst_refined, a.relative_residual);
    worst_plain = std::max(worst_plain, a0.relative_residual);
    worst_newton = std::max(worst_newton, b.relative_residual);
    const double bound = careForwardError(P.A, P.B, P.Q, P.R, a0.S) + careForwardError(P.A, P.B, P.Q, P.R, b.S);
    const double difference = relative(a0.S, b.S);
    EXPECT_LE(difference, 10 * bound) << "trial " << trial;
    worst_ratio = std::max(worst_ratio, difference / bound);
    // Both stabilizing (otherwise the bound above, built on their closed loops, would mean
    // nothing) and exactly symmetric.
    for (const RiccatiSolution* s : {&a, &a0, &b}) {
      const Eigen::MatrixXd K = P.R.llt().solve(P.B.transpose() * s->S);
      EXPECT_LT(sortedEigenvalues(P.A - P.B * K).real().maxCoeff(), 0.0) << "trial " << trial;
      EXPECT_EQ(s->S, s->S.transpose());
    }
  }
  RecordProperty("worst_residual_sign_refined", scientific(worst_refined));
  RecordProperty("worst_residual_sign_plain", scientific(worst_plain));
  RecordProperty("worst_residual_newton", scientific(worst_newton));
  RecordProperty("worst_difference_over_first_order_bound", scientific(worst_ratio));
}

TEST(Dare, RandomSystemsResidualAndSecondMethod) {
  std::mt19937 rng(2025);
  double worst_doubling = 0, worst_newton = 0, worst_ratio = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 7, m = 1 + trial % 3, p = 1 + trial % n;
    RandomProblem P = randomProblem(n, m, p, rng);
    P.A *= 0.6;  // spectral radius ~0.6 sqrt(n): a mix of stable and unstable plants
    const RiccatiSolution a = discreteAlgebraicRiccatiEquation(P.A, P.B, P.Q, P.R, dare(DareMethod::Doubling));
    const RiccatiSolution b = discreteAlgebraicRiccatiEquation(P.A, P.B, P.Q, P.R, dare(DareMethod::Newton));
    EXPECT_LE(a.relative_residual, 1e-10) << "trial " << trial;
    EXPECT_LE(b.relative_residual, 1e-10) << "trial " << trial;
    worst_doubling = std::max(worst_doubling, a.relative_residual);
    worst_newton = std::max(worst_newton, b.relative_residual);
    const double bound = dareForwardError(P.A, P.B, P.Q, P.R, a.S) + dareForwardError(P.A, P.B, P.Q, P.R, b.S);
    const double difference = relative(a.S, b.S);
    EXPECT_LE(difference, 10 * bound) << "trial " << trial;
    worst_ratio = std::max(worst_ratio, difference / bound);
    for (const RiccatiSolution* s : {&a, &b}) {
      const Eigen::MatrixXd BtS = P.B.transpose() * s->S;
      const Eigen::MatrixXd K = (P.R + BtS * P.B).llt().solve(BtS * P.A);
      EXPECT_LT(sortedEigenvalues(P.A - P.B * K).cwiseAbs().maxCoeff(), 1.0) << "trial " << trial;
      EXPECT_EQ(s->S, s->S.transpose());
    }
  }
  RecordProperty("worst_residual_doubling", scientific(worst_doubling));
  RecordProperty("worst_residual_newton", scientific(worst_newton));
  RecordProperty("worst_difference_over_first_order_bound", scientific(worst_ratio));
}

TEST(Dare, SingularAAndStableUncontrollableMode) {
  // A singular (a pure delay and a zero pole): doubling never inverts A. The second state is
  // uncontrollable but stable (|0.5| < 1): stabilizable, and solved.
  Eigen::MatrixXd A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, 0, 0, 0, 0, 0.5;
  B << 0, 1, 0;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(3, 3), R = Eigen::MatrixXd::Identity(1, 1);
  const RiccatiSolution a = discreteAlgebraicRiccatiEquation(A, B, Q, R, dare(DareMethod::Doubling));
  const RiccatiSolution b = discreteAlgebraicRiccatiEquation(A, B, Q, R, dare(DareMethod::Newton));
  EXPECT_LE(a.relative_residual, 1e-14);
  EXPECT_LT(relative(a.S, b.S), 1e-13);
  // The uncontrollable mode's cost: s = q / (1 - 0.25).
  EXPECT_NEAR(a.S(2, 2), 1.0 / 0.75, 1e-13);
}

// ---------------------------------------------------------------------------------------------
// Lyapunov and Stein equations.

TEST(Lyapunov, ContinuousAndDiscreteResiduals) {
  std::mt19937 rng(3);
  for (int n : {1, 3, 6, 9}) {
    Eigen::MatrixXd A = gaussian(n, n, rng);
    A -= (sortedEigenvalues(A).real().maxCoeff() + 0.5) * Eigen::MatrixXd::Identity(n, n);  // stable
    const Eigen::MatrixXd W = gaussian(n, n, rng);
    const Eigen::MatrixXd C = W * W.transpose();
    const Eigen::MatrixXd X = solveContinuousLyapunov(A, C);
    const Eigen::MatrixXd res = A.transpose() * X + X * A + C;
    // Bartels-Stewart is backward stable: residual ~ n eps (|A| |X| + |C|).
    EXPECT_LT(res.norm(), 1e-13 * (2 * A.norm() * X.norm() + C.norm())) << n;
    const Eigen::MatrixXd Ad = A / (sortedEigenvalues(A).cwiseAbs().maxCoeff() * 1.25);  // Schur stable
    const Eigen::MatrixXd Y = solveDiscreteLyapunov(Ad, C);
    const Eigen::MatrixXd res_d = Ad.transpose() * Y * Ad - Y + C;
    EXPECT_LT(res_d.norm(), 1e-13 * (Ad.norm() * Ad.norm() * Y.norm() + Y.norm() + C.norm())) << n;
    // A C without symmetry: every block pair of the real Schur form is solved, not only the
    // upper triangle's mirror.
    const Eigen::MatrixXd X_w = solveContinuousLyapunov(A, W);
    EXPECT_LT((A.transpose() * X_w + X_w * A + W).norm(), 1e-13 * (2 * A.norm() * X_w.norm() + W.norm())) << n;
    const Eigen::MatrixXd Y_w = solveDiscreteLyapunov(Ad, W);
    EXPECT_LT((Ad.transpose() * Y_w * Ad - Y_w + W).norm(), 1e-13 * (Ad.norm() * Ad.norm() * Y_w.norm() + Y_w.norm() + W.norm()))
        << n;
  }
  Eigen::MatrixXd rotation(2, 2);
  rotation << 0, 1, -1, 0;  // +-i: lambda + conj(lambda) = 0
  EXPECT_THROW(solveContinuousLyapunov(rotation, Eigen::MatrixXd::Identity(2, 2)), std::invalid_argument);
  EXPECT_THROW(solveDiscreteLyapunov(rotation, Eigen::MatrixXd::Identity(2, 2)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Refusals.

TEST(Riccati, RefusesAnUnstabilizablePairNamingTheEigenvalue) {
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, -1;
  B << 0, 1;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Identity(1, 1);
  const std::string m = thrownMessage([&] { continuousAlgebraicRiccatiEquation(A, B, I, R); });
  EXPECT_NE(m.find("(A, B) is not stabilizable"), std::string::npos) << m;
  EXPECT_NE(m.find("eigenvalue 1+0i"), std::string::npos) << m;
  // The same pair with the unstable and stable roles swapped is stabilizable: solved.
  Eigen::MatrixXd A2(2, 2);
  A2 << -1, 0, 0, 1;
  EXPECT_LE(continuousAlgebraicRiccatiEquation(A2, B, I, R).relative_residual, 1e-14);
  // Discrete: |1.5| >= 1 uncontrollable.
  Eigen::MatrixXd Ad(2, 2);
  Ad << 1.5, 0, 0, 0.5;
  const std::string md = thrownMessage([&] { discreteAlgebraicRiccatiEquation(Ad, B, I, R); });
  EXPECT_NE(md.find("(A, B) is not stabilizable"), std::string::npos) << md;
  EXPECT_NE(md.find("eigenvalue 1.5+0i"), std::string::npos) << md;
}

TEST(Riccati, RefusesAnUndetectablePairNamingTheEigenvalue) {
  Eigen::MatrixXd A(2, 2), Q(2, 2);
  A << 1, 0, 0, -1;
  Q << 0, 0, 0, 1;  // the unstable mode costs nothing
  const Eigen::MatrixXd B = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Identity(2, 2);
  const std::string m = thrownMessage([&] { continuousAlgebraicRiccatiEquation(A, B, Q, R); });
  EXPECT_NE(m.find("(Q, A) is not detectable"), std::string::npos) << m;
  EXPECT_NE(m.find("eigenvalue 1+0i"), std::string::npos) << m;
  EXPECT_EQ(m.find("stabilizable"), std::string::npos) << m;
  // An undamped oscillator with no state cost: +-i on the imaginary axis, unobserved.
  Eigen::MatrixXd Osc(2, 2), b(2, 1);
  Osc << 0, 1, -1, 0;
  b << 0, 1;
  const std::string mo = thrownMessage([&] {
    continuousAlgebraicRiccatiEquation(Osc, b, Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Identity(1, 1));
  });
  EXPECT_NE(mo.find("(Q, A) is not detectable"), std::string::npos) << mo;
  EXPECT_NE(mo.find("eigenvalue 0+1i"), std::string::npos) << mo;
  Eigen::MatrixXd Ad(2, 2);
  Ad << 2, 0, 0, 0.5;
  const std::string md = thrownMessage([&] { discreteAlgebraicRiccatiEquation(Ad, B, Q, R); });
  EXPECT_NE(md.find("(Q, A) is not detectable"), std::string::npos) << md;
  EXPECT_NE(md.find("eigenvalue 2+0i"), std::string::npos) << md;
}

TEST(Riccati, RefusesBadWeightsAndSizes) {
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Identity(1, 1);
  Eigen::MatrixXd Qa(2, 2);
  Qa << 1, 0.5, 0, 1;
  EXPECT_NE(thrownMessage([&] { continuousAlgebraicRiccatiEquation(A, B, Qa, R); }).find("Q must be symmetric"),
            std::string::npos);
  Eigen::MatrixXd Qn(2, 2);
  Qn << 1, 0, 0, -1;
  EXPECT_NE(thrownMessage([&] { discreteAlgebraicRiccatiEquation(A, B, Qn, R); }).find("positive semi-definite"),
            std::string::npos);
  EXPECT_NE(thrownMessage([&] {
              continuousAlgebraicRiccatiEquation(A, B, I, Eigen::MatrixXd::Zero(1, 1));
            }).find("R must be positive definite"),
            std::string::npos);
  EXPECT_NE(thrownMessage([&] {
              continuousAlgebraicRiccatiEquation(A, B, Eigen::MatrixXd::Identity(3, 3), R);
            }).find("Q must be 2 x 2"),
            std::string::npos);
  EXPECT_NE(thrownMessage([&] {
              continuousAlgebraicRiccatiEquation(A, Eigen::MatrixXd::Ones(3, 1), I, R);
            }).find("B must have A's 2 rows"),
            std::string::npos);
  // Newton from a gain that does not stabilize.
  CareOptions o = care(CareMethod::Newton);
  o.initial_gain = Eigen::MatrixXd::Zero(1, 2);
  EXPECT_NE(thrownMessage([&] { continuousAlgebraicRiccatiEquation(A, B, I, R, o); }).find("does not stabilize"),
            std::string::npos);
}

}  // namespace
}  // namespace armopt::control
