// A sampled estimate of the region of attraction of an LQR-stabilized equilibrium of the arm under
// torque saturation.
//
// The closed loop is the full nonlinear arm (articulated-body forward dynamics) driven by
//   u = clamp(u* - K (x - x*), u_min, u_max)
// continuously for a continuous design, or sampled and held every `period` seconds for a discrete
// one. A radius r is accepted when at least `success_fraction` of N initial deviations, uniform
// on the max-norm sphere ||q0 - q*||_inf = r with qd0 = 0, end within `convergence_tolerance` of x*
// (max-norm, rad and rad/s, no angle wrapping: a swing through a full turn is not a return) after
// `horizon` seconds of adaptive Dormand-Prince 5(4) integration. Bisection on r in
// [0, max_radius] returns the largest accepted radius found to within radius_tolerance.
//
// What it returns is an estimate, not a certificate: sampling can miss thin failing sets, and the
// accepted fraction need not be monotone in r (bisection finds one crossing). The same N unit
// directions are scaled to every radius (common random numbers), which makes the fraction
// change with r alone and the bisection steady. Each sample draws its direction from its own
// generator seeded by (seed, index) and is simulated independently, so the result is bit-for-bit
// the same for any thread count.
#pragma once

#include "armopt/control/lqr.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace armopt::control {

// DOPRI5 tolerances for the closed-loop simulations: rtol 1e-8, atol 1e-10 keep the integration
// error five orders below the 1e-3 verdict threshold on trajectories that converge, so only
// samples within ~1e-8 of the region's boundary (where any verdict is a coin toss) can flip; the
// default 1e-6 would do for the verdict but makes the boundary samples less reproducible across
// tolerances. The step budget is per sample.
inline core::Dopri5Options regionOfAttractionIntegratorDefaults() {
  core::Dopri5Options o;
  o.rtol = 1e-8;
  o.atol = 1e-10;
  o.max_steps = 200000;
  return o;
}

struct RegionOfAttractionOptions {
  // Initial deviations per radius. 100 puts the 95 % criterion's sampling error at about
  // sqrt(0.95 * 0.05 / 100) = 2.2 %: a radius whose true fraction is 90 % is refused with
  // probability ~99 %.
  int samples = 100;
  // The accepted fraction (the 95 %): a region with thin failing slivers still counts.
  double success_fraction = 0.95;
  // Simulated seconds (the 10 s): the default arm's upright design with
  // Q = diag(10, 10, 10, 1, 1, 1), R = I has its slowest poles at -0.64 +- 0.61i, so 10 s is 6.4
  // time constants and a 0.3 rad deviation decays below the tolerance in it. For slower designs
  // lengthen it, or slow convergence reads as failure.
  double horizon = 10.0;
  // The convergence test ||x(horizon) - x*||_inf < 1e-3 (rad, rad/s): well above the integration
  // error, well below any deviation a user would call "not there".
  double convergence_tolerance = 1e-3;
  // Upper end of the bisection (rad). pi: beyond it the sphere wraps a joint angle around.
  double max_radius = 3.14159265358979323846;
  // Bisection stops when the bracket is this narrow (rad): 1e-3 rad is below what sampling with
  // N = 100 can resolve, so narrower brackets would only repeat the sampling noise.
  double radius_tolerance = 1e-3;
  // Seed of the per-sample generators (fixed: the estimate is reproducible).
  std::uint64_t seed = 1;
  // Worker threads; 0 = std::thread::hardware_concurrency(). The result does not depend on it.
  int threads = 0;
  core::Dopri5Options integrator = regionOfAttractionIntegratorDefaults();
};

// One tested radius.
struct RadiusTrial {
  double radius = 0.0;
  int converged = 0;    // samples that met the convergence test
  double fraction = 0;  // converged / samples
};

struct RegionOfAttractionResult {
  double radius = 0.0;              // the largest accepted radius (0 if none was)
  double fraction = 1.0;            // its converging fraction (1 at r = 0: x* itself)
  double failed_radius = 0.0;       // the smallest refused radius above it (inf if max_radius passed)
  double failed_fraction = 0;       // its converging fraction
  bool reached_max_radius = false;  // max_radius itself was accepted: the region may be bigger
  std::vector<RadiusTrial> trials;  // every tested radius, in the order tested
  long simulations = 0;
  long evaluations = 0;  // right-hand-side evaluations over all simulations
};

RegionOfAttractionResult estimateRegionOfAttraction(const dynamics::Model& model, const EquilibriumLqr& controller,
                                                    const Eigen::Ref<const Eigen::VectorXd>& u_min,
                                                    const Eigen::Ref<const Eigen::VectorXd>& u_max,
                                                    const RegionOfAttractionOptions& options = {});

// The initial deviation dq of sample `index` at unit radius: uniform on the surface of the cube
// [-1, 1]^nq (a face, i.e. a joint and a sign, uniformly, then the other coordinates uniformly).
Eigen::VectorXd sampleDirection(std::uint64_t seed, std::uint64_t index, int nq);

// ||x(horizon) - x*||_inf of every sample at radius r, in sample order (infinity where the
// integration failed). estimateRegionOfAttraction counts the entries below the tolerance.
std::vector<double> finalDeviations(const dynamics::Model& model, const EquilibriumLqr& controller,
                                    const Eigen::Ref<const Eigen::VectorXd>& u_min,
                                    const Eigen::Ref<const Eigen::VectorXd>& u_max, double radius,
                                    const RegionOfAttractionOptions& options = {});

}  // namespace armopt::control
