// The residual diagnostics (diagnostics.hpp): the distributions they rest on, and the fit's
// model-error warning on logs that break the model (torques logged below their change rate, a
// friction law the model does not have). The chi-square of a given noise level is tested with the
// noisy fits (test_estimator.cpp), the false-alarm rate on correct logs by the slow Monte Carlo
// suite (test_monte_carlo.cpp).
#include "fixtures.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/identification/diagnostics.hpp"
#include "armopt/identification/estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;
using armopt::test::joined;
using armopt::test::LogSpec;
using armopt::test::mentions;

namespace {

const char* kModelError = "the residuals are not white noise";

}  // namespace

// Against tabulated quantiles (Abramowitz & Stegun, Table 26.8; large dof by Wilson-Hilferty to
// its ~1e-4 accuracy there).
TEST(Diagnostics, ChiSquareTailsAndSidak) {
  EXPECT_NEAR(ai::chiSquareSurvival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(ai::chiSquareSurvival(18.307038, 10), 0.05, 1e-6);
  EXPECT_NEAR(ai::chiSquareSurvival(29.588298, 10), 0.001, 1e-7);
  EXPECT_NEAR(ai::chiSquareSurvival(2.558212, 10), 0.99, 1e-6);
  EXPECT_NEAR(ai::chiSquareSurvival(1074.679, 1000), 0.05, 1e-4);
  EXPECT_NEAR(ai::chiSquareQuantile(0.95, 10), 18.307038, 1e-5);
  {
    // Wilson-Hilferty, accurate to ~1e-5 relative at 3000 degrees of freedom.
    const double nu = 3000, z = -3.2905267;  // the normal 0.05 % quantile
    const double wh = nu * std::pow(1.0 - 2.0 / (9.0 * nu) + z * std::sqrt(2.0 / (9.0 * nu)), 3);
    EXPECT_NEAR(ai::chiSquareQuantile(0.0005, nu), wh, 0.1);
  }
  EXPECT_NEAR(ai::sidakLevel(0.05, 6), 1.0 - std::pow(0.95, 1.0 / 6.0), 1e-15);
  EXPECT_NEAR(ai::sidakLevel(0.05, 1), 0.05, 1e-15);
}

// White noise passes Ljung-Box (p uniform: over 200 series about 5 % below 0.05, here a binomial
// 4-sigma range), an AR(1) series with coefficient 0.3 fails it; the short-window smoother's noise
// estimate of pure noise is sigma^2 within its spread, and its spread factor matches the scatter.
TEST(Diagnostics, LjungBoxAndSmootherNoiseOnKnownSeries) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int N = 1000, runs = 200;
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(N, 0.0, (N - 1) * 0.01);
  int rejected = 0;
  Eigen::VectorXd ratios(runs);
  double concentration = 0.0;
  for (int run = 0; run < runs; ++run) {
    Eigen::MatrixXd e(N, 1);
    for (int k = 0; k < N; ++k) e(k, 0) = 2e-3 * normal(rng);
    if (ai::ljungBox(e.col(0)).p_value < 0.05) ++rejected;
    const ai::SmootherNoise sm = ai::smootherNoise(t, e);
    ratios[run] = sm.variance[0] / 4e-6;
    concentration = sm.concentration;
  }
  const double expected = 0.05 * runs, sd = std::sqrt(runs * 0.05 * 0.95);
  EXPECT_LT(std::abs(rejected - expected), 4.0 * sd) << rejected << " of " << runs;
  // The scatter of the smoother's variance estimate is sqrt(2 tr(B^2)) / tr(B) = sqrt(2 c).
  const double mean = ratios.mean();
  const double spread = std::sqrt((ratios.array() - mean).square().sum() / (runs - 1));
  EXPECT_NEAR(mean, 1.0, 4.0 * std::sqrt(2.0 * concentration / runs));
  EXPECT_NEAR(spread / std::sqrt(2.0 * concentration), 1.0, 4.0 / std::sqrt(2.0 * runs));
  Eigen::VectorXd ar(N);
  ar[0] = normal(rng);
  for (int k = 1; k < N; ++k) ar[k] = 0.3 * ar[k - 1] + normal(rng);
  EXPECT_LT(ai::ljungBox(ar).p_value, 1e-10);
}

// (a) The arm receives torques that change every 10 ms, but the log records them only every
// 50 ms (each logged value held over five rows): the log's u is not what the arm received. The
// fit cannot follow the motion with the logged torques, and the diagnostics say so.
TEST(Diagnostics, WarnsWhenTheInputsWereLoggedBelowTheirChangeRate) {
  LogSpec spec;
  spec.duration = 6.0;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  spec.seed = 21;
  ai::Log log = armopt::test::makeLog(spec);
  for (int k = 0; k < log.samples(); ++k) log.u.row(k) = log.u.row(k - k % 5);
  const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  EXPECT_TRUE(mentions(r.warnings, kModelError)) << joined(r.warnings);
  EXPECT_TRUE(mentions(r.warnings, "standard errors, which assume white noise, are too small")) << joined(r.warnings);
  int failing = 0;
  for (const auto& ch : r.diagnostics.channels) failing += ch.white ? 0 : 1;
  EXPECT_GE(failing, 1);
}

namespace {

// The default arm's truth with Coulomb friction added to its viscous friction,
//   tau_f = -k qd - Fc tanh(qd / v),  Fc = 0.15 N m, v = 0.02 rad/s (a smooth sign),
// recorded at 100 Hz under held sum-of-sines torques by RK4 at 0.5 ms steps (local error far
// below the noise; the estimator integrates with its own RK4 at 2 ms, so nothing is shared).
ai::Log coulombLog(double duration, double sigma_q, std::uint64_t seed) {
  const ad::Model truth = armopt::test::trueArm();
  const ad::Input input = armopt::test::excitingInput(duration, 100.0);
  const Eigen::VectorXd t = ad::sampleTimes(duration, 100.0);
  const int N = static_cast<int>(t.size()), n = truth.nq();
  ad::Data data(truth);
  auto f = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& u) {
    Eigen::VectorXd tau = u;
    for (int i = 0; i < n; ++i) tau[i] -= 0.15 * std::tanh(x[n + i] / 0.02);
    Eigen::VectorXd dx(2 * n);
    dx.head(n) = x.tail(n);
    dx.tail(n) = ad::aba(truth, data, x.head(n), x.tail(n), tau);
    return dx;
  };
  ai::Log log;
  log.source = "coulomb";
  log.t = t;
  log.q.resize(N, n);
  log.qd.resize(N, 0);
  log.u = input.values().topRows(N);
  Eigen::VectorXd x = armopt::test::startState();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma_q);
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < n; ++i) log.q(k, i) = x[i] + normal(rng);
    if (k + 1 == N) break;
    const Eigen::VectorXd u = log.u.row(k).transpose();
    const int steps = 20;
    const double h = (t[k + 1] - t[k]) / steps;
    for (int s = 0; s < steps; ++s) {
      const Eigen::VectorXd k1 = f(x, u), k2 = f(x + 0.5 * h * k1, u), k3 = f(x + 0.5 * h * k2, u),
                            k4 = f(x + h * k3, u);
      x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return log;
}

}  // namespace

// (b) The wrong friction form: data with Coulomb + viscous friction, fitted by the viscous-only
// model. The friction estimate soaks up what it can; the rest is a systematic residual.
TEST(Diagnostics, WarnsWhenTheFrictionLawIsWrong) {
  const ai::Log log = coulombLog(6.0, 1e-3, 4);
  const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  EXPECT_TRUE(mentions(r.warnings, kModelError)) << joined(r.warnings);
  // The channels are named.
  EXPECT_TRUE(mentions(r.warnings, "q1 (") || mentions(r.warnings, "q2 (") || mentions(r.warnings, "q3 ("))
      << joined(r.warnings);
}
