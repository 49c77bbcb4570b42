// The estimator (estimator.hpp) on logs of a "true" arm away from the nominal model it is given:
// exact recovery from noise-free logs, standard errors at the Cramer-Rao bound and estimates
// within them on noisy logs, logs with and without velocities, subsets and per-joint friction,
// robust loss, and the identifiability warnings.
#include "fixtures.hpp"

#include "armopt/identification/estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <random>
#include <string>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;
using armopt::test::joined;
using armopt::test::LogSpec;
using armopt::test::mentions;

namespace {

const Eigen::Vector4d kTruth(2970.0, 2430.0, 2970.0, 0.35);  // densities x1.1, x0.9, x1.1; k 0.2 -> 0.35

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

class NoiseFree : public ::testing::TestWithParam<bool> {};

// From the nominal model as the only guess (densities 10 % off, k 0.2 instead of 0.35), a
// noise-free log gives the truth to 1e-6 relative (in fact ~1e-8: the RK4 error left).
TEST_P(NoiseFree, RecoversTheTruth) {
  LogSpec spec;
  spec.velocities = GetParam();
  const ai::Log log = armopt::test::makeLog(spec);
  const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  ASSERT_EQ(r.parameters, (std::vector<std::string>{"density1", "density2", "density3", "friction"}));
  const Eigen::VectorXd rel = (r.estimate - kTruth).cwiseQuotient(kTruth);
  EXPECT_LT(rel.cwiseAbs().maxCoeff(), 1e-6) << rel.transpose();
  EXPECT_LT((r.initial_state - armopt::test::startState()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_TRUE(r.converged) << r.termination;
  // The only warning: the log is noise-free (the residuals are the integration error).
  ASSERT_EQ(r.warnings.size(), 1u) << joined(r.warnings);
  EXPECT_TRUE(mentions(r.warnings, "looks noise-free")) << joined(r.warnings);
  EXPECT_LT(r.rms_residual, 1e-7);
  // The fitted model, for users who go on with it.
  EXPECT_NEAR(r.model.links[1].density, 2430.0, 1e-3);
  EXPECT_NEAR(r.model.friction[0], 0.35, 1e-6);
}
INSTANTIATE_TEST_SUITE_P(WithAndWithoutVelocities, NoiseFree, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "WithQd" : "WithoutQd"; });

class Noisy : public ::testing::TestWithParam<bool> {};

// 10 s at 100 Hz, sigma_q = 1e-3 rad (and 1e-2 rad/s on qd when logged), noise levels not given:
// the reported standard errors are within 1.5x of the Cramer-Rao bound (computed independently,
// with the true noise levels and the initial state unknown) and the estimates within 4 of them.
TEST_P(Noisy, StandardErrorsAtTheCramerRaoBound) {
  LogSpec spec;
  spec.sigma_q = 1e-3;
  spec.sigma_qd = 1e-2;
  spec.seed = 11;
  spec.velocities = GetParam();
  const ai::Log log = armopt::test::makeLog(spec);
  const ai::FitResult r = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  const Eigen::MatrixXd crlb =
      armopt::test::cramerRaoBound(armopt::test::trueArm(), armopt::test::excitingInput(spec.duration, spec.rate), spec);
  for (int j = 0; j < 4; ++j) {
    const double bound = std::sqrt(crlb(j, j));
    RecordProperty(r.parameters[j] + "_std_over_crlb", g(r.std[j] / bound));
    RecordProperty(r.parameters[j] + "_crlb_relative", g(bound / kTruth[j]));
    RecordProperty(r.parameters[j] + "_error_over_std", g((r.estimate[j] - kTruth[j]) / r.std[j]));
    EXPECT_LT(r.std[j], 1.5 * bound) << r.parameters[j];
    EXPECT_GT(r.std[j], bound / 1.5) << r.parameters[j];
    EXPECT_LT(std::abs(r.estimate[j] - kTruth[j]), 4.0 * r.std[j]) << r.parameters[j];
  }
  // The initial state too.
  for (int i = 0; i < 6; ++i) {
    const double bound = std::sqrt(crlb(4 + i, 4 + i));
    EXPECT_LT(r.initial_state_std[i], 1.5 * bound);
    EXPECT_GT(r.initial_state_std[i], bound / 1.5);
    EXPECT_LT(std::abs(r.initial_state[i] - armopt::test::startState()[i]), 4.0 * r.initial_state_std[i]);
  }
  EXPECT_NEAR(r.sigma_q, 1e-3, 5e-5);
  if (spec.velocities) {
    EXPECT_NEAR(r.sigma_qd, 1e-2, 5e-4);
  }
  EXPECT_NEAR(r.rms_residual, 1e-3, 5e-5);
  EXPECT_TRUE(r.converged) << r.termination;
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);
  // The residual diagnostics ran on every channel and found white noise (their warning is silent).
  ASSERT_EQ(r.diagnostics.channels.size(), spec.velocities ? 6u : 3u);
  for (const auto& ch : r.diagnostics.channels) EXPECT_TRUE(ch.tested && ch.white) << ch.channel;
  // With the noise levels estimated the reduced chi-square is 1 by construction; with the true
  // ones given it is a statistic: chi2_nu / nu, nu = m - p, mean 1 and standard deviation
  // sqrt(2 / nu). 4.5 of them bound it (two-sided probability 7e-6, normal approximation).
  ai::EstimatorOptions given;
  given.sigma_q = 1e-3;
  if (spec.velocities) given.sigma_qd = 1e-2;
  const ai::FitResult a = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3), given);
  const double nu = a.residuals - a.unknowns;
  RecordProperty("given_reduced_chi_square", g(a.residual_variance));
  EXPECT_LT(std::abs(a.residual_variance - 1.0), 4.5 * std::sqrt(2.0 / nu)) << a.residual_variance;
  EXPECT_TRUE(a.warnings.empty()) << joined(a.warnings);
  // A noise level given 2x too large or too small: the chi-square test says which way the
  // standard errors are off.
  for (double factor : {2.0, 0.5}) {
    given.sigma_q = factor * 1e-3;
    const ai::FitResult b = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3), given);
    EXPECT_TRUE(mentions(b.warnings, "times --sigma-q (reduced chi-square")) << joined(b.warnings);
    EXPECT_TRUE(mentions(b.warnings, factor > 1.0 ? "are too large" : "are too small")) << joined(b.warnings);
  }
  // The correlation matrix is one: symmetric, unit diagonal.
  ASSERT_EQ(r.correlation.rows(), 4);
  EXPECT_LT((r.correlation - r.correlation.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.correlation.diagonal() - Eigen::Vector4d::Ones()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(r.correlation.cwiseAbs().maxCoeff(), 1.0 + 1e-12);
}
INSTANTIATE_TEST_SUITE_P(WithAndWithoutVelocities, Noisy, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "WithQd" : "WithoutQd"; });

// Given noise levels are the weights and the covariance is not rescaled; a wrong one is reported.
TEST(Estimator, GivenNoiseLevels) {
  LogSpec spec;
  spec.duration = 5.0;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  spec.seed = 5;
  const ai::Log log = armopt::test::makeLog(spec);
  ai::EstimatorOptions o;
  o.sigma_q = 1e-3;
  const ai::FitResult a = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3), o);
  EXPECT_FALSE(a.sigma_q_estimated);
  EXPECT_DOUBLE_EQ(a.sigma_q, 1e-3);
  EXPECT_TRUE(a.warnings.empty()) << joined(a.warnings);
  o.sigma_q = 1e-4;  // 10x too small: the residuals are 10x the claim
  const ai::FitResult b = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3), o);
  EXPECT_TRUE(mentions(b.warnings, "--sigma-q")) << joined(b.warnings);
  EXPECT_NEAR(b.std[0] / a.std[0], 0.1, 0.01);  // the user's sigma is trusted, with a warning
  EXPECT_LT((a.estimate - b.estimate).cwiseQuotient(a.std).cwiseAbs().maxCoeff(), 1e-2);
}

// A subset (the rest stays at the model's values) and one friction coefficient per joint.
TEST(Estimator, SubsetsAndPerJointFriction) {
  LogSpec spec;
  ad::Model truth = armopt::test::trueArm();
  truth.links[1].density = 2700.0;  // density2 is not fitted: the truth has the model's value
  truth.friction = {0.3, 0.35, 0.4};
  const ai::Log log = armopt::test::makeLog(truth, armopt::test::excitingInput(spec.duration, spec.rate), spec);
  const ai::FitResult r =
      ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::parse("density1,density3,friction:per-joint", 3));
  ASSERT_EQ(r.parameters, (std::vector<std::string>{"density1", "density3", "friction1", "friction2", "friction3"}));
  const Eigen::VectorXd expected = (Eigen::VectorXd(5) << 2970, 2970, 0.3, 0.35, 0.4).finished();
  EXPECT_LT((r.estimate - expected).cwiseQuotient(expected).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(r.densities.size(), 3);
  EXPECT_DOUBLE_EQ(r.densities[1], 2700.0);
  EXPECT_TRUE(std::isnan(r.density_std[1]));
  EXPECT_FALSE(r.density_fitted[1]);
  EXPECT_EQ(r.friction.size(), 3);
  EXPECT_TRUE(r.friction_fitted[2]);
  EXPECT_EQ(r.model.friction.size(), 3u);
}

// Outliers: 2 % of the samples have one angle off by 0.1 rad (100 sigma). Squared loss takes them
// for noise: its noise estimate and standard errors balloon (~8x). Huber (with the noise level from
// the median absolute deviation) discounts them: standard errors near the outlier-free ones, and
// estimates within 4 of them of the truth.
TEST(Estimator, HuberLossResistsOutliers) {
  LogSpec spec;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  spec.seed = 3;
  ai::Log log = armopt::test::makeLog(spec);
  const ai::FitResult clean = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  std::mt19937 rng(1);
  for (int k = 0; k < log.samples(); ++k)
    if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.02)
      log.q(k, std::uniform_int_distribution<int>(0, 2)(rng)) += 0.1;
  ai::EstimatorOptions o;
  o.loss = ai::Loss::Huber;
  const ai::FitResult robust = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3), o);
  const ai::FitResult plain = ai::identify(armopt::test::nominalArm(), log, ai::FitSpec::all(3));
  EXPECT_NEAR(robust.sigma_q, 1e-3, 2e-4);  // the MAD sees through the outliers
  EXPECT_GT(plain.sigma_q, 5e-3);           // the RMS does not
  for (int j = 0; j < 4; ++j) {
    EXPECT_LT(std::abs(robust.estimate[j] - kTruth[j]), 4.0 * robust.std[j]) << robust.parameters[j];
    EXPECT_LT(robust.std[j], 1.5 * clean.std[j]) << robust.parameters[j];
    EXPECT_GT(plain.std[j], 3.0 * robust.std[j]) << robust.parameters[j];
  }
}

// The model of a log where joint 1 never moves: links 2 and 3 swing in the plane x = 0 of frame 1
// (a.x = 0), so they exert no torque about joint 1's axis, and u1 = 0: q1 stays 0 and density1
// (link 1's inertia about that axis) leaves no trace in the log.
namespace {
ad::Model planarArm() {
  ad::Model m = armopt::test::trueArm();
  m.links[1].a.x() = 0.0;
  m.links[2].a.x() = 0.0;
  return m;
}
}  // namespace

TEST(Estimator, NamesAParameterTheLogDoesNotExcite) {
  LogSpec spec;
  spec.duration = 6.0;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  Eigen::VectorXd x0 = armopt::test::startState();
  x0[0] = 0.0;
  x0[3] = 0.0;
  const ad::Model truth = planarArm();
  const ai::Log log = armopt::test::makeLog(truth, armopt::test::excitingInput(spec.duration, spec.rate, {0, 1, 1}), spec, x0);
  ASSERT_LT(log.q.col(0).cwiseAbs().maxCoeff(), 5e-3);  // only noise on q1
  ad::Model nominal = truth;
  for (auto& l : nominal.links) l.density = 2700.0;
  nominal.friction = {0.2};
  const ai::FitResult r = ai::identify(nominal, log, ai::FitSpec::all(3));
  ASSERT_EQ(r.parameters[0], "density1");
  EXPECT_FALSE(r.excited[0]);
  EXPECT_TRUE(std::isnan(r.std[0])) << "no confident number for density1";
  EXPECT_TRUE(std::isnan(r.correlation(0, 1)));
  EXPECT_TRUE(mentions(r.warnings, "density1 is not excited")) << joined(r.warnings);
  EXPECT_FALSE(mentions(r.warnings, "density2")) << joined(r.warnings);
  // The others are still determined, with their standard errors.
  for (int j = 1; j < 4; ++j) {
    EXPECT_TRUE(r.excited[j]);
    EXPECT_LT(std::abs(r.estimate[j] - kTruth[j]), 4.0 * r.std[j]) << r.parameters[j];
  }
  // One friction coefficient per joint: friction1 (joint 1 never turns) is not excited either.
  const ai::FitResult pj = ai::identify(nominal, log, ai::FitSpec::parse("densities,friction:per-joint", 3));
  EXPECT_TRUE(mentions(pj.warnings, "density1 is not excited")) << joined(pj.warnings);
  EXPECT_TRUE(mentions(pj.warnings, "friction1 is not excited")) << joined(pj.warnings);
  EXPECT_FALSE(mentions(pj.warnings, "friction2")) << joined(pj.warnings);
}

// The checks themselves, on information matrices built to fail them.
TEST(Identifiability, NamesCollinearPairsAndCombinations) {
  const std::vector<std::string> names{"density1", "density2", "density3", "friction"};
  // Relative information of four parameters, the first two nearly collinear (correlation 0.999).
  Eigen::MatrixXd A(4, 4);
  A << 1, 0.999, 0, 0,  //
      0.999, 1, 0, 0,   //
      0, 0, 1, 0.2,     //
      0, 0, 0.2, 1;
  const Eigen::MatrixXd F = 1e6 * A;
  const Eigen::MatrixXd C = F.inverse();
  const Eigen::VectorXd d = C.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd corr = d.asDiagonal() * C * d.asDiagonal();
  const ai::Identifiability id = ai::checkIdentifiability(names, F, corr);
  EXPECT_TRUE(mentions(id.warnings, "density1 and density2")) << joined(id.warnings);
  EXPECT_FALSE(mentions(id.warnings, "density3")) << joined(id.warnings);
  EXPECT_NEAR(id.min_normalized_eigenvalue, 0.001, 1e-9);
  // Three parameters nearly dependent without any pair beyond 0.99: named by the eigenvalue.
  Eigen::MatrixXd B = Eigen::MatrixXd::Identity(4, 4);
  Eigen::Vector4d v(1, 1, 1, 0);
  v.normalize();
  B -= 0.9995 * v * v.transpose();
  const ai::Identifiability id3 = ai::checkIdentifiability(names, 1e6 * B, Eigen::MatrixXd());
  EXPECT_TRUE(mentions(id3.warnings, "density1, density2 and density3")) << joined(id3.warnings);
  // Every parameter scaled together leaves the motion unchanged (zero torque: M, the gravity
  // torques and k all scale alike), and one of them (density1: joint 1 barely moves) is weakly
  // determined: it has a small share of the normalised eigenvector but moves as much as the others
  // in relative terms, and is named with them.
  {
    const Eigen::Vector4d w = Eigen::Vector4d::Ones().normalized();  // relative null direction
    const Eigen::Matrix4d P = Eigen::Matrix4d::Identity() - w * w.transpose();
    const Eigen::Vector4d a(1e2, 1e6, 2e6, 4e6);
    const Eigen::Matrix4d Fs = P * a.asDiagonal() * P;
    const ai::Identifiability ids = ai::checkIdentifiability(names, Fs, Eigen::MatrixXd());
    EXPECT_TRUE(mentions(ids.warnings, "density1, density2, density3 and friction")) << joined(ids.warnings);
  }
  // A parameter with no information at all.
  Eigen::MatrixXd Z = 1e6 * Eigen::MatrixXd::Identity(4, 4);
  Z(3, 3) = 0.5;  // relative standard error 1/sqrt(0.5) = 141 %
  const ai::Identifiability idz = ai::checkIdentifiability(names, Z, Eigen::MatrixXd());
  EXPECT_FALSE(idz.excited[3]);
  EXPECT_TRUE(mentions(idz.warnings, "friction is not excited")) << joined(idz.warnings);
}

TEST(Estimator, RefusesWhatItCannotFit) {
  LogSpec spec;
  spec.duration = 1.0;
  const ai::Log log = armopt::test::makeLog(spec);
  ad::Model two = armopt::test::nominalArm();
  two.links.pop_back();
  EXPECT_THROW(ai::identify(two, log, ai::FitSpec::all(2)), std::invalid_argument);
  ai::FitSpec nothing = ai::FitSpec::all(3, ai::FrictionFit::None);
  nothing.densities.assign(3, false);
  EXPECT_THROW(ai::identify(armopt::test::nominalArm(), log, nothing), std::invalid_argument);
  ai::Log tiny = log;
  tiny.t.conservativeResize(3);
  tiny.q.conservativeResize(3, 3);
  tiny.u.conservativeResize(3, 3);
  tiny.qd.conservativeResize(3, 3);
  EXPECT_THROW(ai::identify(armopt::test::nominalArm(), tiny, ai::FitSpec::all(3)), std::invalid_argument);
}

// A fast, chaotic log: a light double pendulum whirled by large torques (up to ~50 rad/s). The
// multiple-shooting stage with the default 0.5 s segments is stuck far from the optimum (errors of
// a segment's start grow beyond the fit's basin within it), so it halves its segments until its
// residuals come down to the noise; single shooting over the whole 10 s would amplify any error of
// the start a million-fold and more, so the fit says so instead of printing confident numbers, with
// the multiple-shooting estimates.
TEST(Estimator, ChaoticLogFallsBackToMultipleShootingWithAWarning) {
  auto pendulum = [](double d1, double d2, double k) {
    ad::Model m;
    m.name = "pendulum2";
    m.gravity = 9.81;
    m.friction = {k};
    m.links.resize(2);
    m.links[0].density = d1;
    m.links[0].size = {0.05, 0.40, 0.05};
    m.links[0].axis = {1, 0, 0};
    m.links[0].a = {0, 0, 0};
    m.links[0].b = {0, 0.2, 0};
    m.links[0].pin = m.links[0].a;
    m.links[1].density = d2;
    m.links[1].size = {0.04, 0.30, 0.04};
    m.links[1].axis = {1, 0, 0};
    m.links[1].a = {0.045, 0.2, 0};
    m.links[1].b = {0, 0.15, 0};
    m.links[1].pin = m.links[1].a;
    m.validate();
    return m;
  };
  const ad::Model truth = pendulum(7000, 8200, 0.08), nominal = pendulum(7800, 7800, 0.05);
  const Eigen::VectorXd t = ad::sampleTimes(10.0, 100.0);
  Eigen::MatrixXd u(t.size(), 2);
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    const double s = t[k];
    u(k, 0) = 12.0 * std::sin(2.0 * s + 0.3) + 6.0 * std::sin(5.3 * s + 1.0);
    u(k, 1) = 4.0 * std::sin(3.1 * s) + 2.0 * std::sin(7.7 * s + 0.5);
  }
  LogSpec spec;
  spec.sigma_q = 1e-3;
  spec.velocities = false;
  spec.seed = 3;
  Eigen::VectorXd x0(4);
  x0 << 0.2, -0.5, 0.0, 0.0;
  const ai::Log log = armopt::test::makeLog(truth, ad::Input::zeroOrderHold(t, u), spec, x0);
  ASSERT_GT(log.q.colwise().maxCoeff().maxCoeff() - log.q.colwise().minCoeff().minCoeff(), 20.0) << "not fast";
  const ai::FitResult r = ai::identify(nominal, log, ai::FitSpec::all(2));
  EXPECT_GT(r.segments, 20) << "the segments were halved";
  const Eigen::Vector3d expected(7000, 8200, 0.08);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.estimate[j] / expected[j], 1.0, 0.01) << r.parameters[j];
  if (mentions(r.warnings, "too sensitive to its initial state")) {
    EXPECT_TRUE(r.std.array().isNaN().all()) << "no confident numbers";
    EXPECT_FALSE(r.converged);
  } else {
    // Single shooting did follow the motion: then its standard errors hold.
    for (int j = 0; j < 3; ++j) EXPECT_LT(std::abs(r.estimate[j] - expected[j]), 4.0 * r.std[j]) << r.parameters[j];
  }
}
