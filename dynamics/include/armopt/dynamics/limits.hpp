// Limits of the physical values armopt accepts (docs/formats.md, "Limits"): model files, states
// given as starts or targets, and the parameters set on a model's workspace. A header of its own
// so that the few files that check them do not make every user of model.hpp recompile.
#pragma once

#include <Eigen/Core>

#include <string>

namespace armopt::dynamics {

// Magnitude limits of a model's physical values (docs/formats.md, Model): loading and
// Model::validate refuse values beyond them. Each lies orders of magnitude beyond any serial arm,
// so what it refuses is a unit mistake (mm for m, g/cm^3 read as kg/m^3 the other way) or
// garbage; within them the dynamics stay far from overflow and an adaptive integration from
// needing more than its step cap for ordinary motions.
struct ModelLimits {
  // m/s^2: 100 g. Gravity sets the arm's fastest time scale sqrt(l / g): 1e30 m/s^2 would ask
  // DOPRI5 for ~1e15 steps per second of motion.
  static constexpr double max_gravity = 1e3;
  // kg/m^3: 4.4 times osmium's 22590, the densest element.
  static constexpr double max_density = 1e5;
  // N m s/rad per joint: ten times the reflected viscous friction of the largest industrial
  // joints (~1e3). Friction over inertia is the stiffness an explicit integrator must resolve.
  static constexpr double max_friction = 1e4;
  // m: every entry of size, a, b and pin. A 100 m link is no arm (a length in mm read as m).
  static constexpr double max_length = 100.0;
};

// Magnitude limits of a state x = (q, qd) given as a start or target (simulate's x0, a problem's
// initial_state and final_state). 1e4 rad is ~1600 turns, where a double still resolves 2e-12 rad;
// 1e3 rad/s is ~9500 rpm, beyond any arm joint (motor-side speeds are not joint speeds). Larger
// values are garbage, and 1e308 overflows the first step.
struct StateLimits {
  static constexpr double max_angle = 1e4;  // rad
  static constexpr double max_speed = 1e3;  // rad/s
};

// Empty when every entry of x (2n entries, q then qd) is finite and within StateLimits; else what
// is wrong with the first one that is not: "q2 = 1e+308 is beyond |q| <= 1e4 rad (...)".
std::string stateMagnitudeProblem(const Eigen::VectorXd& x, int n);

// Throws std::invalid_argument naming the parameter unless every density is finite and > 0 and
// every friction entry finite and >= 0: otherwise the mass matrix is not positive definite (or
// friction feeds energy in) and the algorithms return NaN. `who` starts the message.
void requirePhysicalParameters(const Eigen::Ref<const Eigen::VectorXd>& densities,
                               const Eigen::Ref<const Eigen::VectorXd>& friction, const char* who);

}  // namespace armopt::dynamics
