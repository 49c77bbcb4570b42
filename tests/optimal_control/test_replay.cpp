// Replays of a solution (replay.hpp) on the double integrator, where they have closed forms: the
// control interpolant's overshoot past a bound, the clamped replay, and the midpoint in the local
// error.
#include <cmath>

#include <gtest/gtest.h>

#include "armopt/optimal_control/replay.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;

namespace {

const oc::testing::DoubleIntegrator double_integrator;

// One Hermite-Simpson interval of T = 1, |u| <= 8, x0 = 0, final state free.
oc::Problem oneInterval() {
  oc::Problem p;
  p.initial_state = Eigen::Vector2d::Zero();
  p.final_state = Eigen::Vector2d::Constant(std::nan(""));
  p.duration = 1.0;
  p.u_lower = Eigen::VectorXd::Constant(1, -8.0);
  p.u_upper = Eigen::VectorXd::Constant(1, 8.0);
  return p;
}

// u_k = 8, u_mid = 8, u_k+1 = -8 (a switch): the quadratic is u(s) = 8 + 16 s - 32 s^2, which
// peaks at s = 1/4 with u = 10, 2 over the bound.
TEST(Replay, ControlOvershootIsTheQuadraticsExactPeak) {
  const oc::HermiteSimpsonCollocation tr(double_integrator, oneInterval(), 1);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr.numVariables());
  z(tr.controlIndex(0)) = 8.0;
  z(tr.controlIndex(1)) = 8.0;
  z(tr.controlIndex(2)) = -8.0;
  EXPECT_EQ(oc::controlOvershoot(tr, z), 2.0);
  z(tr.controlIndex(1)) = 0.0;  // u(s) = 8 - 16 s: linear, within the bounds
  EXPECT_EQ(oc::controlOvershoot(tr, z), 0.0);
}

// The replay integrates the clamped control: u = 8 on [0, 1/2] (where 16 s - 32 s^2 >= 0), the
// quadratic after, so v(s) = 8 s then V(s) below, p = 4 s^2 then 1 + int V. Knots and midpoint set
// to that closed form give a local error at the integrator's tolerance (the unclamped control
// would miss v(1) by int_0^1/2 (16 s - 32 s^2) ds = 2/3); moving the midpoint alone is seen.
TEST(Replay, LocalErrorReplaysTheClampedControlAndSeesTheMidpoint) {
  const oc::HermiteSimpsonCollocation tr(double_integrator, oneInterval(), 1);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr.numVariables());
  z(tr.controlIndex(0)) = 8.0;
  z(tr.controlIndex(1)) = 8.0;
  z(tr.controlIndex(2)) = -8.0;
  const auto V = [](double s) { return 4.0 + 8.0 * (s - 0.5) + 8.0 * (s * s - 0.25) - 32.0 / 3.0 * (s * s * s - 0.125); };
  const auto P = [](double s) {  // antiderivative of V
    return 4.0 * s + 4.0 * (s - 0.5) * (s - 0.5) + 8.0 * (s * s * s / 3.0 - 0.25 * s) - 32.0 / 3.0 * (s * s * s * s / 4.0 - 0.125 * s);
  };
  const double v1 = V(1.0);                     // 14/3
  const double p1 = 1.0 + (P(1.0) - P(0.5));  // int_0^1/2 8 s ds = 1; 7/2 in all
  z.segment(tr.stateIndex(2), 2) = Eigen::Vector2d(p1, v1);
  z.segment(tr.stateIndex(1), 2) = Eigen::Vector2d(1.0, 4.0);  // the midpoint: p = 4 s^2, v = 8 s at 1/2
  EXPECT_NEAR(v1, 14.0 / 3.0, 1e-14);
  EXPECT_NEAR(p1, 3.5, 1e-14);
  const oc::LocalError le = oc::localError(tr, z);
  EXPECT_LT(le.max, 1e-8);  // rtol 1e-10 over states of size ~5, a kink in u at s = 1/2
  // Move the midpoint only: the local error sees it, the knots are untouched.
  z(tr.stateIndex(1)) += 0.01;
  EXPECT_NEAR(oc::localError(tr, z).max, 0.01, 1e-8);
  // The relative form divides each component by 1 + its largest magnitude over the nodes: for p,
  // 1 + p(1) = 4.5.
  EXPECT_NEAR(oc::localError(tr, z).max_relative, 0.01 / (1.0 + p1), 1e-8);
}

// The effort along the interpolant: exact for the unclamped quadratic, and the clamp's share
// in closed form. u(s) = 8 + 16 s - 32 s^2 on [0, 1]: int u^2 = 64 + ... computed from the
// polynomial; clamped, u = 8 on [0, 1/2].
TEST(Replay, ClampedEffortIntegratesTheInterpolantTheMotorsGive) {
  oc::Problem p = oneInterval();
  p.u_lower(0) = -100.0;
  p.u_upper(0) = 100.0;
  const oc::HermiteSimpsonCollocation wide(double_integrator, p, 1);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(wide.numVariables());
  z(wide.controlIndex(0)) = 8.0;
  z(wide.controlIndex(1)) = 8.0;
  z(wide.controlIndex(2)) = -8.0;
  // int_0^1 (8 + 16 s - 32 s^2)^2 ds = 64 + 256/3 + 1024/5 + 2*8*16/2 - 2*8*32/3 - 2*16*32/4
  const double exact = 64.0 + 256.0 / 3.0 + 1024.0 / 5.0 + 128.0 - 512.0 / 3.0 - 256.0;
  EXPECT_NEAR(oc::clampedEffort(wide, z), exact, 1e-12);
  // Clamped at 8 on [0, 1/2]: 32 there, and the polynomial's integral on [1/2, 1].
  const oc::HermiteSimpsonCollocation tight(double_integrator, oneInterval(), 1);
  const auto F = [](double s) {  // antiderivative of (8 + 16 s - 32 s^2)^2
    return 64 * s + 128 * s * s + (256.0 - 512.0) / 3.0 * s * s * s - 256.0 * s * s * s * s + 1024.0 / 5.0 * std::pow(s, 5);
  };
  const double clamped = 32.0 + F(1.0) - F(0.5);
  EXPECT_NEAR(F(1.0) - F(0.0), exact, 1e-12);
  // The kink at s = 1/2 falls on a piece boundary (8 pieces): the quadrature is exact there too.
  EXPECT_NEAR(oc::clampedEffort(tight, z), clamped, 1e-12);
}

}  // namespace
