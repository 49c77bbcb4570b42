// Excitation design (excite.hpp): the designed torques respect the torque bounds exactly and the
// velocity limits in a simulation by DOPRI5, they beat the plain sum-of-sines input of the same
// bounds on the criterion, and the predicted standard errors are what the estimator then reports
// on a log recorded with them.
#include "fixtures.hpp"

#include "armopt/identification/estimator.hpp"
#include "armopt/identification/excite.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

namespace {

ai::ExcitationOptions smallDesign() {
  ai::ExcitationOptions o;
  o.duration = 4.0;
  o.rate = 50.0;
  o.harmonics = 2;
  o.starts = 2;
  o.max_evaluations = 40;
  o.bounds_u.resize(3, 2);
  o.bounds_u << -20, 20, -15, 25, -8, 8;  // joint 2 offset: not necessarily symmetric
  o.bounds_qd.resize(3, 2);
  o.bounds_qd << -6, 6, -6, 6, -6, 6;
  return o;
}

}  // namespace

TEST(Excite, RestStateHangs) {
  const Eigen::VectorXd x = ai::restState(ad::defaultArm());
  ASSERT_EQ(x.size(), 6);
  EXPECT_NEAR(x[0], 0.0, 1e-9);  // joint 1's axis is vertical: gravity does not turn it
  EXPECT_NEAR(x[1], -std::numbers::pi / 2, 1e-6);
  EXPECT_NEAR(x[2], 0.0, 1e-6);
  EXPECT_TRUE(x.tail(3).isZero(0.0));
}

TEST(Excite, DesignBeatsSumOfSinesWithinTheLimits) {
  const ad::Model model = ad::defaultArm();
  const ai::ExcitationOptions o = smallDesign();
  const ai::ExcitationResult r = ai::designExcitation(model, o);
  ASSERT_TRUE(r.feasible);
  ASSERT_EQ(r.u.rows(), 201);
  ASSERT_EQ(r.u.cols(), 3);
  EXPECT_EQ(r.parameters, (std::vector<std::string>{"density1", "density2", "density3", "friction"}));
  // Torque bounds hold by construction.
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(r.u.col(i).minCoeff(), o.bounds_u(i, 0) - 1e-12);
    EXPECT_LE(r.u.col(i).maxCoeff(), o.bounds_u(i, 1) + 1e-12);
  }
  // Velocity limits hold in an independent simulation (DOPRI5, rtol 1e-10) of the held torques.
  const auto sim = ad::simulate(model, ai::restState(model), ad::Input::zeroOrderHold(r.t, r.u), o.duration, o.rate);
  EXPECT_LE(sim.qd.cwiseAbs().maxCoeff(), 6.0 * 1.001);
  EXPECT_LE(r.max_velocity_ratio, 1.0);
  // A real improvement over the plain input of the same bounds: the optimum of a search that
  // starts from it.
  EXPECT_LT(r.log_det, r.baseline_log_det - 0.5);
  EXPECT_GT(r.evaluations, 40);
  EXPECT_EQ(r.starts, 2);
  // Deterministic for a seed.
  const ai::ExcitationResult again = ai::designExcitation(model, o);
  EXPECT_EQ(again.u, r.u);
}

// The prediction is the estimator's own error bar: record a noisy log of the truth under the
// designed input, fit it, and compare.
TEST(Excite, PredictedStandardErrorsMatchTheFit) {
  const ad::Model nominal = ad::defaultArm();
  ai::ExcitationOptions o = smallDesign();
  o.starts = 1;
  o.max_evaluations = 20;
  const ai::ExcitationResult r = ai::designExcitation(nominal, o);
  ASSERT_TRUE(r.feasible);
  armopt::test::LogSpec spec;
  spec.duration = o.duration;
  spec.rate = o.rate;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  spec.seed = 4;
  // The truth near the model (the prediction is made at the model's values).
  ad::Model truth = nominal;
  truth.links[1].density *= 1.02;
  const ai::Log log = armopt::test::makeLog(truth, ad::Input::zeroOrderHold(r.t, r.u), spec, ai::restState(nominal));
  const ai::FitResult fit = ai::identify(nominal, log, ai::FitSpec::all(3));
  for (int j = 0; j < 4; ++j) {
    EXPECT_LT(fit.std[j], 1.5 * r.predicted_std[j]) << r.parameters[j];
    EXPECT_GT(fit.std[j], r.predicted_std[j] / 1.5) << r.parameters[j];
  }
}

TEST(Excite, RefusesBadOptions) {
  ai::ExcitationOptions o = smallDesign();
  o.bounds_u.resize(2, 2);
  EXPECT_THROW(ai::designExcitation(ad::defaultArm(), o), std::invalid_argument);
  o = smallDesign();
  o.bounds_qd(1, 1) = -7.0;
  EXPECT_THROW(ai::designExcitation(ad::defaultArm(), o), std::invalid_argument);
  o = smallDesign();
  o.harmonics = 0;
  EXPECT_THROW(ai::designExcitation(ad::defaultArm(), o), std::invalid_argument);
  o = smallDesign();
  o.max_seconds = -1.0;
  EXPECT_THROW(ai::designExcitation(ad::defaultArm(), o), std::invalid_argument);
  EXPECT_THROW(ai::excitationCriterionFromString("e"), std::invalid_argument);
  EXPECT_EQ(ai::excitationCriterionFromString("a"), ai::ExcitationCriterion::Trace);
  EXPECT_EQ(ai::excitationCriterionFromString("d"), ai::ExcitationCriterion::LogDet);
}

// The A-optimal criterion and the time budget: a design that beats the baseline on the sum of the
// relative variances, and a budget that ends the search early (after its first start).
TEST(Excite, TraceCriterionAndTimeBudget) {
  const ad::Model model = ad::defaultArm();
  ai::ExcitationOptions o = smallDesign();
  o.criterion = ai::ExcitationCriterion::Trace;
  const ai::ExcitationResult r = ai::designExcitation(model, o);
  ASSERT_TRUE(r.feasible);
  const Eigen::VectorXd rel = r.predicted_std.cwiseQuotient(r.model_value);
  const Eigen::VectorXd base = r.baseline_std.cwiseQuotient(r.model_value);
  EXPECT_LT(rel.squaredNorm(), base.squaredNorm());
  EXPECT_LE(r.max_velocity_ratio, 1.0);
  o.starts = 50;
  o.max_seconds = 1e-3;
  const ai::ExcitationResult quick = ai::designExcitation(model, o);
  EXPECT_LT(quick.starts, 50);
  EXPECT_TRUE(quick.feasible);
}

// README ("armopt excite"): for the default arm, `armopt excite --model examples/models/arm3.json
// --duration 10 --rate 100` (defaults: 3 harmonics, +-10 N m, +-2 pi rad/s, sigma_q 1e-3 rad,
// angles only, seed 0) predicts 0.424, 0.296, 0.718 and 0.437 times the sum-of-sines input's
// standard errors (density1..3, friction). Its first start, from the sum-of-sines input, is the
// winning one, so one start gives that very design at a quarter of the cost (~4-7 s of CPU); the
// slow test below checks that the four starts pick it. The design is deterministic for a seed
// (no time budget), so the figures are asserted to the digits the command prints.
namespace {

ai::ExcitationResult readmeDesign(int starts) {
  ai::ExcitationOptions o;
  o.duration = 10.0;
  o.rate = 100.0;
  o.starts = starts;
  return ai::designExcitation(ad::loadModel(ARMOPT_SOURCE_DIR "/examples/models/arm3.json"), o);
}

void expectReadmeRatios(const ai::ExcitationResult& r) {
  ASSERT_TRUE(r.feasible);
  ASSERT_EQ(r.predicted_std.size(), 4);
  const double readme[4] = {0.424, 0.296, 0.718, 0.437};
  for (int j = 0; j < 4; ++j) {
    const double ratio = r.predicted_std[j] / r.baseline_std[j];
    std::printf("%s: predicted std %.4g of the sum of sines'\n", r.parameters[j].c_str(), ratio);
    EXPECT_NEAR(ratio, readme[j], 0.0005) << r.parameters[j];
  }
  EXPECT_NEAR(r.log_det, -83.5, 0.05);              // printed %.4g
  EXPECT_NEAR(r.baseline_log_det, -76.71, 0.005);  // the same
  EXPECT_LE(r.max_velocity_ratio, 1.0);
}

}  // namespace

TEST(Excite, ReadmeDesignFromTheSumOfSinesStart) {
  const ai::ExcitationResult r = readmeDesign(1);
  std::printf("one start: %d evaluations, %.3f s\n", r.evaluations, r.solve_seconds);
  expectReadmeRatios(r);
}

// The default design itself (four starts, ~15-30 s of CPU: labelled slow).
TEST(SlowExcite, ReadmeDefaultDesignIsItsFirstStart) {
  const ai::ExcitationResult all = readmeDesign(ai::ExcitationOptions{}.starts);
  std::printf("%d starts: %d evaluations, %.3f s\n", all.starts, all.evaluations, all.solve_seconds);
  EXPECT_EQ(all.starts, 4);
  expectReadmeRatios(all);
  EXPECT_EQ(all.u, readmeDesign(1).u);
}
