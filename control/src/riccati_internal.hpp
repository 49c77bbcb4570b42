// Shared by care.cpp and dare.cpp: input checks with the messages both solvers give.
#pragma once

#include "armopt/control/riccati.hpp"

#include <Eigen/Core>

#include <sstream>
#include <string>

namespace armopt::control::internal {

// Numbers in the module's messages: a few significant digits, which is what a reader acts on.
inline std::string formatNumber(double v, int digits = 6) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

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

// Spectral abscissa max Re lambda (continuous) or spectral radius max |lambda| (discrete).
double stabilityMeasure(const Eigen::MatrixXd& M, TimeDomain domain);

}  // namespace armopt::control::internal
