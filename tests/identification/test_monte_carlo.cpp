// Monte Carlo: do the reported standard errors describe the actual scatter of the estimates?
// 40 logs of the same motion with independent noise (sigma_q = 1e-3 rad, no velocities, noise
// level estimated), one fit each: the sample standard deviation of each estimate must match the
// mean reported standard error within 30 % (with 40 fits the sample deviation itself scatters by
// ~11 %), and the mean estimate must sit within 4 standard errors of the mean of the truth.
// Labelled "slow" (dozens of fits): `ctest -LE slow` skips it.
#include "fixtures.hpp"

#include "armopt/identification/estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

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
  for (int f = 0; f < fits; ++f) {
    ai::Log log = clean;
    for (int k = 0; k < log.samples(); ++k)
      for (int i = 0; i < 3; ++i) log.q(k, i) += normal(rng);
    const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
    ASSERT_TRUE(r.converged) << "fit " << f << ": " << r.termination;
    estimates.row(f) = r.estimate.transpose();
    stds.row(f) = r.std.transpose();
    seconds += r.solve_seconds;
  }
  RecordProperty("mean_fit_seconds", std::to_string(seconds / fits));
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
