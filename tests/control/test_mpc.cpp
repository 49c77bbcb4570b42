// MPC along SU-1 (mpc.hpp) in the deterministic budget mode: the exact plant, a corner of the
// plant box with noise and delay, overrun counting, the warm start; and the tracking cost's
// derivatives in the transcription it reuses.
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/mpc.hpp"
#include "armopt/optimal_control/transcription.hpp"

#include "control/su1.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace {

using namespace armopt::control;
namespace oc = armopt::optimal_control;

MpcOptions budgetMode(int max_iterations = 20) {
  MpcOptions o;
  o.budget = MpcBudget::Iterations;
  o.max_iterations = max_iterations;
  return o;
}

void breakdown(const MpcController& c) {
  std::vector<double> f, o, w;
  for (const MpcTick& t : c.ticks()) {
    f.push_back(t.function_seconds);
    o.push_back(t.solver_seconds);
    w.push_back(t.seconds - t.function_seconds - t.solver_seconds);
  }
  const MpcStats s = c.stats();
  std::printf("  median ms: callbacks %.2f, ipopt %.2f, rest %.2f; cpu ms median %.2f p95 %.2f max %.2f\n",
              1e3 * quantile(f, 0.5), 1e3 * quantile(o, 0.5), 1e3 * quantile(w, 0.5), 1e3 * s.cpu_seconds_median,
              1e3 * s.cpu_seconds_p95, 1e3 * s.cpu_seconds_max);
}

void print(const char* what, const ClosedLoopResult& r, const MpcStats& s) {
  std::printf("%-30s end %.3e  final %.3e  max track %.3e  sat %.3f | %d solves, %d overruns, %d failures, "
              "iterations median %.0f p95 %.1f max %d, solve ms median %.2f p95 %.2f max %.2f | %.2f s\n",
              what, r.trajectory_end_error, r.final_error, r.max_tracking_error, r.saturated_fraction, s.ticks,
              s.overruns, s.failures, s.iterations_median, s.iterations_p95, s.iterations_max, 1e3 * s.seconds_median,
              1e3 * s.seconds_p95, 1e3 * s.seconds_max, r.seconds);
}

TEST(MpcSu1, ExactPlantTracksInBudgetMode) {
  const auto ref = test::su1Reference();
  auto c = makeMpcController(ref, budgetMode());
  const ClosedLoopResult r = simulateClosedLoop(*ref->model(), *ref, *c);
  const MpcStats s = c->stats();
  print("mpc, exact plant", r, s);
  breakdown(*c);
  EXPECT_EQ(r.controller, "mpc");
  // TVLQR's bar on the exact plant is 2e-3; MPC's own model, Hermite-Simpson on 50 ms intervals
  // (the plan's are 30 ms), ends 2.6e-3 off (25 ms intervals, intervals_per_period = 2: 1.3e-3 at
  // twice the solve time), and the hold brings it back.
  EXPECT_LE(r.trajectory_end_error, 3e-3);
  EXPECT_LE(r.final_error, 1e-3);
  EXPECT_EQ(s.ticks, 81);  // 3 s + 1 s hold at 20 Hz, both ends
  EXPECT_EQ(s.overruns, 0);
  EXPECT_EQ(s.failures, 0);
  // Deterministic: the same run again, bit for bit.
  const ClosedLoopResult again = simulateClosedLoop(*ref->model(), *ref, *c);
  EXPECT_TRUE(again.log.matrix() == r.log.matrix());
}

// Experiments (not a test of a bar): solver settings, the mesh, the feedback.
TEST(MpcSu1, DISABLED_Variants) {
  const auto ref = test::su1Reference();
  for (int variant = 0; variant < 6; ++variant) {
    MpcOptions o = budgetMode();
    const char* names[] = {"defaults", "exact hessian", "fresh solver", "no feedback", "mumps amd", "2 intervals per period"};
    o.keep_solver = variant != 2;
    o.feedback = variant != 3;
    if (variant == 1) o.hessian = oc::HessianMode::Exact;
    if (variant == 4) o.ipopt_options = {{"mumps_pivot_order", "0"}};
    if (variant == 5) o.intervals_per_period = 2;
    auto c = makeMpcController(ref, o);
    const ClosedLoopResult r = simulateClosedLoop(*ref->model(), *ref, *c);
    print(names[variant], r, c->stats());
    breakdown(*c);
  }
}

// The measurement (not run by ctest: wall-clock times depend on the machine): every
// corner of the plant box with noise and delay, in the real-time (wall-clock) budget.
TEST(MpcSu1, DISABLED_CornersWallClock) {
  const auto ref = test::su1Reference();
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.delay = 1;
  o.seed = 1;
  for (int variant = 0; variant < 2; ++variant) {
    MpcOptions m;  // the defaults, then without the feedback
    m.feedback = variant == 0;
    std::printf("%s budget, feedback %s\n", mpcBudgetName(m.budget).c_str(), m.feedback ? "on" : "off");
    for (const test::Corner& corner : test::kCorners) {
      auto c = makeMpcController(ref, m);
      const ClosedLoopResult r = simulateClosedLoop(test::plant(corner.density, corner.friction), *ref, *c, o);
      char what[80];
      std::snprintf(what, sizeof what, "rho x(%.2f %.2f %.2f) k x%.1f", corner.density[0], corner.density[1],
                    corner.density[2], corner.friction);
      print(what, r, c->stats());
      breakdown(*c);
    }
  }
}

TEST(MpcSu1, PlantCornerWithNoiseAndDelay) {
  const auto ref = test::su1Reference();
  auto c = makeMpcController(ref, budgetMode());
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.delay = 1;
  o.seed = 1;
  const test::Corner& corner = test::kCorners[0];  // 12 % heavier, 1.5 x the friction
  const ClosedLoopResult r = simulateClosedLoop(test::plant(corner.density, corner.friction), *ref, *c, o);
  print("mpc rho x1.12 k x1.5", r, c->stats());
  EXPECT_LE(r.final_error, 0.05);
  EXPECT_LE(r.max_tracking_error, 0.5);
}

TEST(MpcSu1, OverrunsAreCountedAndKeepThePreviousPlan) {
  const auto ref = test::su1Reference();
  auto c = makeMpcController(ref, budgetMode(2));
  const ClosedLoopResult r = simulateClosedLoop(*ref->model(), *ref, *c);
  const MpcStats s = c->stats();
  print("mpc, 2 iterations per solve", r, s);
  int over = 0;
  for (const MpcTick& t : c->ticks()) {
    if (t.overrun) {
      ++over;
      EXPECT_FALSE(t.accepted);
      EXPECT_EQ(t.iterations, 2);
    }
  }
  EXPECT_GT(s.overruns, 0);
  EXPECT_EQ(s.overruns, over);
  EXPECT_EQ(s.accepted + s.overruns + s.failures, s.ticks);
}

TEST(MpcSu1, WarmStartTakesFewerIterationsThanCold) {
  const auto ref = test::su1Reference();
  MpcOptions o = budgetMode(100);
  auto warm = makeMpcController(ref, o);
  o.warm_start = MpcWarmStart::Cold;
  auto cold = makeMpcController(ref, o);
  ClosedLoopOptions c;
  c.hold = 0.2;
  const ClosedLoopResult rw = simulateClosedLoop(*ref->model(), *ref, *warm, c);
  const ClosedLoopResult rc = simulateClosedLoop(*ref->model(), *ref, *cold, c);
  print("mpc warm (primal-dual)", rw, warm->stats());
  print("mpc cold", rc, cold->stats());
  EXPECT_EQ(warm->stats().failures + cold->stats().failures, 0);
  EXPECT_LT(warm->stats().iterations_mean, 0.5 * cold->stats().iterations_mean);
}

// The tracking cost's gradient and Hessian in the transcription, against central differences.
TEST(MpcTranscription, TrackingCostDerivatives) {
  const auto ref = test::su1Reference();
  auto c = makeMpcController(ref, budgetMode());
  c->reset();
  const oc::Transcription& tr = c->transcription();
  const oc::TrackingCost* cost = tr.trackingCost();
  ASSERT_NE(cost, nullptr);
  const int n = tr.numVariables();
  Eigen::VectorXd z = Eigen::VectorXd::Random(n);
  Eigen::VectorXd g(n), gp(n), gm(n);
  tr.costGradient(z, g);
  // The Hessian with lambda = 0 is the cost's alone (the dynamics enter through lambda only).
  Eigen::VectorXd values(static_cast<Eigen::Index>(tr.hessianRows().size()));
  tr.hessianValues(z, 1.0, Eigen::VectorXd::Zero(tr.numConstraints()), values);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (std::size_t e = 0; e < tr.hessianRows().size(); ++e)
    H(tr.hessianRows()[e], tr.hessianCols()[e]) += values(static_cast<Eigen::Index>(e));
  H = H.selfadjointView<Eigen::Lower>();
  double grad_error = 0.0, hess_error = 0.0;
  for (int i = 0; i < n; ++i) {
    const double step = 1e-6;
    Eigen::VectorXd zp = z, zm = z;
    zp(i) += step;
    zm(i) -= step;
    grad_error = std::max(grad_error, std::abs((tr.cost(zp) - tr.cost(zm)) / (2 * step) - g(i)) / (1.0 + std::abs(g(i))));
    tr.costGradient(zp, gp);
    tr.costGradient(zm, gm);
    hess_error = std::max(hess_error, ((gp - gm) / (2 * step) - H.col(i)).cwiseAbs().maxCoeff() / (1.0 + H.col(i).cwiseAbs().maxCoeff()));
  }
  std::printf("tracking cost: gradient %.2e, Hessian %.2e relative to central differences\n", grad_error, hess_error);
  EXPECT_LT(grad_error, 1e-6);
  EXPECT_LT(hess_error, 1e-6);
}

}  // namespace
