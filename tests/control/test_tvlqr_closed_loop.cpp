// The closed-loop simulator against what it claims: its log re-integrated row by row by an
// independent integrator (dynamics::simulate with fixed RK4 steps) gives the next row; the delay
// applies tick k - 1's command at tick k; the noise has its level; saturation and the summary.
// And the controllers allocate nothing per call: every malloc of this process is counted (the
// definitions below interpose glibc's, as tests/nomalloc/test_no_malloc.cpp does).
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/kalman.hpp"
#include "armopt/dynamics/simulate.hpp"

#include "control/su1.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "allocation_counter.hpp"  // this file is the control tests' one includer

namespace {

using namespace armopt::control;
namespace dyn = armopt::dynamics;

using armopt::test::allocationsDuring;

ClosedLoopOptions noisyDelayed() {
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.delay = 1;
  o.seed = 7;
  return o;
}

TEST(TvlqrClosedLoop, LogIsHonest) {
  const auto ref = test::su1Reference();
  auto c = makeTvlqrController(ref);
  const dyn::Model plant = test::plant({1.12, 0.88, 1.12}, 1.5);
  const ClosedLoopResult r = simulateClosedLoop(plant, *ref, *c, noisyDelayed());
  const ClosedLoopLog& L = r.log;
  ASSERT_EQ(L.samples(), 401);
  dyn::SimulateOptions rk4;
  rk4.integrator = dyn::IntegratorKind::RungeKutta4;
  rk4.rk4_step = 1e-4;  // 100 steps per period: local error ~1e-16, far below the simulator's 1e-10
  double worst = 0.0;
  for (int k = 0; k + 1 < L.samples(); ++k) {
    Eigen::VectorXd x0(6);
    x0 << L.q.row(k).transpose(), L.qd.row(k).transpose();
    const dyn::Input held = dyn::Input::zeroOrderHold(Eigen::VectorXd::Zero(1), L.u.row(k));
    const double h = L.t(k + 1) - L.t(k);
    const dyn::SimulationLog one = dyn::simulate(plant, x0, held, h, 1.0 / h, rk4);
    ASSERT_EQ(one.samples(), 2);
    Eigen::VectorXd next(6), mine(6);
    next << one.q.row(1).transpose(), one.qd.row(1).transpose();
    mine << L.q.row(k + 1).transpose(), L.qd.row(k + 1).transpose();
    worst = std::max(worst, (next - mine).cwiseAbs().maxCoeff());
  }
  std::printf("log re-integrated by RK4 (0.1 ms steps): worst next-row difference %.2e (rad, rad/s)\n", worst);
  // DOPRI5 at rtol 1e-10, atol 1e-12 per period on states of size <= 6: ~1e-9 at most.
  EXPECT_LT(worst, 1e-8);
}

TEST(TvlqrClosedLoop, DelayAppliesThePreviousTicksCommand) {
  const auto ref = test::su1Reference();
  auto c = makeTvlqrController(ref);
  const dyn::Model plant = test::plant({1.12, 1.12, 1.12}, 1.5);  // heavy: some torques saturate
  const ClosedLoopResult r = simulateClosedLoop(plant, *ref, *c, noisyDelayed());
  const ClosedLoopLog& L = r.log;
  auto twin = c->clone();
  Eigen::VectorXd y(6), u(3);
  const Eigen::VectorXd lo = ref->uLower(), hi = ref->uUpper();
  EXPECT_EQ(L.u.row(0).transpose(), ref->feedForward().col(0).cwiseMax(lo).cwiseMin(hi));
  for (int k = 1; k < L.samples(); ++k) {
    y << L.q_meas.row(k - 1).transpose(), L.qd_meas.row(k - 1).transpose();
    twin->control(L.t(k - 1), y, u);
    ASSERT_EQ(L.u.row(k).transpose(), u.cwiseMax(lo).cwiseMin(hi)) << "tick " << k;
  }
  // The noise has its level (about 400 draws per channel: the sample std within 15 %).
  const double sq = std::sqrt((L.q_meas - L.q).squaredNorm() / static_cast<double>(L.q.size()));
  const double sqd = std::sqrt((L.qd_meas - L.qd).squaredNorm() / static_cast<double>(L.qd.size()));
  EXPECT_NEAR(sq, 1e-3, 1.5e-4);
  EXPECT_NEAR(sqd, 1e-2, 1.5e-3);
  // Saturation: every applied torque within the bounds, and the fraction counted.
  for (int k = 0; k < L.samples(); ++k)
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(L.u(k, i) >= lo(i) && L.u(k, i) <= hi(i));
  EXPECT_GT(r.saturated_fraction, 0.0);
  EXPECT_LT(r.saturated_fraction, 0.5);
}

TEST(TvlqrClosedLoop, OtherControllersAndTheSummary) {
  const auto ref = test::su1Reference();
  const dyn::Model& plant = *ref->model();
  LqrController lqr = makeLqrController(ref);
  const ClosedLoopResult a = simulateClosedLoop(plant, *ref, lqr);
  JointPdController pd(ref, Eigen::Vector3d(400, 400, 100), Eigen::Vector3d(40, 40, 10));
  const ClosedLoopResult b = simulateClosedLoop(plant, *ref, pd);
  OpenLoopController open(ref);
  const ClosedLoopResult c = simulateClosedLoop(plant, *ref, open);
  std::printf("exact plant, end / final error: lqr %.2e / %.2e, pd %.2e / %.2e, open loop %.2e / %.2e\n",
              a.trajectory_end_error, a.final_error, b.trajectory_end_error, b.final_error, c.trajectory_end_error,
              c.final_error);
  // LQR about the reference closes the loop on the exact plant; the PD baseline (untuned gains)
  // ends within 0.1 rad; the open loop replays the plan to within its local error (1e-2 per
  // interval, 0.05 at T) and then falls from the upright pose, which it cannot hold.
  EXPECT_TRUE(a.success);
  EXPECT_LT(b.final_error, 0.1);
  EXPECT_LT(c.trajectory_end_error, 0.1);
  EXPECT_GT(c.final_error, 1.0);
  EXPECT_EQ(c.controller, "open-loop");
  // The peak loads are those of a swing-up (joint 2's bending torque ~15 N m at the plan's nodes).
  EXPECT_GT(a.peak_joint_torque(1), 5.0);
  EXPECT_TRUE(a.loads_within_limits);  // SU-1 has no load limits
  const std::string dir = std::string(ARMOPT_BINARY_DIR) + "/closed_loop_test";
  std::filesystem::create_directories(dir);
  writeClosedLoopSummary(dir + "/summary.json", a);
  writeClosedLoopLog(dir + "/log.csv", a.log);
  std::ifstream in(dir + "/summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* key : {"trajectory_end_error", "final_error", "final_error_qd", "max_tracking_error",
                          "saturated_fraction", "effort", "peak_joint_force", "peak_joint_torque", "success"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["final_error"].get<double>(), a.final_error);
  const armopt::core::Table t = armopt::core::readCsv(dir + "/log.csv");
  const armopt::core::Table written = closedLoopTable(a.log);
  EXPECT_EQ(t.names, written.names);
  EXPECT_EQ((t.values - written.values).cwiseAbs().maxCoeff(), 0.0);  // 17 digits: an exact round trip
  EXPECT_EQ(t.names[10], "q1_ref");
  EXPECT_EQ(t.rows(), 401);
}

TEST(TvlqrClosedLoop, ControllersAllocateNothingPerCall) {
  const auto ref = test::su1Reference();
  std::vector<std::unique_ptr<Controller>> controllers;
  controllers.push_back(makeTvlqrController(ref));
  // --sense q: the Kalman filter's predict (the planning model's period map) and correct, then TVLQR.
  controllers.push_back(makeKalmanController(
      ref, dynamic_cast<const TvlqrController&>(*controllers.front()).gains(), controllers.front()->clone(), 1));
  controllers.push_back(std::make_unique<LqrController>(makeLqrController(ref)));
  controllers.push_back(std::make_unique<JointPdController>(ref, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, 1, 1)));
  controllers.push_back(std::make_unique<OpenLoopController>(ref));
  controllers.push_back(std::make_unique<CallbackController>(
      [](double, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) { u = -x.head(3); }, 0.01,
      6, 3));
  Eigen::VectorXd x = (Eigen::VectorXd(6) << 0.1, -1.0, 0.2, 0.3, 0.1, -0.2).finished(), u(3);
  for (auto& c : controllers) {
    const long n = allocationsDuring([&] {
      for (int k = 0; k < 400; ++k) c->control(0.01 * k + 0.003, x, u);  // along the trajectory and the hold
    });
    EXPECT_EQ(n, 0) << c->name();
  }
  // The counter does count: a copy of a vector allocates.
  EXPECT_GT(allocationsDuring([&] { Eigen::VectorXd copy = x; (void)copy; }), 0);
}

}  // namespace
