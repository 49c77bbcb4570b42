// solveIpopt's primal-dual warm start: from an optimum and its multipliers Ipopt stays there
// in a few iterations (the cart-pole swing-up, whose control bound is active: the bound
// multipliers matter); multipliers of another NLP are refused; the callback time is measured.

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;

namespace {

// Kelly's cart-pole (as test_cart_pole.cpp) with |u| <= 12 N, so the bound is active.
oc::Problem cart_pole(double umax) {
  oc::Problem p;
  p.initial_state = Eigen::Vector4d(0.0, 0.0, 0.0, 0.0);
  p.final_state = Eigen::Vector4d(1.0, std::numbers::pi, 0.0, 0.0);
  p.duration = 2.0;
  const double inf = std::numeric_limits<double>::infinity();
  p.x_lower = Eigen::Vector4d(-2.0, -inf, -inf, -inf);
  p.x_upper = Eigen::Vector4d(2.0, inf, inf, inf);
  p.u_lower = Eigen::VectorXd::Constant(1, -umax);
  p.u_upper = Eigen::VectorXd::Constant(1, umax);
  return p;
}

oc::Duals duals_of(const oc::Result& r) { return {r.lambda, r.z_lower, r.z_upper, r.barrier}; }

}  // namespace

TEST(WarmStart, PrimalDualFromTheOptimumStaysThere) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation tr(cp, cart_pole(12.0), 40);
  const oc::Result cold = oc::solveIpopt(tr, tr.initialGuess());
  ASSERT_TRUE(cold.success) << cold.status;
  ASSERT_GT(cold.z_upper.maxCoeff() + cold.z_lower.maxCoeff(), 1e-3) << "the control bound should be active";
  EXPECT_TRUE(std::isfinite(cold.barrier));
  EXPECT_GT(cold.barrier, 0.0);
  const oc::Result warm = oc::solveIpopt(tr, cold.z, duals_of(cold));
  std::printf("cart-pole HS N=40 |u|<=12: cold %d iterations J = %.12f; primal-dual warm %d iterations J = %.12f\n",
              cold.iterations, cold.cost, warm.iterations, warm.cost);
  ASSERT_TRUE(warm.success) << warm.status;
  EXPECT_LE(warm.iterations, 3);
  EXPECT_NEAR(warm.cost, cold.cost, 1e-9 * cold.cost);
  EXPECT_LT((warm.z - cold.z).cwiseAbs().maxCoeff(), 1e-6);

  // Without the multipliers Ipopt's cold defaults first push the point off its active bounds
  // and restart the barrier at 0.1: many more iterations, though to the same optimum.
  const oc::Result primal = oc::solveIpopt(tr, cold.z);
  ASSERT_TRUE(primal.success);
  EXPECT_NEAR(primal.cost, cold.cost, 1e-7 * cold.cost);
  EXPECT_GT(primal.iterations, warm.iterations);
}

TEST(WarmStart, UnknownBarrierUsesTheWarmStartDefault) {
  oc::testing::CartPole cp;
  const oc::TrapezoidalCollocation tr(cp, cart_pole(12.0), 30);
  const oc::Result cold = oc::solveIpopt(tr, tr.initialGuess());
  ASSERT_TRUE(cold.success);
  oc::Duals d = duals_of(cold);
  d.barrier = std::numeric_limits<double>::quiet_NaN();  // e.g. multipliers from another tool
  const oc::Result warm = oc::solveIpopt(tr, cold.z, d);
  ASSERT_TRUE(warm.success);
  EXPECT_LE(warm.iterations, 5);
  EXPECT_NEAR(warm.cost, cold.cost, 1e-9 * cold.cost);
}

TEST(WarmStart, MultipliersOfAnotherNlpAreRefused) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation a(cp, cart_pole(12.0), 10);
  const oc::HermiteSimpsonCollocation b(cp, cart_pole(12.0), 11);
  const oc::Result r = oc::solveIpopt(a, a.initialGuess());
  EXPECT_THROW(oc::solveIpopt(b, b.initialGuess(), duals_of(r)), std::invalid_argument);
  oc::Duals negative = duals_of(r);
  negative.z_lower(3) = -1.0;
  EXPECT_THROW(oc::solveIpopt(a, r.z, negative), std::invalid_argument);
}

TEST(WarmStart, CallbackTimeIsPartOfTheSolveTime) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation tr(cp, cart_pole(20.0), 50);
  const oc::Result r = oc::solveIpopt(tr, tr.initialGuess());
  ASSERT_TRUE(r.success);
  EXPECT_GT(r.function_seconds, 0.0);
  EXPECT_GT(r.solver_seconds, 0.0);
  EXPECT_LE(r.function_seconds + r.solver_seconds, r.solve_seconds * (1 + 1e-9));
}
