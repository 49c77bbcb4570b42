// Test factory (in the style of Crocoddyl's unit-test factories): random arms and states, and a
// list of named models so that one test can sweep every kind of model.
//
// Random models are physically plausible but deliberately irregular: random unit axes (and, with
// some probability, the coordinate axes +-x, +-y, +-z, which take the special branch of
// reactionBasis), random joint offsets a and CoM offsets b, random prism sizes and densities,
// shared or per-joint friction, and pins moved along the joint's axis line (pin = a + s axis).
//
// Parameter ranges are kept within about one order of magnitude (sizes 0.05..0.4 m, densities
// 1000..8000 kg/m^3) so that the joint-space inertia matrix stays well conditioned; the tests'
// tolerances are derived from double rounding times that conditioning (see test_formulations.cpp,
// which also asserts the conditioning it assumes).
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace armopt::test {

using dynamics::Link;
using dynamics::Model;

struct RandomModelOptions {
  // Probability that a joint axis is a coordinate axis (+-x, +-y, +-z) rather than a random one.
  double coordinate_axis_probability = 0.3;
  // Probability that a joint has a pin moved off `a` along its axis (pin_given = true).
  double pin_probability = 0.5;
  enum class Friction { Random, Zero, Shared, PerJoint };
  Friction friction = Friction::Random;  // Random: shared or per joint, by a coin flip
  double gravity = 9.81;
};

inline double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline Eigen::Vector3d uniformVector(std::mt19937& rng, double lo, double hi) {
  return {uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi)};
}

// A unit vector uniformly distributed on the sphere.
inline Eigen::Vector3d randomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    if (v.norm() > 1e-3) return v.normalized();
  }
}

inline Eigen::Vector3d randomCoordinateAxis(std::mt19937& rng) {
  const int k = std::uniform_int_distribution<int>(0, 2)(rng);
  const double sign = std::uniform_int_distribution<int>(0, 1)(rng) ? 1.0 : -1.0;
  return sign * Eigen::Vector3d::Unit(k);
}

inline Model randomModel(int n, std::mt19937& rng, const RandomModelOptions& options = {}) {
  Model m;
  m.name = "random" + std::to_string(n);
  m.gravity = options.gravity;
  for (int i = 0; i < n; ++i) {
    Link l;
    l.density = uniform(rng, 1000.0, 8000.0);
    l.size = uniformVector(rng, 0.05, 0.4);
    l.axis = uniform(rng, 0.0, 1.0) < options.coordinate_axis_probability ? randomCoordinateAxis(rng)
                                                                          : randomUnitVector(rng);
    l.a = i == 0 ? uniformVector(rng, -0.2, 0.2) : uniformVector(rng, -0.3, 0.3);
    l.b = uniformVector(rng, -0.3, 0.3);
    if (uniform(rng, 0.0, 1.0) < options.pin_probability) {
      l.pin = l.a + uniform(rng, -0.3, 0.3) * l.axis;
      l.pin_given = true;
    } else {
      l.pin = l.a;
    }
    m.links.push_back(l);
  }
  using F = RandomModelOptions::Friction;
  F mode = options.friction;
  if (mode == F::Random) mode = uniform(rng, 0.0, 1.0) < 0.5 ? F::Shared : F::PerJoint;
  switch (mode) {
    case F::Zero: m.friction = {0.0}; break;
    case F::Shared: m.friction = {uniform(rng, 0.0, 2.0)}; break;
    default:
      m.friction.clear();
      for (int i = 0; i < n; ++i) m.friction.push_back(uniform(rng, 0.0, 2.0));
      break;
  }
  m.validate();
  return m;
}

// Model with every axis a coordinate axis of either sign (the docs/formats.md special cases).
inline Model randomCoordinateAxisModel(int n, std::mt19937& rng) {
  RandomModelOptions o;
  o.coordinate_axis_probability = 1.0;
  Model m = randomModel(n, rng, o);
  m.name = "coordinate" + std::to_string(n);
  return m;
}

struct State {
  Eigen::VectorXd q, qd, u;
};

// A torque scale per joint: the weight of the links it carries times their reach, so random
// torques are of the order of the gravity torques.
inline Eigen::VectorXd torqueScale(const Model& model) {
  const int n = model.nq();
  Eigen::VectorXd s(n);
  double mass = 0.0, reach = 0.0;
  for (int i = n - 1; i >= 0; --i) {
    mass += model.links[i].mass();
    reach += model.links[i].a.norm() + model.links[i].b.norm();
    s[i] = model.gravity * mass * reach + 1e-3;
  }
  return s;
}

struct StateOptions {
  double q_range = 3.14159;  // q uniform in [-q_range, q_range] (rad)
  double qd_range = 3.0;     // rad/s
  double u_factor = 1.0;     // u_i uniform in +-u_factor * torqueScale_i
};

inline State randomState(const Model& model, std::mt19937& rng, const StateOptions& o = {}) {
  const int n = model.nq();
  State s{Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n)};
  const Eigen::VectorXd scale = torqueScale(model);
  for (int i = 0; i < n; ++i) {
    s.q[i] = uniform(rng, -o.q_range, o.q_range);
    s.qd[i] = uniform(rng, -o.qd_range, o.qd_range);
    s.u[i] = o.u_factor * uniform(rng, -1.0, 1.0) * scale[i];
  }
  return s;
}

struct NamedModel {
  std::string name;
  Model model;
};

inline std::string sourcePath(const std::string& relative) {
  return std::string(ARMOPT_SOURCE_DIR) + "/" + relative;
}

// Every kind of model a sweep should cover: the default arm, the pins variant of the reference
// tables, random chains of 1..6 links, a chain with coordinate axes only, and chains with
// frictionless and per-joint-friction joints. Deterministic for a given seed.
inline std::vector<NamedModel> namedModels(unsigned seed = 7) {
  std::vector<NamedModel> out;
  out.push_back({"arm3", dynamics::defaultArm()});
  out.push_back({"arm3_pins", dynamics::loadModel(sourcePath("tests/data/arm3_pins.json"))});
  std::mt19937 rng(seed);
  for (int n = 1; n <= 6; ++n) out.push_back({"random" + std::to_string(n), randomModel(n, rng)});
  out.push_back({"coordinate_axes5", randomCoordinateAxisModel(5, rng)});
  RandomModelOptions o;
  o.friction = RandomModelOptions::Friction::Zero;
  o.pin_probability = 0.0;
  out.push_back({"frictionless4_no_pins", randomModel(4, rng, o)});
  o.friction = RandomModelOptions::Friction::PerJoint;
  o.pin_probability = 1.0;
  out.push_back({"per_joint_friction3_all_pins", randomModel(3, rng, o)});
  return out;
}

// max(1, |x|_inf): the scale for "relative" comparisons of accelerations.
inline constexpr double kEps = std::numeric_limits<double>::epsilon();
// Agreement of two direct double computations on the factory's well-conditioned models (the
// derivation and the conditioning check are in test_formulations.cpp).
inline constexpr double kRel = 1e-10;

inline double maxAbs(const Eigen::VectorXd& v) { return v.lpNorm<Eigen::Infinity>(); }

inline double scaleOf(const Eigen::VectorXd& x) { return std::max(1.0, x.lpNorm<Eigen::Infinity>()); }

}  // namespace armopt::test
