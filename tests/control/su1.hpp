// SU-1 (examples/problems/swing_up.json) solved once per test process, its tracking reference,
// and plants that differ from the planning model, for the TVLQR and closed-loop tests.
#pragma once

#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/dynamics/model.hpp"

#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <string>

namespace armopt::control::test {

inline const arm_optimal_control::ArmProblem& su1Problem() {
  static const arm_optimal_control::ArmProblem p =
      arm_optimal_control::loadProblem(std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/swing_up.json");
  return p;
}

// The optimum (Hermite-Simpson, 100 intervals; a few seconds), solved on first use.
inline const arm_optimal_control::OptimizeReport& su1Solution() {
  static const arm_optimal_control::OptimizeReport r = arm_optimal_control::optimize(su1Problem());
  return r;
}

inline std::shared_ptr<const TrackingReference> su1Reference(double rate = 100.0) {
  const arm_optimal_control::OptimizeReport& r = su1Solution();
  EXPECT_TRUE(r.result.success) << r.result.status;
  ReferenceOptions o;
  o.rate = rate;
  return std::make_shared<const TrackingReference>(armReference(su1Problem(), r.result.trajectory, o));
}

// The planning model with each link's density and the friction scaled.
inline dynamics::Model plant(const std::array<double, 3>& density_factor, double friction_factor) {
  dynamics::Model m = su1Problem().model;
  for (int i = 0; i < 3; ++i) m.links[static_cast<std::size_t>(i)].density *= density_factor[static_cast<std::size_t>(i)];
  for (double& k : m.friction) k *= friction_factor;
  return m;
}

// Corners of the box (densities +-12 %, friction x0.6 .. x1.5): all heavier and more
// friction, all lighter and less, and mixed ones.
struct Corner {
  std::array<double, 3> density;
  double friction;
};
inline const std::array<Corner, 6> kCorners = {{
    {{1.12, 1.12, 1.12}, 1.5},
    {{0.88, 0.88, 0.88}, 0.6},
    {{1.12, 0.88, 1.12}, 0.6},
    {{0.88, 1.12, 0.88}, 1.5},
    {{1.12, 1.12, 0.88}, 0.6},
    {{0.88, 0.88, 1.12}, 1.5},
}};

}  // namespace armopt::control::test
