// The analytic RNEA derivatives (rnea_derivatives.hpp, from scratch and from a bias RNEA) against
// the Jet pass through the RNEA (exact too, no shared derivative algebra) and against central
// differences of the RNEA, over the factory's models (random link counts, axes, offsets,
// friction) and states.
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_derivatives.hpp"

#include "dynamics/factory.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

namespace armopt::dynamics {
namespace {

using test::namedModels;
using test::randomState;

// Random accelerations of the order of those the torques produce (|qdd| up to ~10 rad/s^2).
Eigen::VectorXd randomAccelerations(int n, std::mt19937& rng) {
  Eigen::VectorXd a(n);
  for (int i = 0; i < n; ++i) a[i] = test::uniform(rng, -10.0, 10.0);
  return a;
}

// Both routes are exact, so they differ by rounding alone: an entry sums ~100 products over the
// two recursions of n <= 6 links, the largest of the order of max|dtau|, so a few tens of ulps
// of the entries' scale (~1e-14) at worst; the bound is 1e-13 of it (measured: 2e-15).
TEST(RneaDerivatives, AnalyticEqualsTheJetPass) {
  std::mt19937 rng(3);
  double worst = 0.0;
  for (const auto& [name, model] : namedModels()) {
    const int n = model.nq();
    Data data(model);
    RneaDerivativeWorkspace<double> ws(model);
    InverseDynamicsDerivatives jet(model);
    Eigen::MatrixXd analytic(n, 2 * n), reference;
    for (int trial = 0; trial < 10; ++trial) {
      const test::State s = randomState(model, rng);
      const Eigen::VectorXd qdd = randomAccelerations(n, rng);
      Eigen::VectorXd x(2 * n);
      x << s.q, s.qd;
      inverseDynamicsDerivatives(model, data, ws, s.q, s.qd, qdd, analytic);
      const Eigen::VectorXd tau = data.tau;
      jet.compute(x, qdd, reference);
      const double scale = std::max(1.0, reference.cwiseAbs().maxCoeff());
      const double e = (analytic - reference).cwiseAbs().maxCoeff() / scale;
      worst = std::max(worst, e);
      EXPECT_LT(e, 1e-13) << name << " trial " << trial;
      // The values left in data are the RNEA's at (q, qd, qdd).
      Data plain(model);
      const Eigen::VectorXd expected = inverseDynamics(model, plain, s.q, s.qd, qdd);
      const double tau_scale = std::max(1.0, expected.cwiseAbs().maxCoeff());
      EXPECT_LT((tau - expected).cwiseAbs().maxCoeff(), 1e-13 * tau_scale) << name;
      // From the bias RNEA at (q, qd, 0) left in the data: the same derivatives and values, but for
      // the rounding of the accelerations added in a separate pass.
      inverseDynamics(model, plain, s.q, s.qd, Eigen::VectorXd::Zero(n));
      Eigen::MatrixXd from_bias(n, 2 * n);
      inverseDynamicsDerivativesFromBias(model, plain, ws, s.qd, qdd, from_bias);
      EXPECT_LT((from_bias - reference).cwiseAbs().maxCoeff() / scale, 1e-13) << name << " trial " << trial;
      EXPECT_LT((plain.tau - expected).cwiseAbs().maxCoeff(), 1e-13 * tau_scale) << name;
    }
  }
  std::printf("analytic vs Jet: worst %.2e of max|dtau|\n", worst);
}

// Central differences of the RNEA held at other parameters than the model's (densities and
// friction changed through setParameters): the analytic form must read them from Data. Step
// delta = 1e-5: truncation delta^2 / 6 |tau'''| (|tau'''| ~ |dtau| (1 + |qd|)^2 on these arms, so
// ~3e-10 of the scale) plus rounding eps |tau| / delta (~2e-11 of it); the bound 1e-9 sits above
// both (measured: 1.3e-10).
TEST(RneaDerivatives, AnalyticMatchesCentralDifferencesAtDataParameters) {
  std::mt19937 rng(5);
  const double delta = 1e-5;
  double worst = 0.0;
  for (const auto& [name, model] : namedModels(11)) {
    const int n = model.nq();
    Data data(model), probe(model);
    Eigen::VectorXd densities(n), friction(n);
    for (int i = 0; i < n; ++i) {
      densities[i] = model.links[static_cast<std::size_t>(i)].density * test::uniform(rng, 0.5, 1.5);
      friction[i] = test::uniform(rng, 0.0, 3.0);
    }
    setParameters(model, data, densities, friction);
    setParameters(model, probe, densities, friction);
    RneaDerivativeWorkspace<double> ws(model);
    Eigen::MatrixXd analytic(n, 2 * n), differences(n, 2 * n);
    for (int trial = 0; trial < 5; ++trial) {
      const test::State s = randomState(model, rng);
      const Eigen::VectorXd qdd = randomAccelerations(n, rng);
      inverseDynamicsDerivatives(model, data, ws, s.q, s.qd, qdd, analytic);
      for (int c = 0; c < 2 * n; ++c) {
        Eigen::VectorXd q = s.q, qd = s.qd;
        double& z = c < n ? q[c] : qd[c - n];
        const double z0 = z;
        z = z0 + delta;
        const Eigen::VectorXd plus = inverseDynamics(model, probe, q, qd, qdd);
        z = z0 - delta;
        const Eigen::VectorXd minus = inverseDynamics(model, probe, q, qd, qdd);
        differences.col(c) = (plus - minus) / (2.0 * delta);
      }
      const double scale = std::max(1.0, differences.cwiseAbs().maxCoeff());
      const double e = (analytic - differences).cwiseAbs().maxCoeff() / scale;
      worst = std::max(worst, e);
      EXPECT_LT(e, 1e-9) << name << " trial " << trial;
    }
  }
  std::printf("analytic vs central differences: worst %.2e of max|dtau|\n", worst);
}

TEST(RneaDerivatives, RefusesWrongSizes) {
  const Model model = defaultArm();
  Data data(model);
  RneaDerivativeWorkspace<double> ws(model);
  Eigen::MatrixXd wrong(3, 5);
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(inverseDynamicsDerivatives(model, data, ws, z, z, z, wrong), std::invalid_argument);
  Eigen::MatrixXd right(3, 6);
  EXPECT_THROW(inverseDynamicsDerivatives(model, data, ws, Eigen::VectorXd::Zero(2), z, z, right),
               std::invalid_argument);
}

}  // namespace
}  // namespace armopt::dynamics
