// `armopt linearize` end to end: the JSON shape, the derivative methods agreeing, the structure
// physics gives A and B, the RK4 step's Jacobians against I + h A to O(h^2), and bad input refused
// with one stderr line.
#include "cli_helpers.hpp"

#include <Eigen/Cholesky>

#include <cmath>
#include <string>

namespace {

using namespace armopt::cli_test;

const std::string kX = "0.3,-0.5,0.8,0.5,-1,0.5";
const std::string kU = "1,-2,0.5";

struct AB {
  Eigen::MatrixXd A, B;
};

class CliLinearize : public CliTest {
 protected:
  AB linearize(const std::string& extra, const std::string& x = kX, const std::string& u = kU) const {
    const auto r = run(args({"linearize", "--model", defaultModel(), "--x", x, "--u", u, "--json"}) + " " + extra);
    expectSuccess(r);
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.size(), 2u) << r.out;  // {"A": .., "B": ..}
    return {jsonMatrix(j.at("A")), jsonMatrix(j.at("B"))};
  }
};

TEST_F(CliLinearize, JsonHasTheDocumentedShapeAndStructure) {
  for (const std::string method : {"central", "jet"}) {
    const AB ab = linearize(args({"--method", method}));
    ASSERT_EQ(ab.A.rows(), 6);
    ASSERT_EQ(ab.A.cols(), 6);
    ASSERT_EQ(ab.B.rows(), 6);
    ASSERT_EQ(ab.B.cols(), 3);
    // xdot = (qd, qdd): the top rows are [0 I] and 0 (exactly with Jets; central differences of
    // qd carry the rounding eps/h ~ 1e-11 of the method).
    const double tol = method == "jet" ? 0.0 : 1e-10;
    expectNear(ab.A.topLeftCorner(3, 3), Eigen::Matrix3d::Zero(), tol, method + " dqd/dq");
    expectNear(ab.A.topRightCorner(3, 3), Eigen::Matrix3d::Identity(), tol, method + " dqd/dqd");
    expectNear(ab.B.topRows(3), Eigen::Matrix3d::Zero(), tol, method + " dqd/du");
    EXPECT_GT(ab.A.bottomRows(3).cwiseAbs().maxCoeff(), 1.0);
  }
}

TEST_F(CliLinearize, CentralAndJetAgree) {
  const AB central = linearize("");  // the default
  const AB explicit_central = linearize(args({"--method", "central"}));
  const AB jet = linearize(args({"--method", "jet"}));
  const AB forward = linearize(args({"--method", "forward"}));
  const AB direct = linearize(args({"--method", "jet-direct"}));
  EXPECT_EQ(central.A, explicit_central.A);
  EXPECT_EQ(central.B, explicit_central.B);
  const double a = jet.A.cwiseAbs().maxCoeff(), b = jet.B.cwiseAbs().maxCoeff();
  expectNear(central.A / a, jet.A / a, 1e-7, "A central vs jet");
  expectNear(central.B / b, jet.B / b, 1e-7, "B central vs jet");
  expectNear(forward.A / a, jet.A / a, 1e-5, "A forward vs jet");
  expectNear(forward.B / b, jet.B / b, 1e-5, "B forward vs jet");
  expectNear(direct.A / a, jet.A / a, 1e-12, "A jet-direct vs jet");
  expectNear(direct.B / b, jet.B / b, 1e-12, "B jet-direct vs jet");
}

// Physics the matrices must show: dqdd/du = M^-1 is symmetric positive definite, and at qd = 0
// (velocity products vanish to first order) dqdd/dqd = -k M^-1 with the model's friction k = 0.2.
TEST_F(CliLinearize, InputMatrixIsTheInverseInertiaAndFrictionDampsIt) {
  const AB ab = linearize(args({"--method", "jet"}), "0.3,-0.5,0.8,0,0,0");
  const Eigen::Matrix3d Minv = ab.B.bottomRows(3);
  expectNear(Minv, Minv.transpose(), 1e-12 * Minv.cwiseAbs().maxCoeff(), "M^-1 symmetric");
  // Positive definite: its Cholesky factor exists.
  EXPECT_EQ(Eigen::LLT<Eigen::Matrix3d>(Minv).info(), Eigen::Success);
  expectNear(ab.A.bottomRightCorner(3, 3), -0.2 * Minv, 1e-12 * Minv.cwiseAbs().maxCoeff(), "dqdd/dqd at rest");
}

// With --dt: the Jacobians of one RK4 step, Phi_x = I + h A + O(h^2) and Phi_u = h B + O(h^2);
// the O(h^2) remainder shrinks 100-fold when h shrinks 10-fold.
TEST_F(CliLinearize, StepJacobiansAreIPlusHAToSecondOrder) {
  const AB c = linearize(args({"--method", "jet"}));
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(6, 6);
  double ex[2], eu[2];
  const double hs[2] = {1e-2, 1e-3};
  for (int k = 0; k < 2; ++k) {
    const double h = hs[k];
    const AB s = linearize(args({"--method", "jet", "--dt", ::armopt::core::formatNumber(h)}));
    ASSERT_EQ(s.A.rows(), 6);
    ASSERT_EQ(s.B.cols(), 3);
    ex[k] = (s.A - I - h * c.A).cwiseAbs().maxCoeff();
    eu[k] = (s.B - h * c.B).cwiseAbs().maxCoeff();
    const double a2 = (c.A * c.A).cwiseAbs().maxCoeff(), ab = (c.A * c.B).cwiseAbs().maxCoeff();
    EXPECT_LT(ex[k], 2 * h * h * a2) << "h = " << h;
    EXPECT_LT(eu[k], 2 * h * h * ab) << "h = " << h;
    EXPECT_GT(ex[k], 0.0);
    // The two exact routes agree (Jets through RNEA + the RK4 chain rule, and Jets pushed
    // through the stages themselves), and central differences of the step agree with them.
    const AB sd = linearize(args({"--method", "jet-direct", "--dt", ::armopt::core::formatNumber(h)}));
    expectNear(s.A, sd.A, 1e-12, "Phi_x jet vs jet-direct");
    expectNear(s.B, sd.B, 1e-12, "Phi_u jet vs jet-direct");
    const AB sc = linearize(args({"--dt", ::armopt::core::formatNumber(h)}));
    expectNear(sc.A, s.A, 1e-7 * s.A.cwiseAbs().maxCoeff(), "Phi_x central vs jet");
    expectNear(sc.B, s.B, 1e-7 * s.A.cwiseAbs().maxCoeff(), "Phi_u central vs jet");
  }
  EXPECT_NEAR(ex[0] / ex[1], 100.0, 30.0);
  EXPECT_NEAR(eu[0] / eu[1], 100.0, 30.0);
}

TEST_F(CliLinearize, PrintsReadableMatricesWithoutJson) {
  const auto r = run(args({"linearize", "--model", defaultModel(), "--x", kX, "--u", kU}));
  expectSuccess(r);
  for (const char* s : {"A = df/dx (6 x 6)", "B = df/du (6 x 3)", "central"})
    EXPECT_NE(r.out.find(s), std::string::npos) << r.out;
  EXPECT_GE(lines(r.out).size(), 14u) << r.out;
  const auto d = run(args({"linearize", "--model", defaultModel(), "--x", kX, "--u", kU, "--dt", "0.01"}));
  expectSuccess(d);
  for (const char* s : {"RK4", "dPhi/dx", "dPhi/du"}) EXPECT_NE(d.out.find(s), std::string::npos) << d.out;
}

// ---- failures ----

class CliLinearizeFailure : public CliTest {
 protected:
  void expectRefused(const std::string& extra, std::initializer_list<std::string> parts, const std::string& x = kX,
                     const std::string& u = kU, const std::string& model = "") {
    const auto before = files();
    const auto r = run(args({"linearize", "--model", model.empty() ? defaultModel() : model, "--x", x, "--u", u}) +
                       " " + extra);
    expectFailure(r, "armopt linearize: ", parts, before);
  }
};

TEST_F(CliLinearizeFailure, UnknownMethod) {
  expectRefused(args({"--method", "secant"}), {"--method", "secant", "central"});
}

TEST_F(CliLinearizeFailure, WrongLengths) {
  expectRefused("", {"--x", "expected 6", "got 3"}, "0,0,0");
  expectRefused("", {"--u", "expected 3", "got 4"}, kX, "1,2,3,4");
}

TEST_F(CliLinearizeFailure, NotNumbers) {
  expectRefused("", {"--x", "'q'"}, "0,q,0,0,0,0");
  expectRefused("", {"--u", "inf"}, kX, "1,inf,0");
  expectRefused(args({"--dt", "abc"}), {"--dt", "abc"});
}

TEST_F(CliLinearizeFailure, NonPositiveStep) {
  expectRefused(args({"--dt", "0"}), {"--dt"});
  expectRefused(args({"--dt", "-0.01"}), {"--dt", "-0.01"});
}

TEST_F(CliLinearizeFailure, BadModel) {
  expectRefused("", {"gone.json"}, kX, kU, "gone.json");
  writeFile(path("broken.json"), "[1, 2");
  expectRefused("", {"broken.json", "JSON"}, kX, kU, "broken.json");
  std::string text = readFile(defaultModel());
  text.replace(text.find("\"gravity\""), 9, "\"gravty\"");
  writeFile(path("typo.json"), text);
  expectRefused("", {"typo.json", "gravty"}, kX, kU, "typo.json");
}

TEST_F(CliLinearizeFailure, MissingRequiredOption) {
  const auto before = files();
  expectFailure(run(args({"linearize", "--model", defaultModel(), "--x", kX})), "armopt linearize: ",
                {"--u", "required"}, before);
}

TEST_F(CliLinearize, HelpMentionsEveryOption) {
  const auto r = run(args({"linearize", "--help"}));
  expectSuccess(r);
  for (const char* o : {"--model", "--x", "--u", "--dt", "--method", "--json", "central", "forward", "jet", "RK4"})
    EXPECT_NE(r.out.find(o), std::string::npos) << "armopt linearize --help does not mention " << o << ":\n" << r.out;
}

}  // namespace
