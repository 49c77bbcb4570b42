// Algebraic Riccati equations: the stabilizing solution S of
//
//   CARE   A'S + S A - S B R^-1 B' S + Q = 0                      (continuous time)
//   DARE   A'S A - S - A'S B (R + B'S B)^-1 B'S A + Q = 0          (discrete time)
//
// for Q = Q' >= 0, R = R' > 0, (A, B) stabilizable and (Q, A) detectable. Under those conditions
// the stabilizing solution exists, is unique, symmetric and positive semi-definite, and the
// closed loop A - B K (K = R^-1 B'S, or (R + B'S B)^-1 B'S A) is stable. Both conditions are
// checked first by the Popov-Belevitch-Hautus (PBH) test (M. L. J. Hautus, "Controllability and
// observability conditions of linear autonomous systems", Indag. Math. 31, 1969): every
// eigenvalue lambda of A that is not stable must leave [A - lambda I, B] and [A - lambda I; Q]
// of full rank (ker Q = ker Q^(1/2) for Q >= 0, so Q stands in for a factor C with Q = C'C).
// A failure throws std::invalid_argument saying which condition fails and at which eigenvalue.
//
// Two methods per equation, so that each can check the other:
//
// CARE, SignFunction (default): the matrix sign function of the Hamiltonian
//   H = [A, -G; -Q, -A'],  G = B R^-1 B',
// by the Newton iteration Z <- (c Z + (c Z)^-1) / 2 with Byers' determinant scaling
// c = |det Z|^(-1/2n): R. Byers, "Solving the algebraic Riccati equation with the matrix sign
// function", Linear Algebra Appl. 85 (1987) 267-279; the scaling and the stopping rule as analysed
// by C. Kenney and A. J. Laub, "The matrix sign function", IEEE Trans. Autom. Control 40 (1995)
// 1330-1348. W = sign(H) has the stable invariant subspace of H as the null space of W + I, so
// [W12; W22 + I] S = -[W11 + I; W21], an overdetermined consistent system solved by QR
// (J. D. Gardiner and A. J. Laub, Int. J. Control 44 (1986) 823-832). This is the method of
// Drake's ContinuousAlgebraicRiccatiEquation. It needs no eigenvector reordering, and the stable
// subspace is never computed from eigenvectors.
//
// CARE, Newton: Kleinman's iteration, D. L. Kleinman, "On an iterative technique for Riccati
// equation computations", IEEE Trans. Autom. Control 13 (1968) 114-115: from a stabilizing K0,
// solve the Lyapunov equation (A - B K)'S + S (A - B K) + Q + K'R K = 0 and set K = R^-1 B'S,
// until S stops changing (quadratic convergence, every iterate stabilizing). K0 = 0 when A is
// already stable, otherwise from Bass' method (R. W. Armstrong, "An extension of Bass' algorithm
// for stabilizing linear continuous constant systems", IEEE Trans. Autom. Control 20 (1975)
// 153-154), which needs (A, B) controllable, or a K0 given in the options. The Lyapunov equations
// are solved by the Bartels-Stewart method on the complex Schur form (R. H. Bartels and
// G. W. Stewart, Comm. ACM 15 (1972) 820-826).
//
// DARE, Doubling (default): the structure-preserving doubling algorithm (SDA),
//   A_(k+1) = A_k (I + G_k H_k)^-1 A_k,   G_(k+1) = G_k + A_k (I + G_k H_k)^-1 G_k A_k',
//   H_(k+1) = H_k + A_k' H_k (I + G_k H_k)^-1 A_k,   A_0 = A, G_0 = B R^-1 B', H_0 = Q,
// with H_k -> S at the rate rho(A - B K)^(2^k): E. K.-W. Chu, H.-Y. Fan and W.-W. Lin, "A
// structure-preserving doubling algorithm for continuous-time algebraic Riccati equations",
// Linear Algebra Appl. 396 (2005) 55-80 (the discrete iteration it reduces the CARE to);
// convergence: W.-W. Lin and S.-F. Xu, SIAM J. Matrix Anal. Appl. 28 (2006) 26-39. Unlike Laub's
// Schur method on the symplectic matrix it never inverts A, so a singular A (a pure delay, a
// zero-order hold of a stiff mode) is no special case; I + G_k H_k is invertible because
// G_k, H_k >= 0.
//
// DARE, Newton: Hewer's iteration, G. A. Hewer, "An iterative technique for the computation of the
// steady state gains for the discrete optimal regulator", IEEE Trans. Autom. Control 16 (1971)
// 382-384: solve the Stein equation (A - B K)'S (A - B K) - S + Q + K'R K = 0, set
// K = (R + B'S B)^-1 B'S A, until S stops changing. K0 = 0 when A is Schur stable, otherwise the
// first stabilizing gain of the Riccati difference equation run from S = 0 (finite-horizon LQR,
// whose gains converge to the stabilizing one), or a K0 given in the options.
//
// Both Newton iterations take their steps in increment form, S <- S + D with D solving the
// Lyapunov (Stein) equation whose right-hand side is the Riccati residual of S, evaluated in
// extended precision (classical iterative refinement): D is small and so is its rounding, which
// lets ill-conditioned problems reach a residual near the rounding level. The same steps, kept
// only while they lower the residual, refine the sign function's solution (CareOptions::
// refinement_steps).
//
// Every solver returns S exactly symmetric and its relative residual (careResidual / dareResidual),
// throws std::invalid_argument for inputs it refuses (sizes, symmetry, definiteness,
// stabilizability, detectability) and std::runtime_error when an iteration fails to converge
// (which, after the checks, means a problem so close to the stabilizability or detectability
// boundary that its solution is not meaningful in double precision).
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>

namespace armopt::control {

enum class CareMethod { SignFunction, Newton };
enum class DareMethod { Doubling, Newton };

struct RiccatiOptions {
  // PBH rank tolerance, relative to the 2-norm of the tested matrix: a mode is uncontrollable
  // (undetectable) when the smallest singular value of [A - lambda I, B] ([A - lambda I; Q]) is at
  // most this times that norm. 1e-8 ~ sqrt(eps): the eigenvalues of a defective A are only
  // accurate to about sqrt(eps), so a tighter threshold would pass an uncontrollable Jordan mode;
  // a mode that is controllable only at 1e-8 would need gains ~1e8 times the plant's scale.
  // The same tolerance decides which eigenvalues count as not stable (Re lambda >= -tol ||A||,
  // or |lambda| >= 1 - tol): a mode that close to the boundary is treated as on it.
  double rank_tolerance = 1e-8;
  // Q and R must be symmetric to this relative tolerance (then they are symmetrized): 1e-10, as
  // in Drake, accepts matrices assembled with rounding and refuses a transposed or wrong input.
  double symmetry_tolerance = 1e-10;
  // Iterations stop when the relative change of the iterate (Frobenius norm) falls below this,
  // or once a small change (< 1e-8) no longer improves the iterate (the rounding floor). All four
  // iterations converge quadratically, so a change of 1e-13 leaves the next one at rounding; a
  // tighter value would only chase rounding noise.
  double convergence_tolerance = 1e-13;
  // Iteration cap: quadratic convergence from any start takes < 60 iterations on problems that
  // are solvable in double precision; 200 leaves room for Newton's slow start from a poor K0.
  int max_iterations = 200;
  // Newton only: the stabilizing initial gain (nu x nx); none = computed (see above).
  std::optional<Eigen::MatrixXd> initial_gain;
  // DARE Newton only: Riccati difference steps allowed while looking for a stabilizing K0. Each
  // costs one small solve; 10000 covers closed loops with time constants of thousands of steps.
  int max_initial_steps = 10000;
};

struct CareOptions : RiccatiOptions {
  // The sign function is the default (Drake's choice; one O(n^3) inverse per iteration, no
  // start); Newton needs a stabilizing start and serves as the cross-check.
  CareMethod method = CareMethod::SignFunction;
  // Sign function only: Newton correction steps applied to its result, each kept only if it lowers
  // the residual (C. Kenney, A. J. Laub and M. Wette, "Error bounds for Newton refinement of
  // solutions to algebraic Riccati equations", Math. Control Signals Systems 3 (1990) 211-224).
  // The sign function's error grows with the conditioning of the Hamiltonian's stable subspace
  // (measured: relative residual up to 3e-10 on random 8-state single-input plants); one step
  // from there reaches the rounding level, the second is insurance. 0 = the plain sign function.
  int refinement_steps = 2;
};

struct DareOptions : RiccatiOptions {
  // Doubling is the default: no start, no inverse of A, quadratic convergence; Newton is the
  // cross-check.
  DareMethod method = DareMethod::Doubling;
};

struct RiccatiSolution {
  Eigen::MatrixXd S;             // the stabilizing solution, symmetric, nx x nx
  double relative_residual = 0;  // careResidual / dareResidual of S
  int iterations = 0;            // sign-function (plus refinement), doubling or Newton iterations
};

RiccatiSolution continuousAlgebraicRiccatiEquation(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                   const CareOptions& options = {});

RiccatiSolution discreteAlgebraicRiccatiEquation(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                 const DareOptions& options = {});

// ||A'S + SA - SGS + Q||_F / (||A'S||_F + ||SA||_F + ||SGS||_F + ||Q||_F), G = B R^-1 B': the
// residual relative to the size of the terms that cancel in it, so that its value does not depend
// on the scale of S. Evaluated in extended precision (long double), so that the measure is not
// limited by its own rounding.
double careResidual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& S);
// ||A'SA - S - A'SB (R + B'SB)^-1 B'SA + Q||_F / (||A'SA||_F + ||S||_F + ||A'SB (R + B'SB)^-1 B'SA||_F
// + ||Q||_F), for the same reasons, also in extended precision.
double dareResidual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& S);

enum class TimeDomain { Continuous, Discrete };

// The PBH checks on their own. Throw std::invalid_argument naming the failed condition and the
// offending eigenvalue; `who` prefixes the message (the caller's name).
void requireStabilizable(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                         TimeDomain domain, double rank_tolerance = 1e-8,
                         const std::string& who = "requireStabilizable");
void requireDetectable(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                       TimeDomain domain, double rank_tolerance = 1e-8, const std::string& who = "requireDetectable");

// Lyapunov and Stein equations by Bartels-Stewart on the real Schur form of A (1x1 and 2x2
// diagonal blocks; Golub & Van Loan, "Matrix Computations", 4th ed., sec. 7.6.3):
//   A'X + X A + C = 0   (needs lambda_i + conj(lambda_j) != 0; A stable suffices),
//   A'X A - X + C = 0   (needs lambda_i conj(lambda_j) != 1; A Schur stable suffices).
// X is symmetric when C is. Throw std::invalid_argument when the equation is singular.
Eigen::MatrixXd solveContinuousLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C);
Eigen::MatrixXd solveDiscreteLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                      const Eigen::Ref<const Eigen::MatrixXd>& C);

// Eigenvalues of a real square matrix sorted by (real part, imaginary part): a stable, documented
// order for closed-loop poles.
Eigen::VectorXcd sortedEigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace armopt::control
