// Logs for the identification tests: a "true" arm perturbed away from the nominal model the
// estimator is given, torques that excite every joint, and simulation by a different, tighter
// integration (DOPRI5 at rtol 1e-12) than the estimator's own RK4 (no inverse crime).
#pragma once

#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/log.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace armopt::test {

// The nominal model: the default arm (densities 2700, k = 0.2).
inline dynamics::Model nominalArm() { return dynamics::defaultArm(); }

// The truth: densities x1.1, x0.9, x1.1 and k = 0.35.
inline dynamics::Model trueArm() {
  dynamics::Model m = dynamics::defaultArm();
  m.links[0].density *= 1.1;
  m.links[1].density *= 0.9;
  m.links[2].density *= 1.1;
  m.friction = {0.35};
  return m;
}

// Sum-of-sines torques (N m) held at `rate` Hz: a few incommensurate frequencies per joint, sized
// for the default arm (joint 2 carries most of the gravity load). scale[i] multiplies joint i's.
inline dynamics::Input excitingInput(double duration, double rate, const Eigen::Vector3d& scale = {1, 1, 1}) {
  const Eigen::VectorXd t = dynamics::sampleTimes(duration, rate);
  Eigen::MatrixXd u(t.size(), 3);
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    const double s = t[k];
    u(k, 0) = scale[0] * (6.0 * std::sin(1.3 * s) + 4.0 * std::sin(3.7 * s + 0.4) + 2.0 * std::sin(7.9 * s + 1.0));
    u(k, 1) = scale[1] * (8.0 * std::sin(1.9 * s + 0.3) + 5.0 * std::sin(4.3 * s + 1.1) + 3.0 * std::sin(9.1 * s));
    u(k, 2) = scale[2] * (3.0 * std::sin(2.3 * s + 0.7) + 2.0 * std::sin(5.3 * s + 0.2) + 1.0 * std::sin(11.3 * s));
  }
  return dynamics::Input::zeroOrderHold(t, u);
}

inline Eigen::VectorXd startState() {
  Eigen::VectorXd x0(6);
  x0 << 0.1, -1.2, 0.4, 0.0, 0.3, -0.2;
  return x0;
}

struct LogSpec {
  double duration = 10.0;
  double rate = 100.0;
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
  std::uint64_t seed = 0;
  bool velocities = true;
};

// The truth's response, recorded as an experiment would: DOPRI5 at rtol 1e-12 (atol 1e-14).
inline identification::Log makeLog(const dynamics::Model& truth, const dynamics::Input& input, const LogSpec& spec,
                                   const Eigen::VectorXd& x0 = startState()) {
  dynamics::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  o.sigma_q = spec.sigma_q;
  o.sigma_qd = spec.sigma_qd;
  o.seed = spec.seed;
  const auto sim = dynamics::simulate(truth, x0, input, spec.duration, spec.rate, o);
  return identification::logFromSimulation(sim, spec.velocities);
}

inline identification::Log makeLog(const LogSpec& spec) {
  return makeLog(trueArm(), excitingInput(spec.duration, spec.rate), spec);
}

// The Cramer-Rao lower bound on (densities, k, x0) of a log of `truth` (noise sigma_q on q and,
// when `velocities`, sigma_qd on qd): the inverse of the Fisher information sum_k S_k^T S_k / sigma^2
// with the sensitivities S_k = dx(t_k)/d(densities, k, x0) taken by central differences of the
// DOPRI5 simulation (rtol 1e-12) itself: independent of the estimator's RK4 and Jet derivatives.
inline Eigen::MatrixXd cramerRaoBound(const dynamics::Model& truth, const dynamics::Input& input, const LogSpec& spec,
                                      const Eigen::VectorXd& x0 = startState()) {
  const int n = truth.nq(), nx = 2 * n, np = n + 1, nz = np + nx;
  dynamics::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  auto run = [&](const Eigen::VectorXd& z) {
    dynamics::Model m = truth;
    for (int i = 0; i < n; ++i) m.links[i].density = z[i];
    m.friction = {z[n]};
    return dynamics::simulate(m, z.tail(nx), input, spec.duration, spec.rate, o);
  };
  Eigen::VectorXd z(nz);
  for (int i = 0; i < n; ++i) z[i] = truth.links[i].density;
  z[n] = truth.friction[0];
  z.tail(nx) = x0;
  const int N = dynamics::sampleTimes(spec.duration, spec.rate).size();
  const int rows = spec.velocities ? nx : n;
  Eigen::MatrixXd J(static_cast<Eigen::Index>(N) * rows, nz);
  for (int c = 0; c < nz; ++c) {
    const double h = c < np ? 1e-4 * std::abs(z[c]) : 1e-5;
    Eigen::VectorXd za = z, zb = z;
    za[c] += h;
    zb[c] -= h;
    const auto a = run(za), b = run(zb);
    for (int k = 0; k < N; ++k) {
      J.block(static_cast<Eigen::Index>(k) * rows, c, n, 1) = (a.q.row(k) - b.q.row(k)).transpose() / (2 * h * spec.sigma_q);
      if (spec.velocities)
        J.block(static_cast<Eigen::Index>(k) * rows + n, c, n, 1) =
            (a.qd.row(k) - b.qd.row(k)).transpose() / (2 * h * spec.sigma_qd);
    }
  }
  return (J.transpose() * J).inverse();
}

// Whether any warning contains `part`; the warnings one per line, for a failure message.
inline bool mentions(const std::vector<std::string>& warnings, const std::string& part) {
  return std::any_of(warnings.begin(), warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

inline std::string joined(const std::vector<std::string>& warnings) {
  std::string s;
  for (const auto& w : warnings) s += "\n  " + w;
  return s;
}

}  // namespace armopt::test
