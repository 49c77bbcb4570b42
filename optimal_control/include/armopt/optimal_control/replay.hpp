// What says whether an optimum is physical: the true dynamics integrated under the
// transcription's own control interpolant (never the collocation polynomial, which satisfies the
// defects by construction). Works for any ContinuousDynamics.
#pragma once

#include <functional>

#include <Eigen/Core>

#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control {

/// Every replay here integrates the true dynamics (Dopri5, rtol as given, atol = rtol / 100)
/// under the scheme's control interpolant clamped to the problem's control bounds: the torque a
/// motor can give. (The quadratic Hermite-Simpson control overshoots a bound where a control
/// switches; controlOvershoot says by how much.)
///
/// Local error of a solution z of `tr` (docs/formats.md, "Summary JSON"): per interval, start at
/// knot k and compare the replay with the solution's own states: at knot k+1 and, for
/// Hermite-Simpson, at the midpoint (the dense output there against x_mid, where path
/// constraints are imposed). `per_interval` and `max`: the max-norm of those differences,
/// absolute in the state's units (rad and rad/s for an arm), as a tolerance is given.
/// `max_relative`: Betts' relative form, each component divided by 1 + its largest magnitude over
/// the trajectory's nodes (Betts, Practical Methods for Optimal Control, 2nd ed., §4.7.1).
struct LocalError {
  double max = 0.0;
  double max_relative = 0.0;
  Eigen::VectorXd per_interval;
};
LocalError localError(const Transcription& tr, const Eigen::VectorXd& z, double rtol = 1e-10);
/// Replays the clamped control open loop from x(0) through every interval (restarted at every
/// knot); max-norm difference from the last knot. Infinity when the integration cannot finish.
double resimulationError(const Transcription& tr, const Eigen::VectorXd& z, double rtol = 1e-10);

/// The largest amount (control units) by which tr.control() leaves the control bounds anywhere
/// inside an interval, before clamping; 0 when it never does. Exact for interpolants of degree
/// up to 2 (both schemes here): the extremes of each interval's quadratic are found analytically.
double controlOvershoot(const Transcription& tr, const Eigen::VectorXd& z);

/// The effort integral of u'u dt along the control interpolant clamped to the bounds (what the
/// motors would give), by 4-point Gauss-Legendre quadrature on 8 equal pieces of each interval:
/// exact for the unclamped interpolants here (a quadratic u gives a quartic u'u), and a clamp's
/// kink costs O(piece^2) of one piece. The transcription's own cost is the nodal quadrature
/// (Simpson for Hermite-Simpson); this is the figure a peer's effort should be compared with.
double clampedEffort(const Transcription& tr, const Eigen::VectorXd& z);

/// Integrates interval k of z from its first knot under the clamped control (as localError) and
/// calls observer(t, x, u) at samples + 1 evenly spaced times, both ends included. False when
/// the integration cannot finish.
bool sampleInterval(const Transcription& tr, const Eigen::VectorXd& z, int k, int samples,
                    const std::function<void(double, const Eigen::VectorXd&, const Eigen::VectorXd&)>& observer,
                    double rtol = 1e-10);

}  // namespace armopt::optimal_control
