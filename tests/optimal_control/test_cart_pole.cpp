// Kelly's cart-pole swing-up (SIAM Review 59(4), 2017, appendix E) against CasADi + Ipopt.
//
// The reference costs (58.8076660920 HS N = 100, 58.8076421659 HS N = 50, 59.1477573234
// trapezoidal N = 50) are CasADi + Ipopt optima of the problem below (Kelly's constants in
// systems.hpp, d = 1 m, T = 2 s, |u| <= 20 N, |q1| <= 2 d) with the same transcription and N.
// The CasADi and Ipopt versions, options and initial guess they were solved with were not
// recorded beside them, and CasADi is not packaged for Debian 12, so they cannot be re-derived
// here. armopt at tol 1e-10 from its linear guess reproduces each to its last quoted digit
// (within 3e-11: the same NLP and local optimum); the assertions are to 1e-7 relative.

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;

namespace {

oc::Problem swing_up() {
  const double d = 1.0;
  oc::Problem p;
  p.initial_state = Eigen::Vector4d(0.0, 0.0, 0.0, 0.0);
  p.final_state = Eigen::Vector4d(d, std::numbers::pi, 0.0, 0.0);
  p.duration = 2.0;
  const double inf = std::numeric_limits<double>::infinity();
  p.x_lower = Eigen::Vector4d(-2.0 * d, -inf, -inf, -inf);
  p.x_upper = Eigen::Vector4d(2.0 * d, inf, inf, inf);
  p.u_lower = Eigen::VectorXd::Constant(1, -20.0);
  p.u_upper = Eigen::VectorXd::Constant(1, 20.0);
  return p;
}

oc::Result solve(const oc::Transcription& tr) {
  oc::IpoptOptions o;
  o.tol = 1e-10;
  oc::Result r = oc::solveIpopt(tr, tr.initialGuess(), o);
  std::printf("cart-pole %s N=%d: J = %.12f (CasADi reference: see the test), status %s, %d iterations, %.3f s, max defect %.2e, %d variables, %d constraints\n",
              tr.name().c_str(), tr.intervals(), r.cost, r.status.c_str(), r.iterations, r.solve_seconds,
              r.max_defect, r.variables, r.constraints);
  return r;
}

}  // namespace

TEST(CartPole, HermiteSimpson100MatchesCasadi) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation tr(cp, swing_up(), 100);
  const oc::Result r = solve(tr);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.cost, 58.8076660920, 1e-7 * 58.8076660920);
  EXPECT_LT(r.max_defect, 1e-9);
  // The cart-pole gives no second derivatives: the result says the Hessian used differences.
  EXPECT_EQ(r.hessian, "exact cost; dynamics second derivatives by central differences of the jacobian");
  // The swing-up itself: the pole ends upright, the cart at d, within the bounds.
  const Eigen::MatrixXd& x = r.trajectory.x;
  EXPECT_NEAR(x(1, x.cols() - 1), std::numbers::pi, 1e-12);
  EXPECT_LE(r.trajectory.u.cwiseAbs().maxCoeff(), 20.0 + 1e-6);
}

TEST(CartPole, HermiteSimpson50MatchesCasadi) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation tr(cp, swing_up(), 50);
  const oc::Result r = solve(tr);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.cost, 58.8076421659, 1e-7 * 58.8076421659);
}

TEST(CartPole, LimitedMemoryHessianReachesTheSameOptimum) {
  oc::testing::CartPole cp;
  const oc::HermiteSimpsonCollocation tr(cp, swing_up(), 50);
  oc::IpoptOptions o;
  o.tol = 1e-10;
  o.hessian = oc::HessianMode::LimitedMemory;
  const oc::Result r = oc::solveIpopt(tr, tr.initialGuess(), o);
  std::printf("cart-pole hermite-simpson N=50, limited-memory: J = %.12f, %s, %d iterations, %.3f s\n", r.cost,
              r.status.c_str(), r.iterations, r.solve_seconds);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.cost, 58.8076421659, 1e-7 * 58.8076421659);
}

TEST(CartPole, Trapezoidal50MatchesCasadi) {
  oc::testing::CartPole cp;
  const oc::TrapezoidalCollocation tr(cp, swing_up(), 50);
  const oc::Result r = solve(tr);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.cost, 59.1477573234, 1e-7 * 59.1477573234);
}
