// The `armopt lqr` design as one call: an LQR about an equilibrium of the arm (continuous, or
// discrete at a controller period), optionally with a sampled region-of-attraction estimate
// under torque saturation, and the JSON and text reports of it.
//
// Q and R are diagonal here (the command line's form; for full matrices call lqr.hpp directly).
// A diagonal of one entry broadcasts to every state (input); the defaults are Q = I and R = I.
// Returns the design of lqr.hpp and, when asked for, the estimate of region_of_attraction.hpp.
// Errors: std::invalid_argument naming the field and what to change.
#pragma once

#include "armopt/control/lqr.hpp"
#include "armopt/control/region_of_attraction.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <optional>
#include <string>

namespace armopt::control {

struct EquilibriumDesignOptions {
  // u* at x*; none = the holding torque from the inverse dynamics.
  std::optional<Eigen::VectorXd> u_equilibrium;
  // Controller period h (s) for the discrete design (zero-order hold, per-step cost); none = the
  // continuous design.
  std::optional<double> period;
  // Diagonals of Q (nx entries, or 1 broadcast) and R (nu entries, or 1). Empty = ones: Q = I,
  // R = I weigh a radian, a radian per second and a newton metre alike, which is the neutral
  // choice for a first design of an arm whose joints are of similar size.
  Eigen::VectorXd q_diagonal;
  Eigen::VectorXd r_diagonal;
  // Torque bounds of the saturation in the region-of-attraction runs (nu entries each); empty =
  // unbounded. Both or neither. u* must lie strictly inside them.
  Eigen::VectorXd u_min, u_max;
  // When set, the region of attraction is estimated with these options (samples, seed, ...).
  std::optional<RegionOfAttractionOptions> region_of_attraction;
  // The Riccati solvers' options and the equilibrium tolerance.
  EquilibriumLqrOptions lqr;
};

struct EquilibriumDesign {
  EquilibriumLqr lqr;
  Eigen::MatrixXd Q, R;  // the weights used
  Eigen::VectorXd u_min, u_max;  // the saturation used (+-inf where unbounded)
  std::optional<RegionOfAttractionResult> region_of_attraction;
  RegionOfAttractionOptions region_of_attraction_options;  // as used, when estimated
};

EquilibriumDesign designEquilibriumLqr(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                                       const EquilibriumDesignOptions& options = {});

// A diagonal of `size` entries from `given` (size entries, or 1 broadcast, or empty = ones);
// entries must be finite and > 0 (`positive`) or >= 0. `what` names it in messages.
Eigen::VectorXd broadcastDiagonal(const Eigen::Ref<const Eigen::VectorXd>& given, Eigen::Index size, bool positive,
                                  const std::string& what);

// {"K": [[...]], "S": [[...]], "u": [...], "x": [...], "dt": h or null,
//  "closed_loop_eigenvalues": [[re, im], ...], "riccati_residual": r,
//  ["roa": {"radius", "samples", "fraction", "horizon_s", "seed", "failed_radius",
//           "failed_fraction", "reached_max_radius", "simulations"}]}
nlohmann::json equilibriumDesignJson(const EquilibriumDesign& design);

// The text `armopt lqr` prints: the equilibrium, K, S, the closed-loop eigenvalues and the estimate.
std::string equilibriumDesignReport(const EquilibriumDesign& design);

}  // namespace armopt::control
