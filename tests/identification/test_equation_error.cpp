// The equation-error start (equation_error.hpp): the regressor reproduces the inverse dynamics,
// the smoothing recovers derivatives and noise levels, and the linear fit lands near the truth
// without any guess.
#include "fixtures.hpp"

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/identification/equation_error.hpp"

#include <gtest/gtest.h>

#include <random>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

TEST(EquationError, RegressorTimesParametersIsTheInverseDynamics) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (bool per_joint : {false, true}) {
    ad::Model model = ad::defaultArm();
    model.links[0].density = 2100;
    model.links[1].density = 3100;
    model.links[2].density = 7800;
    model.friction = per_joint ? std::vector<double>{0.1, 0.25, 0.4} : std::vector<double>{0.3};
    ad::Data data(model);
    Eigen::VectorXd p(per_joint ? 6 : 4);
    p.head(3) << 2100, 3100, 7800;
    p.tail(per_joint ? 3 : 1) = Eigen::Map<const Eigen::VectorXd>(model.friction.data(), per_joint ? 3 : 1);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::Vector3d q, qd, qdd;
      for (int i = 0; i < 3; ++i) q[i] = U(rng), qd[i] = U(rng), qdd[i] = 3 * U(rng);
      Eigen::MatrixXd Y;
      ai::regressor(model, per_joint, q, qd, qdd, Y);
      const Eigen::VectorXd tau = ad::inverseDynamics(model, data, q, qd, qdd);
      EXPECT_LE((Y * p - tau).cwiseAbs().maxCoeff(), 1e-10 * std::max(1.0, tau.cwiseAbs().maxCoeff()));
    }
  }
}

TEST(EquationError, SmoothingRecoversDerivativesAndNoise) {
  armopt::test::LogSpec spec;
  spec.duration = 4.0;
  const ai::Log clean = armopt::test::makeLog(spec);
  spec.sigma_q = 1e-3;
  spec.sigma_qd = 1e-2;
  const ai::Log noisy = armopt::test::makeLog(spec);
  const ai::SmoothedLog s = ai::smoothLog(noisy);
  EXPECT_NEAR(s.sigma_q, 1e-3, 1e-4);
  // The velocities have kinks wherever the held torque jumps, which local polynomials do not
  // follow: their noise level comes out high (a provisional weight; the fits re-estimate it).
  EXPECT_GT(s.sigma_qd, 0.9e-2);
  EXPECT_LT(s.sigma_qd, 3e-2);
  // Velocities from the (smoothed) logged qd, close to the truth in the interior.
  const int N = clean.samples();
  const Eigen::MatrixXd err = (s.qd - clean.qd).middleRows(20, N - 40);
  EXPECT_LT(std::sqrt(err.squaredNorm() / err.size()), 0.05);
}

TEST(EquationError, StartsWithinAFewPercentOfTheTruthWithoutAGuess) {
  armopt::test::LogSpec spec;
  const ad::Model nominal = armopt::test::nominalArm();
  const Eigen::Vector4d truth(2970, 2430, 2970, 0.35);
  for (double sigma : {0.0, 1e-3}) {
    spec.sigma_q = sigma;
    spec.velocities = false;
    const ai::Log log = armopt::test::makeLog(spec);
    const ai::ParameterMap map(nominal, ai::FitSpec::all(3));
    const ai::EquationErrorResult r = ai::equationError(map, log, ai::smoothLog(log));
    EXPECT_EQ(r.rank, 4);
    EXPECT_TRUE(r.reset.empty());
    const Eigen::VectorXd rel = (map.physical(r.theta) - truth).cwiseQuotient(truth);
    // Noise-free: the smoothing bias only (~1 %); with noise in the regressor (errors in
    // variables) it is biased by ~10 %, which the output-error fit removes.
    EXPECT_LT(rel.cwiseAbs().maxCoeff(), sigma == 0.0 ? 0.02 : 0.2) << rel.transpose();
  }
}
