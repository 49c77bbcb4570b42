// `armopt lqr` end to end, against a design the test makes on its own: A, B from central
// differences of the dynamics (not the Jets the command uses), S from the other Riccati method
// (Kleinman's Newton iteration for the CARE, Hewer's for the DARE, not the sign function or the
// doubling the command uses), the discretization by an independent series for expm, and the
// eigenvalues of A - B K computed here. Models and poses other than the shipped arm's upright one.
#include "cli_helpers.hpp"

#include "armopt/control/lqr.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/dynamics/step.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace ac = armopt::control;
namespace ad = armopt::dynamics;

// A 2-link arm unlike the shipped one: joint 1 about x, joint 2 about y, other sizes and densities.
const char* kTwoLink = R"({"name": "two", "gravity": 9.81, "friction": [0.3, 0.1], "links": [
  {"density": 1500.0, "size": [0.05, 0.05, 0.6], "axis": [1, 0, 0], "a": [0, 0, 0], "b": [0, 0, 0.3]},
  {"density": 900.0,  "size": [0.04, 0.04, 0.4], "axis": [0, 1, 0], "a": [0, 0, 0.3], "b": [0, 0, 0.2]}]})";

struct Linearization {
  Eigen::MatrixXd A, B;
};

Linearization centralDifferences(const ad::Model& model, const Eigen::VectorXd& x, const Eigen::VectorXd& u) {
  ad::DifferentiableStep step(model, {ad::DerivativeMethod::Central});
  Linearization l{Eigen::MatrixXd(model.nx(), model.nx()), Eigen::MatrixXd(model.nx(), model.nq())};
  Eigen::VectorXd f(model.nx());
  step.jacobian(x, u, f, l.A, l.B);
  return l;
}

// expm by scaling and squaring a Taylor series (a method of its own, not Eigen's Pade).
Eigen::MatrixXd expmTaylor(const Eigen::MatrixXd& M) {
  int squarings = std::max(0, static_cast<int>(std::ceil(std::log2(std::max(M.norm(), 1e-300)))) + 4);
  const Eigen::MatrixXd X = M / std::pow(2.0, squarings);
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(M.rows(), M.cols()), term = E;
  for (int k = 1; k <= 30; ++k) {
    term = term * X / k;
    E += term;
  }
  for (int i = 0; i < squarings; ++i) E = E * E;
  return E;
}

// The eigenvalues of the independent closed loop by the library's sortedEigenvalues (Eigen's
// EigenSolver, sorted by (re, im)): the design under test is K, not the eigenvalue routine, and
// one EigenSolver instantiation fewer keeps this file's compile time down.
using ac::sortedEigenvalues;

double relativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

class CliLqr : public CliTest {
 protected:
  nlohmann::json lqr(const std::string& arguments) const {
    const auto r = run("lqr " + arguments + " --json");
    expectSuccess(r);
    return nlohmann::json::parse(r.out);
  }
  static Eigen::VectorXcd eigenvaluesOf(const nlohmann::json& j) {
    Eigen::VectorXcd e(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) e[i] = {j[i][0].get<double>(), j[i][1].get<double>()};
    return e;
  }
};

// Sampled over poses of both models: continuous design, Newton CARE on differenced A, B.
TEST_F(CliLqr, ContinuousDesignEqualsAnIndependentOne) {
  writeFile(path("two.json"), kTwoLink);
  struct Case {
    std::string model, x, q, r;
  };
  const std::vector<Case> cases = {
      {path("two.json"), "0.4,-0.3,0,0", "10,5,1,2", "0.5,2"},
      {path("two.json"), "3.0,0.2,0,0", "1", "1"},
      {defaultModel(), "0.3,2.8,-0.4,0,0,0", "10,10,10,1,1,1", "1"},
      {defaultModel(), "-1.2,0.5,1.7,0,0,0", "3", "0.2,0.5,1"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.model + " x = " + c.x);
    const nlohmann::json j = lqr(args({"--model", c.model, "--x", c.x, "--q", c.q, "--r", c.r}));
    const ad::Model model = ad::loadModel(c.model);
    const int nx = model.nx(), nu = model.nq();
    const Eigen::VectorXd x = armopt::core::parseNumberList(c.x, "x");
    const Eigen::VectorXd u = ac::holdingTorque(model, x.head(nu));
    const Eigen::VectorXd qd = armopt::core::parseNumberList(c.q, "q"), rd = armopt::core::parseNumberList(c.r, "r");
    const Eigen::MatrixXd Q = (qd.size() == 1 ? Eigen::VectorXd::Constant(nx, qd[0]) : qd).asDiagonal();
    const Eigen::MatrixXd R = (rd.size() == 1 ? Eigen::VectorXd::Constant(nu, rd[0]) : rd).asDiagonal();
    const Linearization l = centralDifferences(model, x, u);
    ac::CareOptions newton;
    newton.method = ac::CareMethod::Newton;
    const Eigen::MatrixXd S = ac::continuousAlgebraicRiccatiEquation(l.A, l.B, Q, R, newton).S;
    const Eigen::MatrixXd K = R.llt().solve(l.B.transpose() * S);
    // Central differences carry ~1e-10 relative error into A, B; the design inherits it times the
    // Riccati condition, far inside the bar's 1e-6.
    EXPECT_LT(relativeDifference(jsonMatrix(j.at("K")), K), 1e-6);
    EXPECT_LT(relativeDifference(jsonMatrix(j.at("S")), S), 1e-6);
    const Eigen::VectorXcd e = sortedEigenvalues(l.A - l.B * K), ej = eigenvaluesOf(j.at("closed_loop_eigenvalues"));
    ASSERT_EQ(ej.size(), nx);
    EXPECT_LT((ej - e).norm() / e.norm(), 1e-6);
    for (Eigen::Index i = 0; i < ej.size(); ++i) EXPECT_LT(ej[i].real(), 0.0);
    EXPECT_TRUE(j.at("dt").is_null());
    for (int i = 0; i < nu; ++i) EXPECT_NEAR(j.at("u")[i].get<double>(), u[i], 1e-12 * std::max(1.0, std::abs(u[i])));
    EXPECT_LT(j.at("riccati_residual").get<double>(), 1e-10);
    EXPECT_FALSE(j.contains("roa"));
  }
}

TEST_F(CliLqr, DiscreteDesignEqualsAnIndependentOne) {
  writeFile(path("two.json"), kTwoLink);
  for (const double h : {0.01, 0.05}) {
    SCOPED_TRACE("dt = " + std::to_string(h));
    const nlohmann::json j = lqr(args({"--model", path("two.json"), "--x", "2.5,-0.4,0,0", "--dt",
                                       armopt::core::formatNumber(h), "--q", "4,4,1,1", "--r", "0.1"}));
    const ad::Model model = ad::loadModel(path("two.json"));
    const Eigen::VectorXd x = (Eigen::VectorXd(4) << 2.5, -0.4, 0, 0).finished();
    const Linearization l = centralDifferences(model, x, ac::holdingTorque(model, x.head(2)));
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(6, 6);
    M.topLeftCorner(4, 4) = l.A * h;
    M.topRightCorner(4, 2) = l.B * h;
    const Eigen::MatrixXd E = expmTaylor(M);
    const Eigen::MatrixXd Ad = E.topLeftCorner(4, 4), Bd = E.topRightCorner(4, 2);
    const Eigen::MatrixXd Q = Eigen::Vector4d(4, 4, 1, 1).asDiagonal(), R = 0.1 * Eigen::Matrix2d::Identity();
    ac::DareOptions newton;
    newton.method = ac::DareMethod::Newton;
    const Eigen::MatrixXd S = ac::discreteAlgebraicRiccatiEquation(Ad, Bd, Q, R, newton).S;
    const Eigen::MatrixXd K = (R + Bd.transpose() * S * Bd).llt().solve(Bd.transpose() * S * Ad);
    EXPECT_LT(relativeDifference(jsonMatrix(j.at("K")), K), 1e-6);
    EXPECT_LT(relativeDifference(jsonMatrix(j.at("S")), S), 1e-6);
    const Eigen::VectorXcd e = sortedEigenvalues(Ad - Bd * K), ej = eigenvaluesOf(j.at("closed_loop_eigenvalues"));
    EXPECT_LT((ej - e).norm() / e.norm(), 1e-6);
    for (Eigen::Index i = 0; i < ej.size(); ++i) EXPECT_LT(std::abs(ej[i]), 1.0);  // z-plane
    EXPECT_DOUBLE_EQ(j.at("dt").get<double>(), h);
  }
}

TEST_F(CliLqr, RegionOfAttractionIsReportedAndIndependentOfThreads) {
  const std::string common = args({"--model", defaultModel(), "--x", "0,1.5707963267948966,0,0,0,0", "--q",
                                   "10,10,10,1,1,1", "--bounds-u", "-10:10,-10:10,-10:10", "--roa", "12", "--seed", "7"});
  const nlohmann::json one = lqr(common + " --threads 1");
  const nlohmann::json two = lqr(common + " --threads 2");
  ASSERT_TRUE(one.contains("roa"));
  const nlohmann::json& roa = one.at("roa");
  for (const char* key : {"radius", "samples", "fraction", "horizon_s", "seed"}) EXPECT_TRUE(roa.contains(key)) << key;
  EXPECT_EQ(roa.at("samples").get<int>(), 12);
  EXPECT_EQ(roa.at("seed").get<int>(), 7);
  EXPECT_GT(roa.at("radius").get<double>(), 0.0);
  EXPECT_LE(roa.at("radius").get<double>(), M_PI);
  EXPECT_GE(roa.at("fraction").get<double>(), 0.95);
  EXPECT_EQ(one.at("roa"), two.at("roa"));
  // The text report says what the estimate is.
  const auto text = run("lqr " + common);
  expectSuccess(text);
  EXPECT_NE(text.out.find("region of attraction (sampled estimate, not a certificate)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("closed-loop eigenvalues (s-plane)"), std::string::npos);
}

TEST_F(CliLqr, RefusesBadInputWithOneLine) {
  const auto before = files();
  const std::string m = defaultModel();
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0.1,0,0"})), "armopt lqr: ", {"qd1", "at rest"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0"})), "armopt lqr: ", {"--x", "expected 6"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0,0,0", "--q", "1,2"})), "armopt lqr: ",
                {"Q diagonal", "expected 6"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0,0,0", "--r", "1,0,1"})), "armopt lqr: ",
                {"R diagonal", "> 0"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,1.2,0,0,0,0", "--bounds-u", "5", "--roa", "4"})),
                "armopt lqr: ", {"not strictly inside its bounds", "widen"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0,0,0", "--bounds-u", "1:2:3"})), "armopt lqr: ",
                {"--bounds-u"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0,0,0", "--u", "0,0,0"})), "armopt lqr: ",
                {"does not hold the arm", "holding torque"}, before);
  expectFailure(run(args({"lqr", "--model", m, "--x", "0,0,0,0,0,0", "--dt", "-1"})), "armopt lqr: ", {"--dt"},
                before);
}

}  // namespace
