// Adaptive mesh refinement for the collocation transcriptions (Betts, Practical Methods for
// Optimal Control and Estimation Using Nonlinear Programming, 2nd ed., SIAM 2010, §4.7: split the
// intervals whose local error exceeds the tolerance, then re-solve warm from the previous
// solution interpolated onto the new mesh).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control {

/// The solution z of `from` as a point of `to` (same problem, another mesh): states by the cubic
/// Hermite interpolant of each old interval (its knots and their slopes f; for Hermite-Simpson it
/// is the collocation cubic itself), controls by the old transcription's own interpolant, the
/// final time and the peak variable carried over; clamped to the bounds of `to`.
Eigen::VectorXd interpolateSolution(const Transcription& from, const Eigen::VectorXd& z, const Transcription& to);

/// The multipliers of the solution z of `from` (Ipopt's, in the NLP's own unscaled rows) as
/// multipliers of `to` (same problem, another mesh; z_to its interpolated point), so that the
/// re-solve can start primal-dual (Betts §4.7 re-solves from the interpolated solution; the
/// multipliers are carried as the discretizations of continuous functions they are):
/// - a Simpson or trapezoidal defect row's multiplier approximates the costate, O(1) whatever h
///   is: interpolated in time between the interval centres;
/// - a Hermite (midpoint) defect row's multiplier is O(h_k) (its stationarity at x_mid balances
///   terms weighted by 4 h_k / 6): carried as lambda / h_k and multiplied by the new h;
/// - path-constraint rows, peak rows and the bound multipliers of node variables are node
///   quadrature weights w_j times a density: carried as value / w_j, knots from knots and
///   midpoints from midpoints, times the new weight; the peak rows then rescaled so that their
///   sum, which the stationarity in the peak variable fixes, is the old one;
/// - the fixed boundary values (x(0), fixed entries of x(T)) and T and the peak variable keep their
///   multipliers: they are point conditions, not densities.
/// Linear interpolation keeps z_lower, z_upper >= 0; the barrier is carried as is. Throws
/// std::invalid_argument when the sizes do not fit `from` or the problems differ in layout.
Duals interpolateDuals(const Transcription& from, const Eigen::VectorXd& z, const Duals& duals,
                       const Transcription& to, const Eigen::VectorXd& z_to);

/// Most parts one interval is split into in one pass (a non-finite error is split into 4).
inline constexpr int kMaxSplit = 8;

/// The next mesh (interval lengths as fractions of T): every interval whose local error e exceeds
/// tol is split into m equal parts, the least m >= 2 with e / m^(p+1) <= safety * tol (the local
/// error of a scheme of order p scales as h^(p+1)), at most kMaxSplit; the others are kept.
/// safety < 1 aims below the tolerance so that a split interval lands under it, not just at it
/// (0.5: one halving of margin). parts, when given, receives m per old interval.
std::vector<double> refineMesh(const std::vector<double>& fractions, const Eigen::VectorXd& errors, double tol,
                               int order, std::vector<int>* parts = nullptr, double safety = 0.5);

}  // namespace armopt::optimal_control
