// The continuous algebraic Riccati equation (sign function, Kleinman-Newton), and what both
// Riccati solvers share: the input checks, the PBH tests, the Lyapunov and Stein solvers.
#include "armopt/control/riccati.hpp"

#include "riccati_internal.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace armopt::control {
namespace {

using Complex = std::complex<double>;
constexpr double kTiny = std::numeric_limits<double>::min();

std::string formatComplex(Complex z) {
  std::ostringstream s;
  s.precision(6);
  s << z.real() << (z.imag() < 0 ? "-" : "+") << std::abs(z.imag()) << "i";
  return s.str();
}

// Whether lambda is safely inside the stable region: Re lambda < -margin, or |lambda| < 1 - margin.
bool isStable(Complex lambda, TimeDomain domain, double margin) {
  return domain == TimeDomain::Continuous ? lambda.real() < -margin : std::abs(lambda) < 1.0 - margin;
}

// The smallest and largest singular values of M.
std::pair<double, double> singularRange(const Eigen::MatrixXd& M) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
  const Eigen::VectorXd& s = svd.singularValues();
  return {s[s.size() - 1], s[0]};
}

// The PBH matrix [A - lambda I, B] (or its transpose-stacked form, `stacked`: [A - lambda I; C]).
// A complex M = X + iY is tested through its real form [X, -Y; Y, X], whose singular values are
// those of M, each twice: one real SVD serves both cases, and no complex SVD is compiled.
std::pair<double, double> pbhSingularRange(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                           const Eigen::Ref<const Eigen::MatrixXd>& other, Complex lambda,
                                           bool stacked) {
  const Eigen::Index n = A.rows(), k = stacked ? other.rows() : other.cols();
  const Eigen::Index rows = stacked ? n + k : n, cols = stacked ? n : n + k;
  Eigen::MatrixXd X(rows, cols);
  const Eigen::MatrixXd shifted = A - lambda.real() * Eigen::MatrixXd::Identity(n, n);
  X << shifted, other;  // the comma initializer places `other` below or beside, as X's shape says
  if (lambda.imag() == 0.0) return singularRange(X);
  // Y = Im M: -Im(lambda) on the diagonal of the A - lambda I block, zero elsewhere.
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(rows, cols);
  Y.topLeftCorner(n, n).diagonal().setConstant(-lambda.imag());
  Eigen::MatrixXd M(2 * rows, 2 * cols);
  M << X, -Y, Y, X;
  return singularRange(M);
}

const char* unstableWord(TimeDomain domain) {
  return domain == TimeDomain::Continuous ? "not stable (Re >= 0)" : "not stable (|lambda| >= 1)";
}

// Stops a quadratically convergent iteration: at the tolerance, or once the change is small and no
// longer shrinks (the rounding floor, where further iterations only stir noise).
bool converged(double change, double previous_change, double tolerance) {
  return change <= tolerance || (change < 1e-8 && change >= 0.5 * previous_change);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Shared pieces.

Eigen::VectorXcd sortedEigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  if (M.rows() != M.cols()) throw std::invalid_argument("sortedEigenvalues: the matrix must be square");
  if (M.size() == 0) return Eigen::VectorXcd();
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(M, false);
  if (solver.info() != Eigen::Success) throw std::runtime_error("sortedEigenvalues: the eigenvalue iteration failed");
  Eigen::VectorXcd e = solver.eigenvalues();
  std::sort(e.data(), e.data() + e.size(), [](const Complex& a, const Complex& b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return e;
}

void requireStabilizable(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                         TimeDomain domain, double rank_tolerance, const std::string& who) {
  const double margin = rank_tolerance * A.norm();
  const Eigen::VectorXcd lambda = sortedEigenvalues(A);
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    // A conjugate's test is the conjugate of its partner's (same singular values): skip it.
    if (isStable(lambda[i], domain, margin) || lambda[i].imag() < 0.0) continue;
    const auto [smin, smax] = pbhSingularRange(A, B, lambda[i], false);
    if (smin <= rank_tolerance * smax) {
      throw std::invalid_argument(
          who + ": (A, B) is not stabilizable: the eigenvalue " + formatComplex(lambda[i]) + " of A is " +
          unstableWord(domain) + " and uncontrollable (PBH test: the smallest singular value of [A - lambda I, B] is " +
          internal::shortNumber(smin) + ", at most " + internal::shortNumber(rank_tolerance) + " of its norm " + internal::shortNumber(smax) +
          "); no feedback can move it: actuate that mode (change B) or leave it out of the model");
    }
  }
}

void requireDetectable(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                       TimeDomain domain, double rank_tolerance, const std::string& who) {
  const double margin = rank_tolerance * A.norm();
  const Eigen::VectorXcd lambda = sortedEigenvalues(A);
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    if (isStable(lambda[i], domain, margin) || lambda[i].imag() < 0.0) continue;
    const auto [smin, smax] = pbhSingularRange(A, Q, lambda[i], true);
    if (smin <= rank_tolerance * smax) {
      throw std::invalid_argument(
          who + ": (Q, A) is not detectable: the eigenvalue " + formatComplex(lambda[i]) + " of A is " +
          unstableWord(domain) +
          " and unobserved by the cost (PBH test: the smallest singular value of [A - lambda I; Q] is " +
          internal::shortNumber(smin) + ", at most " + internal::shortNumber(rank_tolerance) + " of its norm " + internal::shortNumber(smax) +
          "); the cheapest control would leave that mode alone: give it weight in Q");
    }
  }
}

namespace {

// Bartels-Stewart on the real Schur form A = U T U' (Golub & Van Loan, "Matrix Computations",
// 4th ed., sec. 7.6.3; the real quasi-triangular variant of LAPACK's dtrsyl): T is upper
// quasi-triangular with 1x1 and 2x2 diagonal blocks (a 2x2 block holds a complex pair), and both
// equations reduce to a sequence of small Sylvester systems of at most 4 unknowns, one per pair of
// diagonal blocks, solved exactly by Gaussian elimination. Real arithmetic throughout: the real
// Schur form is the one EigenSolver already computes, so no complex matrix code is needed.
struct SchurBlocks {
  std::vector<Eigen::Index> start;  // first row of each diagonal block
  std::vector<Eigen::Index> size;   // 1 or 2
  std::vector<Complex> lambda;      // the eigenvalues, both of a 2x2 block's pair
};

SchurBlocks diagonalBlocks(const Eigen::MatrixXd& T) {
  SchurBlocks b;
  const Eigen::Index n = T.rows();
  for (Eigen::Index i = 0; i < n;) {
    const Eigen::Index s = (i + 1 < n && T(i + 1, i) != 0.0) ? 2 : 1;
    b.start.push_back(i);
    b.size.push_back(s);
    if (s == 1) {
      b.lambda.emplace_back(T(i, i), 0.0);
    } else {
      const double p = 0.5 * (T(i, i) + T(i + 1, i + 1));
      const double d = 0.5 * (T(i, i) - T(i + 1, i + 1));
      const double disc = d * d + T(i, i + 1) * T(i + 1, i);  // < 0 for a standardized complex block
      const double root = std::sqrt(std::abs(disc));
      if (disc < 0.0) {
        b.lambda.emplace_back(p, root);
        b.lambda.emplace_back(p, -root);
      } else {  // a real pair left in one block
        b.lambda.emplace_back(p + root, 0.0);
        b.lambda.emplace_back(p - root, 0.0);
      }
    }
    i += s;
  }
  return b;
}

// Solves the k x k system M v = r (k <= 4) in place by Gaussian elimination with partial pivoting;
// false when a pivot is exactly zero (the caller has excluded singular systems beforehand).
bool solveSmall(double M[4][4], double r[4], int k) {
  for (int c = 0; c < k; ++c) {
    int p = c;
    for (int i = c + 1; i < k; ++i)
      if (std::abs(M[i][c]) > std::abs(M[p][c])) p = i;
    if (M[p][c] == 0.0) return false;
    if (p != c) {
      for (int j = 0; j < k; ++j) std::swap(M[p][j], M[c][j]);
      std::swap(r[p], r[c]);
    }
    for (int i = c + 1; i < k; ++i) {
      const double f = M[i][c] / M[c][c];
      for (int j = c; j < k; ++j) M[i][j] -= f * M[c][j];
      r[i] -= f * r[c];
    }
  }
  for (int c = k - 1; c >= 0; --c) {
    for (int j = c + 1; j < k; ++j) r[c] -= M[c][j] * r[j];
    r[c] /= M[c][c];
  }
  return true;
}

enum class LyapunovKind { Continuous, Discrete };

// Solves, for the si x sj block Y of rows I and columns J, T_II' Y + Y T_JJ = rhs (continuous) or
// T_II' Y T_JJ - Y = rhs (discrete), with vec(P Y Q) = (Q' kron P) vec(Y), column-major vec.
bool solveBlock(const Eigen::MatrixXd& T, Eigen::Index i0, Eigen::Index si, Eigen::Index j0, Eigen::Index sj,
                LyapunovKind kind, Eigen::Ref<Eigen::MatrixXd> Y) {
  const int k = static_cast<int>(si * sj);
  double M[4][4] = {}, r[4] = {};
  for (Eigen::Index b = 0; b < sj; ++b)      // column of Y
    for (Eigen::Index a = 0; a < si; ++a) {  // row of Y
      const int row = static_cast<int>(a + si * b);
      r[row] = Y(a, b);
      for (Eigen::Index d = 0; d < sj; ++d)
        for (Eigen::Index c = 0; c < si; ++c) {
          const int col = static_cast<int>(c + si * d);
          // (T_II')_(a,c) = T(i0+c, i0+a); (T_JJ)_(d,b) = T(j0+d, j0+b)
          const double tii = T(i0 + c, i0 + a), tjj = T(j0 + d, j0 + b);
          double v;
          if (kind == LyapunovKind::Continuous)
            v = (b == d ? tii : 0.0) + (a == c ? tjj : 0.0);
          else
            v = tii * tjj - (a == c && b == d ? 1.0 : 0.0);
          M[row][col] = v;
        }
    }
  if (!solveSmall(M, r, k)) return false;
  for (Eigen::Index b = 0; b < sj; ++b)
    for (Eigen::Index a = 0; a < si; ++a) Y(a, b) = r[a + si * b];
  return true;
}

[[noreturn]] void throwSingular(LyapunovKind kind) {
  if (kind == LyapunovKind::Continuous)
    throw std::invalid_argument(
        "solveContinuousLyapunov: A has eigenvalues lambda_i, lambda_j with lambda_i + conj(lambda_j) = 0 "
        "(for example on the imaginary axis): the equation A'X + XA + C = 0 has no unique solution");
  throw std::invalid_argument(
      "solveDiscreteLyapunov: A has eigenvalues lambda_i, lambda_j with lambda_i conj(lambda_j) = 1 "
      "(for example on the unit circle): the equation A'XA - X + C = 0 has no unique solution");
}

Eigen::MatrixXd solveLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                              LyapunovKind kind) {
  const char* who = kind == LyapunovKind::Continuous ? "solveContinuousLyapunov" : "solveDiscreteLyapunov";
  const Eigen::Index n = A.rows();
  if (A.cols() != n || C.rows() != n || C.cols() != n)
    throw std::invalid_argument(std::string(who) + ": A and C must be square and of the same size");
  if (n == 0) return Eigen::MatrixXd(0, 0);
  const Eigen::RealSchur<Eigen::MatrixXd> schur(A);
  if (schur.info() != Eigen::Success) throw std::runtime_error(std::string(who) + ": the Schur iteration failed");
  const Eigen::MatrixXd& T = schur.matrixT();
  const Eigen::MatrixXd& U = schur.matrixU();
  const SchurBlocks blocks = diagonalBlocks(T);
  // The operator Y -> T'Y + YT (T'YT - Y) has the eigenvalues lambda_i + lambda_j (lambda_i
  // lambda_j - 1) over all pairs; the spectrum is closed under conjugation, so these are the
  // lambda_i + conj(lambda_j) of the complex form. A relative 1e-14 separates the singular case
  // from an ill-conditioned one.
  const double scale = kind == LyapunovKind::Continuous ? std::max(T.norm(), kTiny) : std::max(1.0, T.norm() * T.norm());
  for (const Complex& li : blocks.lambda)
    for (const Complex& lj : blocks.lambda)
      if (std::abs(kind == LyapunovKind::Continuous ? li + lj : li * lj - 1.0) <= 1e-14 * scale) throwSingular(kind);

  Eigen::MatrixXd Y = -(U.transpose() * C * U);  // F, overwritten block column by block column by Y
  Eigen::MatrixXd Z(n, 2);
  for (std::size_t J = 0; J < blocks.start.size(); ++J) {
    const Eigen::Index j0 = blocks.start[J], sj = blocks.size[J];
    // What the earlier block columns contribute: Y_(:,<J) T_(<J,J).
    if (kind == LyapunovKind::Continuous) {
      if (j0 > 0) Y.middleCols(j0, sj).noalias() -= Y.leftCols(j0) * T.block(0, j0, j0, sj);
    } else if (j0 > 0) {
      Z.leftCols(sj).noalias() = Y.leftCols(j0) * T.block(0, j0, j0, sj);
      Y.middleCols(j0, sj).noalias() -= T.transpose() * Z.leftCols(sj);
    }
    for (std::size_t I = 0; I < blocks.start.size(); ++I) {
      const Eigen::Index i0 = blocks.start[I], si = blocks.size[I];
      // What the earlier block rows of this column contribute: T_(<I,I)' Y_(<I,J) (times T_JJ).
      if (i0 > 0) {
        if (kind == LyapunovKind::Continuous) {
          Y.block(i0, j0, si, sj).noalias() -= T.block(0, i0, i0, si).transpose() * Y.block(0, j0, i0, sj);
        } else {
          const Eigen::MatrixXd W = T.block(0, i0, i0, si).transpose() * Y.block(0, j0, i0, sj);
          Y.block(i0, j0, si, sj).noalias() -= W * T.block(j0, j0, sj, sj);
        }
      }
      if (!solveBlock(T, i0, si, j0, sj, kind, Y.block(i0, j0, si, sj))) throwSingular(kind);
    }
  }
  return U * Y * U.transpose();
}

}  // namespace

Eigen::MatrixXd solveContinuousLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C) {
  return solveLyapunov(A, C, LyapunovKind::Continuous);
}

Eigen::MatrixXd solveDiscreteLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                      const Eigen::Ref<const Eigen::MatrixXd>& C) {
  return solveLyapunov(A, C, LyapunovKind::Discrete);
}

namespace internal {

double relativeChange(const Eigen::MatrixXd& next, const Eigen::MatrixXd& previous) {
  return (next - previous).norm() / std::max(next.norm(), kTiny);
}

Eigen::VectorXd symmetricEigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M, Eigen::EigenvaluesOnly).eigenvalues();
}

double stabilityMeasure(const Eigen::MatrixXd& M, TimeDomain domain) {
  const Eigen::VectorXcd e = sortedEigenvalues(M);
  double m = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < e.size(); ++i)
    m = std::max(m, domain == TimeDomain::Continuous ? e[i].real() : std::abs(e[i]));
  return m;
}

Eigen::MatrixXd checkedInitialGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& K0,
                                   TimeDomain domain, const std::string& who) {
  if (K0.rows() != B.cols() || K0.cols() != A.rows())
    throw std::invalid_argument(who + ": initial_gain must be " + std::to_string(B.cols()) + " x " +
                                std::to_string(A.rows()) + " (inputs x states), not " + std::to_string(K0.rows()) +
                                " x " + std::to_string(K0.cols()));
  if (!K0.allFinite()) throw std::invalid_argument(who + ": initial_gain has a non-finite entry");
  const double m = stabilityMeasure(A - B * K0, domain);
  if (domain == TimeDomain::Continuous ? !(m < 0.0) : !(m < 1.0))
    throw std::invalid_argument(who + ": initial_gain does not stabilize A - B K (" +
                                (domain == TimeDomain::Continuous ? "largest real part " : "spectral radius ") +
                                internal::shortNumber(m) + "); Newton's method needs a stabilizing start");
  return K0;
}

CheckedWeights checkRiccatiInputs(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                  const Eigen::Ref<const Eigen::MatrixXd>& B,
                                  const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R, TimeDomain domain,
                                  const RiccatiOptions& options, const std::string& who) {
  const auto dims = [](const Eigen::Ref<const Eigen::MatrixXd>& M) {
    return std::to_string(M.rows()) + " x " + std::to_string(M.cols());
  };
  const Eigen::Index n = A.rows(), m = B.cols();
  if (n == 0 || A.cols() != n) throw std::invalid_argument(who + ": A must be square and non-empty, not " + dims(A));
  if (B.rows() != n || m == 0)
    throw std::invalid_argument(who + ": B must have A's " + std::to_string(n) + " rows and at least one column, not " +
                                dims(B));
  if (Q.rows() != n || Q.cols() != n)
    throw std::invalid_argument(who + ": Q must be " + std::to_string(n) + " x " + std::to_string(n) +
                                " (states), not " + dims(Q));
  if (R.rows() != m || R.cols() != m)
    throw std::invalid_argument(who + ": R must be " + std::to_string(m) + " x " + std::to_string(m) +
                                " (inputs), not " + dims(R));
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite())
    throw std::invalid_argument(who + ": A, B, Q and R must be finite");
  if (options.rank_tolerance <= 0.0 || options.rank_tolerance >= 1.0)
    throw std::invalid_argument(who + ": rank_tolerance must lie in (0, 1)");
  if (options.max_iterations < 1) throw std::invalid_argument(who + ": max_iterations must be at least 1");
  const auto asymmetry = [](const Eigen::Ref<const Eigen::MatrixXd>& M) {
    return (M - M.transpose()).cwiseAbs().maxCoeff() / std::max(M.cwiseAbs().maxCoeff(), kTiny);
  };
  if (asymmetry(Q) > options.symmetry_tolerance)
    throw std::invalid_argument(who + ": Q must be symmetric (relative asymmetry " + internal::shortNumber(asymmetry(Q)) + ")");
  if (asymmetry(R) > options.symmetry_tolerance)
    throw std::invalid_argument(who + ": R must be symmetric (relative asymmetry " + internal::shortNumber(asymmetry(R)) + ")");
  CheckedWeights w{0.5 * (Q + Q.transpose()), 0.5 * (R + R.transpose())};
  const Eigen::VectorXd q_eigenvalues = symmetricEigenvalues(w.Q), r_eigenvalues = symmetricEigenvalues(w.R);
  // Rounding in assembling Q = C'C leaves eigenvalues down to about -n eps ||Q||; a margin of
  // 1000 times that accepts any assembled Q and still refuses a genuinely indefinite one.
  const double q_floor = -static_cast<double>(n) * 1e3 * std::numeric_limits<double>::epsilon() *
                         std::max(q_eigenvalues.cwiseAbs().maxCoeff(), kTiny);
  if (q_eigenvalues[0] < q_floor)
    throw std::invalid_argument(who + ": Q must be positive semi-definite (smallest eigenvalue " +
                                internal::shortNumber(q_eigenvalues[0]) + "): a negative state cost is not a regulator's");
  if (!(r_eigenvalues[0] >
        static_cast<double>(m) * std::numeric_limits<double>::epsilon() * r_eigenvalues.cwiseAbs().maxCoeff()))
    throw std::invalid_argument(who + ": R must be positive definite (smallest eigenvalue " +
                                internal::shortNumber(r_eigenvalues[0]) + "): every input needs a positive cost");
  requireStabilizable(A, B, domain, options.rank_tolerance, who);
  requireDetectable(A, w.Q, domain, options.rank_tolerance, who);
  return w;
}

}  // namespace internal

// ---------------------------------------------------------------------------------------------
// CARE.

double careResidual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return internal::careResidualExtended(A, B, Q, R, S).relative;
}

namespace {

RiccatiSolution careSignFunction(const Eigen::MatrixXd& A, const Eigen::MatrixXd& G, const Eigen::MatrixXd& Q,
                                 const RiccatiOptions& options) {
  const Eigen::Index n = A.rows();
  Eigen::MatrixXd Z(2 * n, 2 * n);
  Z << A, -G, -Q, -A.transpose();
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(2 * n);
  Eigen::MatrixXd Z_next(2 * n, 2 * n);
  double previous_change = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool done = false;
  while (!done) {
    if (++iterations > options.max_iterations)
      throw std::runtime_error("continuousAlgebraicRiccatiEquation: the sign-function iteration did not converge in " +
                               std::to_string(options.max_iterations) +
                               " iterations: the Hamiltonian has eigenvalues on or near the imaginary axis "
                               "(the problem is at the edge of stabilizability or detectability)");
    lu.compute(Z);
    // Byers' determinant scaling c = |det Z|^(-1/2n) balances the eigenvalues' distance from +-1,
    // which takes the slow first iterations from O(log ||H||) to a few; log |det| avoids overflow.
    double log_det = 0.0;
    const auto& LU = lu.matrixLU();
    for (Eigen::Index i = 0; i < 2 * n; ++i) {
      const double d = std::abs(LU(i, i));
      if (!(d > 0.0))
        throw std::runtime_error(
            "continuousAlgebraicRiccatiEquation: the Hamiltonian matrix is singular: it has an "
            "eigenvalue on the imaginary axis (the problem is at the edge of stabilizability "
            "or detectability)");
      log_det += std::log(d);
    }
    // Near convergence c -> 1; scaling is switched off there (Kenney-Laub) so that it cannot disturb
    // the quadratic convergence.
    const double c = previous_change < 1e-2 ? 1.0 : std::exp(-log_det / static_cast<double>(2 * n));
    Z_next = 0.5 * (c * Z + lu.inverse() / c);
    const double change = (Z_next - Z).lpNorm<1>() / std::max(Z_next.lpNorm<1>(), kTiny);
    Z.swap(Z_next);
    done = converged(change, previous_change, options.convergence_tolerance);
    previous_change = change;
  }
  // W = sign(H): (W + I) [I; S] = 0, i.e. [W12; W22 + I] S = -[W11 + I; W21].
  Eigen::MatrixXd M(2 * n, n), N(2 * n, n);
  M << Z.topRightCorner(n, n), Z.bottomRightCorner(n, n) + Eigen::MatrixXd::Identity(n, n);
  N << Z.topLeftCorner(n, n) + Eigen::MatrixXd::Identity(n, n), Z.bottomLeftCorner(n, n);
  const Eigen::MatrixXd X = M.colPivHouseholderQr().solve(-N);
  RiccatiSolution solution;
  solution.S = 0.5 * (X + X.transpose());
  solution.iterations = iterations;
  return solution;
}

// Bass' stabilizing gain (Armstrong 1975): with beta > 0 and -(A + beta I) stable, the solution
// Z > 0 of (A + beta I) Z + Z (A + beta I)' = 2 G gives (A - G Z^-1) Z + Z (A - G Z^-1)' = -2 beta Z,
// so K = R^-1 B' Z^-1 puts every closed-loop eigenvalue left of -beta. Z > 0 needs (A, B)
// controllable.
Eigen::MatrixXd bassGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& G, const Eigen::MatrixXd& RinvBt) {
  const Eigen::Index n = A.rows();
  const double leftmost = sortedEigenvalues(A)[0].real();
  // Beyond the leftmost eigenvalue by a tenth of A's typical entry: robustly inside the condition,
  // and no larger than it must be, since the gain (and Newton's first iterates) grow with beta.
  const double floor = std::max(-leftmost, 0.0);
  double beta = floor + 0.1 * A.norm() / std::sqrt(static_cast<double>(n));
  if (!(beta > floor)) beta = floor + 1.0;
  const Eigen::MatrixXd M = A + beta * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd Z = solveContinuousLyapunov(M.transpose(), -2.0 * G);
  Z = internal::symmetricPart(Z);
  const Eigen::LLT<Eigen::MatrixXd> llt(Z);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument(
        "continuousAlgebraicRiccatiEquation (Newton): no stabilizing initial gain: Bass' method needs (A, B) "
        "controllable, and it is only stabilizable; pass CareOptions::initial_gain, or use the sign function");
  return llt.solve(RinvBt.transpose()).transpose();  // R^-1 B' Z^-1 (Z symmetric)
}

// A'S + SA - SGS + Q in extended precision, rounded once (classical iterative refinement: the
// correction can only be as good as the residual it is solved from).
Eigen::MatrixXd residualMatrix(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& R,
                               const Eigen::MatrixXd& Q, const Eigen::MatrixXd& S) {
  return internal::careResidualExtended(A, B, Q, R, S).matrix;
}

// Kleinman's Newton steps from S in increment form: with A_c = A - G S, the next iterate is
// S + D where A_c'D + D A_c = -Res(S), which is the textbook step (A_c'S' + S'A_c + Q + SGS = 0)
// rearranged. Solving for the small D from the small residual keeps the Lyapunov solver's
// rounding relative to the residual instead of to S, which is what lets ill-conditioned problems
// (||S|| ~ 1e7 when a mode is barely controllable) reach a residual near the rounding level.
// Stops at convergence, after max_steps, or (when `guarded`) before a step that would raise
// the residual.
struct Corrections {
  int steps = 0;
  bool converged = false;
};
Corrections newtonCorrections(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& R,
                              const Eigen::MatrixXd& Q, Eigen::MatrixXd& S, int max_steps, double tolerance,
                              bool guarded) {
  Eigen::MatrixXd residual = residualMatrix(A, B, R, Q, S);
  // At the rounding floor the iterates wander by the Lyapunov solver's error: keep the best.
  Eigen::MatrixXd best = S;
  double best_residual = residual.norm();
  Corrections result;
  while (result.steps < max_steps) {
    Eigen::MatrixXd D = solveContinuousLyapunov(A - B * R.llt().solve(B.transpose() * S), residual);
    D = internal::symmetricPart(D);
    const Eigen::MatrixXd S_next = S + D;
    const Eigen::MatrixXd residual_next = residualMatrix(A, B, R, Q, S_next);
    const double r_now = residual.norm(), r_next = residual_next.norm();
    if (guarded && !(r_next < r_now)) break;
    const double change = D.norm() / std::max(S_next.norm(), kTiny);
    S = S_next;
    residual = residual_next;
    ++result.steps;
    if (r_next < best_residual) {
      best = S;
      best_residual = r_next;
    }
    // Converged: a step at the tolerance, or a small step that no longer lowers the (accurately
    // evaluated) residual, i.e. the rounding floor. On an ill-conditioned problem the Lyapunov
    // solves are inexact and the convergence is linear, so the step sizes alone would stop early.
    if (change <= tolerance || (change < 1e-8 && !(r_next < r_now))) {
      result.converged = true;
      break;
    }
  }
  S = best;
  return result;
}

RiccatiSolution careNewton(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                           const Eigen::MatrixXd& R, const Eigen::MatrixXd& G, const RiccatiOptions& options) {
  const Eigen::LLT<Eigen::MatrixXd> R_llt(R);
  const Eigen::MatrixXd RinvBt = R_llt.solve(B.transpose());
  Eigen::MatrixXd K;
  if (options.initial_gain) {
    K = internal::checkedInitialGain(A, B, *options.initial_gain, TimeDomain::Continuous,
                                     "continuousAlgebraicRiccatiEquation");
  } else if (internal::stabilityMeasure(A, TimeDomain::Continuous) < 0.0) {
    K = Eigen::MatrixXd::Zero(B.cols(), A.rows());
  } else {
    K = bassGain(A, G, RinvBt);
  }
  // The first step from K0, which need not come from any S: (A - B K0)'S + S (A - B K0) + Q + K0'R K0 = 0.
  Eigen::MatrixXd S = solveContinuousLyapunov(A - B * K, Q + K.transpose() * R * K);
  S = internal::symmetricPart(S);
  const Corrections steps =
      newtonCorrections(A, B, R, Q, S, options.max_iterations - 1, options.convergence_tolerance, false);
  if (!steps.converged)
    throw std::runtime_error("continuousAlgebraicRiccatiEquation (Newton): no convergence in " +
                             std::to_string(options.max_iterations) +
                             " iterations (the problem is at the edge of stabilizability or detectability)");
  RiccatiSolution solution;
  solution.S = S;
  solution.iterations = 1 + steps.steps;
  return solution;
}

}  // namespace

RiccatiSolution continuousAlgebraicRiccatiEquation(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                   const CareOptions& options) {
  const internal::CheckedWeights w =
      internal::checkRiccatiInputs(A, B, Q, R, TimeDomain::Continuous, options, "continuousAlgebraicRiccatiEquation");
  const Eigen::MatrixXd Am = A, Bm = B;
  const Eigen::MatrixXd G = Bm * w.R.llt().solve(Bm.transpose());
  const Eigen::MatrixXd Gs = 0.5 * (G + G.transpose());
  if (options.refinement_steps < 0)
    throw std::invalid_argument("continuousAlgebraicRiccatiEquation: refinement_steps must be >= 0");
  RiccatiSolution solution;
  if (options.method == CareMethod::SignFunction) {
    solution = careSignFunction(Am, Gs, w.Q, options);
    solution.iterations +=
        newtonCorrections(Am, Bm, w.R, w.Q, solution.S, options.refinement_steps, options.convergence_tolerance, true)
            .steps;
  } else {
    solution = careNewton(Am, Bm, w.Q, w.R, Gs, options);
  }
  solution.relative_residual = careResidual(A, B, w.Q, w.R, solution.S);
  return solution;
}

}  // namespace armopt::control
