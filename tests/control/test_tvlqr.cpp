// The TVLQR design: on a linear time-invariant system it is the discrete finite-horizon LQR
// (checked against the batch least-squares solution of the same problem, which shares none of the
// recursion's algebra); along SU-1 the period-mean feed-forward follows the plan far better than
// the sampled one; the gains export to CSV and JSON; bad inputs are refused.
#include "armopt/control/controller.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/core/io.hpp"

#include "control/helpers.hpp"
#include "control/linear_system.hpp"
#include "control/su1.hpp"

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

namespace {

using namespace armopt::control;
namespace oc = armopt::optimal_control;

// min sum_(k<m) x'Qx + u'Ru + x_m'Qf x_m over the stacked controls U for x_(k+1) = A x + B u:
// X = P x0 + G U, U* = -(G'W G + Rb)^-1 G'W P x0. Returns the first gain (first nu rows of the
// map x0 -> -U*) and the optimal cost matrix S_0.
struct Batch {
  Eigen::MatrixXd K0, S0;
};
Batch batchLqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
               const Eigen::MatrixXd& Qf, int m) {
  const int nx = static_cast<int>(A.rows()), nu = static_cast<int>(B.cols());
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nx * (m + 1), nx), G = Eigen::MatrixXd::Zero(nx * (m + 1), nu * m);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(nx * (m + 1), nx * (m + 1)), Rb = Eigen::MatrixXd::Zero(nu * m, nu * m);
  P.topRows(nx).setIdentity();
  for (int k = 1; k <= m; ++k) {
    P.middleRows(nx * k, nx) = A * P.middleRows(nx * (k - 1), nx);
    G.middleRows(nx * k, nx) = A * G.middleRows(nx * (k - 1), nx);
    G.block(nx * k, nu * (k - 1), nx, nu) = B;
  }
  for (int k = 0; k < m; ++k) {
    W.block(nx * k, nx * k, nx, nx) = Q;
    Rb.block(nu * k, nu * k, nu, nu) = R;
  }
  W.block(nx * m, nx * m, nx, nx) = Qf;
  const Eigen::MatrixXd H = G.transpose() * W * G + Rb;
  const Eigen::MatrixXd F = H.ldlt().solve(G.transpose() * W * P);  // U* = -F x0
  Batch b;
  b.K0 = F.topRows(nu);
  b.S0 = P.transpose() * W * P - P.transpose() * W * G * F;
  return b;
}

TEST(Tvlqr, LinearTimeInvariantSystemIsTheFiniteHorizonLqr) {
  std::mt19937 rng(3);
  const int nx = 4, nu = 2;
  const Eigen::MatrixXd A = 0.7 * test::gaussian(nx, nx, rng), B = test::gaussian(nx, nu, rng);
  auto sys = std::make_shared<const test::LinearSystem>(A, B);
  oc::Problem problem;
  problem.initial_state = Eigen::VectorXd::Zero(nx);
  problem.duration = 0.5;
  auto tr = std::make_shared<const oc::HermiteSimpsonCollocation>(*sys, problem, oc::Mesh(7));
  // Any solution will do: a linear system's Jacobians do not depend on the reference.
  const Eigen::VectorXd z = test::gaussian(tr->numVariables(), 1, rng);
  const TrackingReference ref(sys, tr, z, Eigen::VectorXd::Zero(nu));
  ASSERT_EQ(ref.ticks(), 50);
  const Eigen::MatrixXd G = test::gaussian(nx, nx, rng);
  const Eigen::MatrixXd Q = G * G.transpose() + Eigen::MatrixXd::Identity(nx, nx);
  const Eigen::MatrixXd R = (Eigen::VectorXd(2) << 0.5, 2.0).finished().asDiagonal();
  const Eigen::MatrixXd Qf = 10.0 * Eigen::MatrixXd::Identity(nx, nx);
  const Tvlqr g = designTvlqr(*sys, ref, Q, R, Qf);
  const ZeroOrderHold zoh = zeroOrderHold(A, B, ref.period());
  double worst_K = 0.0, worst_S = 0.0;
  for (int k = 0; k < g.ticks(); ++k) {  // K_k of horizon N is K_0 of horizon N - k
    const Batch b = batchLqr(zoh.A, zoh.B, Q, R, Qf, g.ticks() - k);
    worst_K = std::max(worst_K, test::relative(g.K[static_cast<std::size_t>(k)], b.K0));
    worst_S = std::max(worst_S, test::relative(g.S[static_cast<std::size_t>(k)], b.S0));
  }
  std::printf("TVLQR vs batch finite-horizon LQR over 50 ticks: K %.2e, S %.2e (relative)\n", worst_K, worst_S);
  EXPECT_LT(worst_K, 1e-10);
  EXPECT_LT(worst_S, 1e-10);
  EXPECT_EQ(g.S.back(), Qf);
}

TEST(Tvlqr, PeriodMeanFeedForwardFollowsThePlan) {
  const auto ref = test::su1Reference();
  armopt::arm_optimal_control::ArmDynamics arm(*ref->model());
  PeriodMap map(arm);
  Eigen::VectorXd x_next(6), u(3);
  double mean = 0.0, sampled = 0.0;
  for (int k = 0; k < ref->ticks(); ++k) {
    map.map(ref->states().col(k), ref->feedForward().col(k), ref->period(), x_next);
    mean = std::max(mean, (x_next - ref->states().col(k + 1)).cwiseAbs().maxCoeff());
    ref->control(ref->tickTime(k), u);
    u = u.cwiseMax(ref->uLower()).cwiseMin(ref->uUpper());
    map.map(ref->states().col(k), u, ref->period(), x_next);
    sampled = std::max(sampled, (x_next - ref->states().col(k + 1)).cwiseAbs().maxCoeff());
  }
  std::printf("one period from x_ref,k: %.3e off x_ref,k+1 under the mean, %.3e under the sample\n", mean, sampled);
  // The mean's defect is the transcription's own local error (1.1e-2 at N = 100).
  EXPECT_LT(mean, 1.2e-2);
  EXPECT_GT(sampled, 5.0 * mean);
  // The mean of a quadratic is exact: over one whole Hermite-Simpson interval it is Simpson's rule.
  const auto& tr = ref->transcription();
  const Eigen::VectorXd& z = ref->solution();
  Eigen::VectorXd m(3);
  const Eigen::VectorXd t = tr.nodeTimes(z);
  ref->meanControl(t(4), t(6), m);
  const Eigen::VectorXd simpson = (z.segment(tr.controlIndex(4), 3) + 4 * z.segment(tr.controlIndex(5), 3) +
                                   z.segment(tr.controlIndex(6), 3)) / 6.0;
  EXPECT_LT((m - simpson).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Tvlqr, GainsExportToCsvAndJson) {
  const auto ref = test::su1Reference();
  const Tvlqr g = designTvlqr(*ref);
  ASSERT_EQ(g.ticks(), 300);
  EXPECT_EQ(g.Q, defaultTrackingQ(3));
  EXPECT_LT(test::relative(g.Qf, g.hold.S), 1e-15);  // the terminal weight is the hold's S
  const std::string dir = std::string(ARMOPT_BINARY_DIR) + "/tvlqr_gains_test";
  std::filesystem::create_directories(dir);
  writeTvlqrGainsCsv(dir + "/gains.csv", g);
  const armopt::core::Table table = armopt::core::readCsv(dir + "/gains.csv");
  ASSERT_EQ(table.rows(), 301);
  EXPECT_EQ(table.names.size(), 1u + 6 + 3 + 18 + 36);
  EXPECT_EQ(table.column("t")(150), g.t(150));
  EXPECT_EQ(table.column("K2_5")(17), g.K[17](1, 4));  // 17 significant digits: exact
  EXPECT_EQ(table.column("S3_1")(300), g.S[300](2, 0));
  EXPECT_EQ(table.column("u1_ff")(300), g.hold.u_equilibrium(0));
  EXPECT_EQ(table.column("K1_1")(300), g.hold.K(0, 0));
  writeTvlqrGainsJson(dir + "/gains.json", g);
  std::ifstream in(dir + "/gains.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["format"], "armopt tvlqr 1");
  EXPECT_EQ(j["K"].size(), 300u);
  EXPECT_EQ(j["S"].size(), 301u);
  EXPECT_EQ(j["K"][17][1][4].get<double>(), g.K[17](1, 4));
  EXPECT_EQ(j["hold"]["K"][2][5].get<double>(), g.hold.K(2, 5));
  EXPECT_DOUBLE_EQ(j["period"].get<double>(), 0.01);
}

TEST(Tvlqr, RefusesWhatItCannotHold) {
  const auto& problem = test::su1Problem();
  oc::Trajectory moving = test::su1Solution().result.trajectory;
  moving.x(4, moving.x.cols() - 1) = 0.3;  // the arm still swinging at T
  try {
    armReference(problem, moving);
    FAIL() << "a final state in motion was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("only a pose at rest can be held"), std::string::npos) << e.what();
  }
  const auto ref = test::su1Reference();
  TvlqrOptions o;
  o.Q = Eigen::MatrixXd::Identity(5, 5);
  EXPECT_THROW(designTvlqr(*ref, o), std::invalid_argument);
  o.Q.resize(0, 0);
  o.R = -Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(designTvlqr(*ref, o), std::invalid_argument);
}

}  // namespace
