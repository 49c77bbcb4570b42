// Shared by care.cpp and dare.cpp: input checks with the messages both solvers give.
#pragma once

#include "armopt/control/riccati.hpp"
#include "armopt/core/io.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace armopt::control::internal {

// Numbers in the module's messages: a few significant digits, which is what a reader acts on.
using core::shortNumber;

// Sizes, finiteness, symmetry (then symmetrized), Q >= 0, R > 0, stabilizability and
// detectability; returns the symmetrized Q and R.
struct CheckedWeights {
  Eigen::MatrixXd Q, R;
};
CheckedWeights checkRiccatiInputs(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                  const Eigen::Ref<const Eigen::MatrixXd>& B,
                                  const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R, TimeDomain domain,
                                  const RiccatiOptions& options, const std::string& who);

// (M + M')/2 into a new matrix: `M = 0.5 * (M + M.transpose())` would alias (Eigen evaluates
// it in place and reads entries it has already overwritten).
inline Eigen::MatrixXd symmetricPart(const Eigen::MatrixXd& M) { return 0.5 * (M + M.transpose()); }

// Relative Frobenius change ||X - Y|| / max(||X||, tiny).
double relativeChange(const Eigen::MatrixXd& next, const Eigen::MatrixXd& previous);

// The initial gain given in the options, checked for size and for stabilizing A - B K0.
Eigen::MatrixXd checkedInitialGain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& K0,
                                   TimeDomain domain, const std::string& who);

// The eigenvalues of a symmetric matrix, ascending (one SelfAdjointEigenSolver for the module:
// each instantiation of it costs seconds of compile time).
Eigen::VectorXd symmetricEigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M);

// Spectral abscissa max Re lambda (continuous) or spectral radius max |lambda| (discrete).
double stabilityMeasure(const Eigen::MatrixXd& M, TimeDomain domain);

// ---- The residuals in extended precision (long double: a 64-bit mantissa on x86-64).
// The residual's terms cancel to it, and evaluating them in double would put a floor of
// ~eps ||S|| ||B|| ||R^-1 B'S|| under the very quantity the solvers are judged and refined by;
// in long double that floor is 2000 times lower. Plain loops rather than Eigen's products: those
// kernels, instantiated for long double, cost more compile time than the rest of the solvers, for
// matrices of a few dozen rows.
using MatrixLD = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

// op(A) B, with op(A) = A' when transpose_a.
inline MatrixLD multiply(const MatrixLD& A, bool transpose_a, const MatrixLD& B) {
  const Eigen::Index rows = transpose_a ? A.cols() : A.rows(), inner = transpose_a ? A.rows() : A.cols();
  MatrixLD C(rows, B.cols());
  for (Eigen::Index j = 0; j < B.cols(); ++j)
    for (Eigen::Index i = 0; i < rows; ++i) {
      long double sum = 0;
      for (Eigen::Index l = 0; l < inner; ++l) sum += (transpose_a ? A(l, i) : A(i, l)) * B(l, j);
      C(i, j) = sum;
    }
  return C;
}

// M^-1 Y for a symmetric positive definite M, by Cholesky; NaN entries when M is not.
inline MatrixLD solveSymmetricPositiveDefinite(const MatrixLD& M, MatrixLD Y) {
  const Eigen::Index n = M.rows();
  MatrixLD L = MatrixLD::Zero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    long double d = M(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0)) return MatrixLD::Constant(Y.rows(), Y.cols(), std::numeric_limits<long double>::quiet_NaN());
    L(j, j) = std::sqrt(d);
    for (Eigen::Index i = j + 1; i < n; ++i) {
      long double v = M(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v / L(j, j);
    }
  }
  for (Eigen::Index c = 0; c < Y.cols(); ++c) {
    for (Eigen::Index i = 0; i < n; ++i) {  // L z = y
      long double v = Y(i, c);
      for (Eigen::Index k = 0; k < i; ++k) v -= L(i, k) * Y(k, c);
      Y(i, c) = v / L(i, i);
    }
    for (Eigen::Index i = n - 1; i >= 0; --i) {  // L' x = z
      long double v = Y(i, c);
      for (Eigen::Index k = i + 1; k < n; ++k) v -= L(k, i) * Y(k, c);
      Y(i, c) = v / L(i, i);
    }
  }
  return Y;
}

inline long double frobeniusNorm(const MatrixLD& M) {
  long double sum = 0;
  for (Eigen::Index i = 0; i < M.size(); ++i) sum += M.data()[i] * M.data()[i];
  return std::sqrt(sum);
}

// A Riccati residual, accumulated in long double and rounded once, with the residual relative to
// the sum of its terms' norms (what careResidual and dareResidual report).
struct ExtendedResidual {
  Eigen::MatrixXd matrix;
  double relative = 0.0;
};

inline ExtendedResidual roundedResidual(const MatrixLD& residual, long double scale) {
  const long double floor = std::numeric_limits<double>::min();
  return {residual.cast<double>(), static_cast<double>(frobeniusNorm(residual) / std::max(scale, floor))};
}

// CARE: A'S + SA - F'R^-1 F + Q with F = B'S (SGS = F'R^-1 F stays small along the directions
// where a barely controllable mode makes S huge).
inline ExtendedResidual careResidualExtended(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                             const Eigen::Ref<const Eigen::MatrixXd>& B,
                                             const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                             const Eigen::Ref<const Eigen::MatrixXd>& R,
                                             const Eigen::Ref<const Eigen::MatrixXd>& S) {
  const MatrixLD a = A.cast<long double>(), b = B.cast<long double>(), s = S.cast<long double>();
  const MatrixLD q = Q.cast<long double>();
  const MatrixLD AtS = multiply(a, true, s), SA = multiply(s, false, a);
  const MatrixLD F = multiply(b, true, s);
  const MatrixLD SGS = multiply(F, true, solveSymmetricPositiveDefinite(R.cast<long double>(), F));
  const MatrixLD residual = AtS + SA - SGS + q;
  const long double scale = frobeniusNorm(AtS) + frobeniusNorm(SA) + frobeniusNorm(SGS) + frobeniusNorm(q);
  return roundedResidual(residual, scale);
}

// DARE: A'SA - S - (B'SA)' (R + B'SB)^-1 (B'SA) + Q.
inline ExtendedResidual dareResidualExtended(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                             const Eigen::Ref<const Eigen::MatrixXd>& B,
                                             const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                             const Eigen::Ref<const Eigen::MatrixXd>& R,
                                             const Eigen::Ref<const Eigen::MatrixXd>& S) {
  const MatrixLD a = A.cast<long double>(), b = B.cast<long double>(), s = S.cast<long double>();
  const MatrixLD q = Q.cast<long double>();
  const MatrixLD SA = multiply(s, false, a), SB = multiply(s, false, b);
  const MatrixLD AtSA = multiply(a, true, SA), BtSA = multiply(b, true, SA);
  const MatrixLD R_hat = R.cast<long double>() + multiply(b, true, SB);
  const MatrixLD correction = multiply(BtSA, true, solveSymmetricPositiveDefinite(R_hat, BtSA));
  const MatrixLD residual = AtSA - s - correction + q;
  const long double scale =
      frobeniusNorm(AtSA) + frobeniusNorm(s) + frobeniusNorm(correction) + frobeniusNorm(q);
  return roundedResidual(residual, scale);
}

}  // namespace armopt::control::internal
