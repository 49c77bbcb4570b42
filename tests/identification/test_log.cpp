// Reading logs (log.hpp) and naming what to fit (parameters.hpp).
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/parameters.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

namespace {

ai::Log parse(const std::string& csv, int joints = 2) {
  std::istringstream in(csv);
  return ai::logFromTable(armopt::core::parseCsv(in, "log.csv"), joints);
}

// Expects `f` to throw std::invalid_argument whose message contains every one of `parts`.
template <class F>
void expectRefused(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "expected the log to be refused";
  } catch (const std::invalid_argument& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

const char* kGood =
    "t,q1,q2,u1,u2\n"
    "0,0.1,0.2,1,2\n"
    "0.01,0.11,0.21,1.5,2.5\n"
    "0.03,0.12,0.22,1.7,2.7\n";

}  // namespace

TEST(Log, ReadsColumnsByNameWithoutVelocities) {
  const ai::Log log = parse(kGood);
  EXPECT_EQ(log.samples(), 3);
  EXPECT_EQ(log.joints(), 2);
  EXPECT_FALSE(log.hasVelocities());
  EXPECT_EQ(log.qd.cols(), 0);
  EXPECT_DOUBLE_EQ(log.t[2], 0.03);  // uneven sample times are fine
  EXPECT_DOUBLE_EQ(log.q(1, 1), 0.21);
  EXPECT_DOUBLE_EQ(log.u(2, 0), 1.7);
  EXPECT_EQ(log.lineOf(0), 2);
  EXPECT_DOUBLE_EQ(log.duration(), 0.03);
}

TEST(Log, ReadsVelocitiesInAnyOrderAndIgnoresUnknownColumns) {
  const ai::Log log = parse(
      "u2,qd2,note,q2,t,qd1,u1,q1\n"
      "2,0.4,7,0.2,0,0.3,1,0.1\n"
      "3,0.5,8,0.25,0.5,0.35,1.5,0.15\n");
  ASSERT_TRUE(log.hasVelocities());
  EXPECT_DOUBLE_EQ(log.qd(0, 0), 0.3);
  EXPECT_DOUBLE_EQ(log.qd(1, 1), 0.5);
  EXPECT_DOUBLE_EQ(log.q(1, 0), 0.15);
  EXPECT_DOUBLE_EQ(log.u(1, 1), 3.0);
}

TEST(Log, RefusesBadTablesWithTheLine) {
  // Ragged row, a non-number, NaN, Inf: the parser names the file and the line.
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.1,0,0,0\n"); }, {"log.csv:3", "4 fields"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.1,0,abc,0,0\n"); }, {"log.csv:3", "q2", "not a number"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.1,0,0,nan,0\n"); }, {"log.csv:3", "u1", "not finite"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.1,0,0,0,-inf\n"); }, {"log.csv:3", "u2", "not finite"});
  // Times that do not increase.
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.1,0,0,0,0\n0.1,0,0,0,0\n"); }, {"log.csv:4", "'t' does not increase"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n0.2,0,0,0,0\n0.1,0,0,0,0\n"); }, {"log.csv:4"});
}

// docs/formats.md, Limits: a log spans at most 1e5 s (issue 10: times 0, 1e300, 2e300, ...
// crashed Ceres' covariance; steps of 1e10 s never ended).
TEST(Log, SpanLimitAtItsBoundary) {
  EXPECT_NO_THROW(parse("t,q1,q2,u1,u2\n-50000,0,0,0,0\n50000,0,0,0,0\n"));
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n100000.00000000001,0,0,0,0\n"); },
                {"log.csv:3", "spans 100000.00000000001 s", "1e5 s"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n1e300,0,0,0,0\n2e300,0,0,0,0\n"); }, {"log.csv:4", "1e5 s"});
}

TEST(Log, RefusesMissingAndForeignColumns) {
  expectRefused([] { parse("q1,q2,u1,u2\n0,0,0,0\n1,0,0,0\n"); }, {"missing column 't'"});
  expectRefused([] { parse("t,q1,u1,u2\n0,0,0,0\n1,0,0,0\n"); }, {"missing column 'q2'"});
  expectRefused([] { parse("t,q1,q2,u1\n0,0,0,0\n1,0,0,0\n"); }, {"missing column 'u2'"});
  expectRefused([] { parse("t,q1,q2,qd1,u1,u2\n0,0,0,0,0,0\n1,0,0,0,0,0\n"); }, {"missing column 'qd2'", "all"});
  expectRefused([] { parse("t,q1,q2,q3,u1,u2\n0,0,0,0,0,0\n1,0,0,0,0,0\n"); }, {"'q3'", "another arm"});
  expectRefused([] { parse("t,q1,q2,u1,u2\n0,0,0,0,0\n"); }, {"at least two rows"});
}

TEST(Log, FileRoundTrip) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("armopt_log_" + std::to_string(::getpid()) + ".csv")).string();
  const ai::Log log = parse(
      "t,q1,q2,qd1,qd2,u1,u2\n0,0.1,0.2,0.3,0.4,1,2\n0.01,0.123456789012345678,0.2,0.3,0.4,1,2\n");
  ai::writeLog(path, log);
  const ai::Log back = ai::readLog(path, 2);
  EXPECT_EQ(back.q, log.q);
  EXPECT_EQ(back.qd, log.qd);
  EXPECT_EQ(back.u, log.u);
  EXPECT_EQ(back.t, log.t);
  EXPECT_EQ(back.source, path);
  std::filesystem::remove(path);
  EXPECT_THROW(ai::readLog(path + ".missing", 2), std::invalid_argument);
}

TEST(FitSpec, ParsesTheCommandLineNames) {
  auto s = ai::FitSpec::parse("friction,densities", 3);
  EXPECT_EQ(s.friction, ai::FrictionFit::Shared);
  EXPECT_EQ(s.densities, (std::vector<bool>{true, true, true}));
  EXPECT_EQ(s.count(3), 4);
  s = ai::FitSpec::parse("density1, density3", 3);
  EXPECT_EQ(s.friction, ai::FrictionFit::None);
  EXPECT_EQ(s.densities, (std::vector<bool>{true, false, true}));
  s = ai::FitSpec::parse("friction:per-joint,density2", 3);
  EXPECT_EQ(s.friction, ai::FrictionFit::PerJoint);
  EXPECT_EQ(s.count(3), 4);
  expectRefused([] { ai::FitSpec::parse("density4", 3); }, {"density4", "links 1..3"});
  expectRefused([] { ai::FitSpec::parse("mass1", 3); }, {"unknown parameter 'mass1'", "friction:per-joint"});
  expectRefused([] { ai::FitSpec::parse("friction,friction:per-joint", 3); }, {"conflicts"});
  expectRefused([] { ai::FitSpec::parse(" , ", 3); }, {"nothing to fit"});
}

TEST(ParameterMap, MapsScaledParametersToTheStepLayout) {
  const ad::Model model = ad::defaultArm();  // densities 2700, one shared k = 0.2
  {
    const ai::ParameterMap map(model, ai::FitSpec::parse("density1,density3,friction", 3));
    EXPECT_EQ(map.names(), (std::vector<std::string>{"density1", "density3", "friction"}));
    EXPECT_FALSE(map.stepFrictionPerJoint());
    EXPECT_EQ(map.np(), 4);
    const Eigen::VectorXd theta = Eigen::Vector3d(1.1, 0.9, 1.75);
    const Eigen::VectorXd p = map.full(theta);
    EXPECT_DOUBLE_EQ(p[0], 2970.0);
    EXPECT_DOUBLE_EQ(p[1], 2700.0);  // not fitted: the model's
    EXPECT_DOUBLE_EQ(p[2], 2430.0);
    EXPECT_DOUBLE_EQ(p[3], 0.35);
    EXPECT_LT((map.physical(theta) - Eigen::Vector3d(2970.0, 2430.0, 0.35)).norm(), 1e-12);
    EXPECT_EQ(map.nominalTheta(), Eigen::Vector3d::Ones());
    const ad::Model fitted = map.apply(theta);
    EXPECT_DOUBLE_EQ(fitted.links[2].density, 2430.0);
    ASSERT_EQ(fitted.friction.size(), 1u);
    EXPECT_DOUBLE_EQ(fitted.friction[0], 0.35);
  }
  {
    const ai::ParameterMap map(model, ai::FitSpec::parse("friction:per-joint", 3));
    EXPECT_TRUE(map.stepFrictionPerJoint());
    EXPECT_EQ(map.np(), 6);
    EXPECT_EQ(map.names(), (std::vector<std::string>{"friction1", "friction2", "friction3"}));
    const Eigen::VectorXd p = map.full(Eigen::Vector3d(1.0, 2.0, 3.0));
    EXPECT_DOUBLE_EQ(p[3], 0.2);
    EXPECT_DOUBLE_EQ(p[5], 0.6);
  }
  {
    // A shared k fitted on a model with one k per joint: one parameter acting on every joint.
    ad::Model per_joint = model;
    per_joint.friction = {0.1, 0.2, 0.3};
    const ai::ParameterMap map(per_joint, ai::FitSpec::parse("friction", 3));
    EXPECT_TRUE(map.stepFrictionPerJoint());
    EXPECT_DOUBLE_EQ(map.modelValues()[0], 0.2);  // the mean, for reference
    const Eigen::VectorXd p = map.full(Eigen::VectorXd::Constant(1, 2.0));
    EXPECT_DOUBLE_EQ(p[3], 0.4);
    EXPECT_DOUBLE_EQ(p[5], 0.4);
  }
}
