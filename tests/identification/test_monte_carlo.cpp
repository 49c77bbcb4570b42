// Monte Carlo: do the reported standard errors describe the actual scatter of the estimates?
// 40 logs of the same motion with independent noise (sigma_q = 1e-3 rad, no velocities, noise
// level estimated), one fit each: the sample standard deviation of each estimate must match the
// mean reported standard error within 30 % (with 40 fits the sample deviation itself scatters by
// ~11 %), and the mean estimate must sit within 4 standard errors of the mean of the truth.
// The same fits measure the false alarms of the model-error diagnostics (diagnostics.hpp) on
// correct logs, and a second batch does so with velocities and given noise levels (the
// chi-square test too): see falseAlarmsConsistent below.
// Labelled "slow" (dozens of fits): `ctest -LE slow` skips it.
#include "fixtures.hpp"

#include "armopt/identification/estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

namespace {

// Whether a fit warned that its residuals contradict the model or the noise level.
bool modelErrorWarning(const ai::FitResult& r) {
  for (const auto& w : r.warnings)
    if (w.find("not white noise") != std::string::npos || w.find("reduced chi-square") != std::string::npos)
      return true;
  return false;
}

// P(X >= k) for X ~ Binomial(n, p).
double binomialUpperTail(int k, int n, double p) {
  double tail = 0.0;
  for (int j = k; j <= n; ++j)
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0) + j * std::log(p) +
                     (n - j) * std::log1p(-p));
  return tail;
}

// `alarms` false alarms in `logs` correct logs are consistent with a rate of at most 5 % when
// a count that high has probability >= 1 % at exactly 5 % (for 40 logs: at most 5 alarms;
// 6 or more have probability 1.4 %).
void expectFalseAlarmsConsistent(int alarms, int logs) {
  EXPECT_GE(binomialUpperTail(alarms, logs, 0.05), 0.01) << alarms << " false alarms in " << logs << " logs";
}

}  // namespace

TEST(SlowMonteCarlo, ReportedStandardErrorsMatchTheSpread) {
  armopt::test::LogSpec spec;
  spec.velocities = false;
  const ai::Log clean = armopt::test::makeLog(spec);
  const Eigen::Vector4d truth(2970.0, 2430.0, 2970.0, 0.35);
  const int fits = 40;
  Eigen::MatrixXd estimates(fits, 4), stds(fits, 4);
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> normal(0.0, 1e-3);
  double seconds = 0.0;
  int alarms = 0;
  for (int f = 0; f < fits; ++f) {
    ai::Log log = clean;
    for (int k = 0; k < log.samples(); ++k)
      for (int i = 0; i < 3; ++i) log.q(k, i) += normal(rng);
    const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
    ASSERT_TRUE(r.converged) << "fit " << f << ": " << r.termination;
    estimates.row(f) = r.estimate.transpose();
    stds.row(f) = r.std.transpose();
    seconds += r.solve_seconds;
    alarms += modelErrorWarning(r) ? 1 : 0;
  }
  RecordProperty("mean_fit_seconds", std::to_string(seconds / fits));
  RecordProperty("false_alarms", std::to_string(alarms));
  expectFalseAlarmsConsistent(alarms, fits);
  const Eigen::RowVectorXd mean = estimates.colwise().mean();
  const Eigen::RowVectorXd spread =
      ((estimates.rowwise() - mean).array().square().colwise().sum() / (fits - 1)).sqrt();
  const Eigen::RowVectorXd reported = stds.colwise().mean();
  for (int j = 0; j < 4; ++j) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", spread[j] / reported[j]);
    RecordProperty("spread_over_reported_" + std::to_string(j), buf);
    EXPECT_NEAR(spread[j] / reported[j], 1.0, 0.3) << "parameter " << j << ": spread " << spread[j] << ", reported "
                                                   << reported[j];
    EXPECT_LT(std::abs(mean[j] - truth[j]), 4.0 * reported[j] / std::sqrt(fits)) << "parameter " << j << " is biased";
  }
}

// False alarms with velocities and both noise levels given: 40 logs of 5 s at 100 Hz, each a
// different seed (independent noise on q and qd), 18 tests per log (Ljung-Box and noise level on
// six channels at the Sidak level, two chi-square tests at 0.1 %).
TEST(SlowMonteCarlo, FewFalseAlarmsWithGivenNoiseLevels) {
  armopt::test::LogSpec spec;
  spec.duration = 5.0;
  spec.sigma_q = 1e-3;
  spec.sigma_qd = 1e-2;
  const int logs = 40;
  ai::EstimatorOptions o;
  o.sigma_q = spec.sigma_q;
  o.sigma_qd = spec.sigma_qd;
  int alarms = 0;
  for (int f = 0; f < logs; ++f) {
    spec.seed = 1000 + static_cast<std::uint64_t>(f);
    const ai::FitResult r = ai::identify(armopt::test::nominalArm(), armopt::test::makeLog(spec), ai::FitSpec::all(3), o);
    ASSERT_TRUE(r.converged) << "log " << f << ": " << r.termination;
    alarms += modelErrorWarning(r) ? 1 : 0;
  }
  RecordProperty("false_alarms", std::to_string(alarms));
  expectFalseAlarmsConsistent(alarms, logs);
}
