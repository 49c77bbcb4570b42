// The period map's Jacobians: on a linear system they are the exact zero-order hold
// expm([A B; 0 0] h) (control/include/armopt/control/lqr.hpp), on the arm they agree with central
// differences of the map itself integrated at rtol 1e-12, and one RK4 step of the same period is
// far from both (the reason the design integrates the variational equations).
#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/control/arm_variational.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/control/period_map.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"

#include "control/helpers.hpp"
#include "control/linear_system.hpp"
#include "control/su1.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

namespace {

using namespace armopt::control;
namespace aoc = armopt::arm_optimal_control;
namespace dyn = armopt::dynamics;

TEST(TvlqrPeriodMap, LinearSystemGivesTheExactZeroOrderHold) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const int nx = 2 + trial, nu = 1 + trial % 2;
    const Eigen::MatrixXd A = test::gaussian(nx, nx, rng), B = test::gaussian(nx, nu, rng);
    const test::LinearSystem sys(A, B);
    PeriodMap map(sys);
    const double h = 0.05;
    Eigen::MatrixXd Ad(nx, nx), Bd(nx, nu);
    const Eigen::VectorXd x = test::gaussian(nx, 1, rng), u = test::gaussian(nu, 1, rng);
    Eigen::VectorXd x_next(nx);
    map.jacobians(x, u, h, x_next, Ad, Bd);
    const ZeroOrderHold zoh = zeroOrderHold(A, B, h);
    const double eA = test::relative(Ad, zoh.A), eB = test::relative(Bd, zoh.B);
    const double ex = test::relative(x_next, zoh.A * x + zoh.B * u);
    std::printf("linear %d x %d: A %.2e  B %.2e  x %.2e\n", nx, nu, eA, eB, ex);
    // rtol 1e-11 per step on components of order one, a handful of steps.
    EXPECT_LT(eA, 1e-10);
    EXPECT_LT(eB, 1e-10);
    EXPECT_LT(ex, 1e-10);
  }
}

// Central differences of the state-only map at rtol 1e-12. The step 1e-5 balances the truncation
// error delta^2 Phi''' / 6 (measured: 1.1e-6 at delta = 1e-3, falling as delta^2 to 1.1e-10 at
// 1e-5) against the integration noise of the differenced maps (rtol / delta ~ 1e-7 at worst, far
// less while the perturbed runs take the same steps: 1.3e-10 measured on B at 1e-5).
TEST(TvlqrPeriodMap, ArmJacobiansMatchDifferencesOfTheMap) {
  const dyn::Model model = dyn::defaultArm();
  const aoc::ArmDynamics arm(model);
  PeriodMap map(arm);
  PeriodMapOptions fine;
  fine.integrator.rtol = 1e-12;
  fine.integrator.atol = 1e-14;
  PeriodMap reference(arm, fine);
  const double h = 0.01, delta = 1e-5;
  const Eigen::VectorXd states[] = {
      (Eigen::VectorXd(6) << 0.3, -0.8, 1.1, 1.5, -2.0, 3.0).finished(),
      (Eigen::VectorXd(6) << 1.5, 1.2, -0.4, -0.2, 0.7, -4.0).finished(),
  };
  const Eigen::VectorXd u = (Eigen::VectorXd(3) << 5.0, -12.0, 3.0).finished();
  for (const Eigen::VectorXd& x : states) {
    Eigen::MatrixXd A(6, 6), B(6, 3), Afd(6, 6), Bfd(6, 3);
    Eigen::VectorXd x_next(6), xp(6), xm(6);
    map.jacobians(x, u, h, x_next, A, B);
    for (int j = 0; j < 6; ++j) {
      Eigen::VectorXd a = x, b = x;
      a(j) += delta;
      b(j) -= delta;
      reference.map(a, u, h, xp);
      reference.map(b, u, h, xm);
      Afd.col(j) = (xp - xm) / (2 * delta);
    }
    for (int j = 0; j < 3; ++j) {
      Eigen::VectorXd a = u, b = u;
      a(j) += delta;
      b(j) -= delta;
      reference.map(x, a, h, xp);
      reference.map(x, b, h, xm);
      Bfd.col(j) = (xp - xm) / (2 * delta);
    }
    const double eA = (A - Afd).cwiseAbs().maxCoeff(), eB = (B - Bfd).cwiseAbs().maxCoeff();
    // One RK4 step of the same period (the differentiable step's exact Jacobians).
    dyn::DifferentiableStep step(model, {dyn::DerivativeMethod::Jet});
    Eigen::MatrixXd Ark(6, 6), Brk(6, 3);
    step.stepJacobian(x, u, h, xp, Ark, Brk);
    const double rk4 = std::max((Ark - A).cwiseAbs().maxCoeff(), (Brk - B).cwiseAbs().maxCoeff());
    std::printf("arm: |A - dA| %.2e  |B - dB| %.2e  (|A| %.2f, |B| %.3f; one RK4 step is %.2e off)\n", eA, eB,
                A.cwiseAbs().maxCoeff(), B.cwiseAbs().maxCoeff(), rk4);
    EXPECT_LT(eA, 1e-8);
    EXPECT_LT(eB, 1e-8);
    EXPECT_GT(rk4, 1e-7);
  }
}

// The fused variational right-hand side against the generic one (ArmDynamics' Jet Jacobians, then
// F_x Phi + [0 F_u]), on arms of 2, 3 and 5 links (compile-time sizes, and the run-time path with
// two Jet passes). Both are exact, so they differ by rounding only: the qdd rows go through M^-1,
// which amplifies the rounding of dtau (|dtau Phi| up to ~1e2 here) by |M^-1| (~1e3 on the light
// last link), hence a bound of 1e-12 relative to each column's largest entry.
TEST(TvlqrPeriodMap, FusedRightHandSideMatchesTheJetJacobians) {
  std::mt19937 rng(11);
  for (const int links : {2, 3, 5}) {
    dyn::Model model = dyn::defaultArm();
    while (static_cast<int>(model.links.size()) > links) model.links.pop_back();
    while (static_cast<int>(model.links.size()) < links) model.links.push_back(model.links.back());
    if (model.friction.size() > 1) model.friction.assign(static_cast<std::size_t>(links), model.friction[0]);
    const int n = links, nx = 2 * n, nz = nx * (1 + nx + n);
    ArmVariationalRhs fused(model);
    ASSERT_EQ(fused.size(), nz);
    const aoc::ArmDynamics arm(model);
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd z = test::gaussian(nz, 1, rng), u = 5.0 * test::gaussian(n, 1, rng);
      Eigen::VectorXd zdot(nz), expected(nz), f(nx);
      fused.evaluate(z, u, zdot);
      Eigen::MatrixXd Fx(nx, nx), Fu(nx, n);
      arm.jacobian(z.head(nx), u, f, Fx, Fu);
      expected.head(nx) = f;
      const Eigen::Map<const Eigen::MatrixXd> P(z.data() + nx, nx, nx + n);
      Eigen::Map<Eigen::MatrixXd> dP(expected.data() + nx, nx, nx + n);
      dP = Fx * P;
      dP.rightCols(n) += Fu;
      const Eigen::Map<const Eigen::MatrixXd> got(zdot.data() + nx, nx, nx + n);
      EXPECT_LT((zdot.head(nx) - f).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, f.cwiseAbs().maxCoeff()));
      double worst = 0.0;
      for (int c = 0; c < nx + n; ++c)
        worst = std::max(worst, (got.col(c) - dP.col(c)).cwiseAbs().maxCoeff() /
                                    std::max(1.0, dP.col(c).cwiseAbs().maxCoeff()));
      EXPECT_LT(worst, 1e-12) << links << " links, trial " << trial;
    }
  }
  const dyn::Model arm3 = dyn::defaultArm();
  ArmVariationalRhs rhs(arm3);
  Eigen::VectorXd wrong(5);
  EXPECT_THROW(rhs.evaluate(Eigen::VectorXd::Zero(5), Eigen::VectorXd::Zero(3), wrong), std::invalid_argument);
}

// The bar on the design's own inputs: along SU-1's reference (300 periods of 10 ms under
// the held feed-forward), the default method (extrapolation) gives A_k, B_k within 1e-8 of DOPRI5
// sensitivities integrated at rtol 1e-13, for fewer evaluations than DOPRI5 at the default 1e-11.
TEST(TvlqrPeriodMap, ExtrapolationMatchesDopri5AlongSu1) {
  const auto ref = test::su1Reference();
  const aoc::ArmDynamics arm(*ref->model());
  PeriodMap fast(arm);
  PeriodMapOptions tight, dopri;
  tight.method = dopri.method = PeriodMapMethod::Dopri5;
  tight.integrator.rtol = 1e-13;
  tight.integrator.atol = 1e-15;
  PeriodMap reference(arm, tight), dopri5(arm, dopri);
  // What designTvlqr runs: the fused right-hand side at the tolerances set from the bar, and the
  // generic right-hand side at the same tolerances (the same steps and orders, so rounding apart).
  PeriodMap design(*ref->model(), tvlqrPeriodMapDefaults()), generic(arm, tvlqrPeriodMapDefaults());
  // And the design itself (its chunks of periods on threads, each chunk from a fresh step).
  const Tvlqr designed = designTvlqr(*ref);
  double eAg = 0.0, eBg = 0.0;
  Eigen::MatrixXd A(6, 6), B(6, 3), Ar(6, 6), Br(6, 3), Ad(6, 6), Bd(6, 3), Ag(6, 6), Bg(6, 3);
  Eigen::VectorXd x(6), xr(6), xd(6), xg(6);
  double eA = 0.0, eB = 0.0, ex = 0.0, eA5 = 0.0, eB5 = 0.0, eAd = 0.0, eBd = 0.0, exd = 0.0, eg = 0.0;
  for (int k = 0; k < ref->ticks(); ++k) {
    const Eigen::VectorXd x0 = ref->states().col(k), u = ref->feedForward().col(k);
    reference.jacobians(x0, u, ref->period(), xr, Ar, Br);
    fast.jacobians(x0, u, ref->period(), x, A, B);
    eA = std::max(eA, (A - Ar).cwiseAbs().maxCoeff());
    eB = std::max(eB, (B - Br).cwiseAbs().maxCoeff());
    ex = std::max(ex, (x - xr).cwiseAbs().maxCoeff());
    dopri5.jacobians(x0, u, ref->period(), x, A, B);
    eA5 = std::max(eA5, (A - Ar).cwiseAbs().maxCoeff());
    eB5 = std::max(eB5, (B - Br).cwiseAbs().maxCoeff());
    design.jacobians(x0, u, ref->period(), xd, Ad, Bd);
    eAd = std::max(eAd, (Ad - Ar).cwiseAbs().maxCoeff());
    eBd = std::max(eBd, (Bd - Br).cwiseAbs().maxCoeff());
    exd = std::max(exd, (xd - xr).cwiseAbs().maxCoeff());
    eAg = std::max(eAg, (designed.A[static_cast<std::size_t>(k)] - Ar).cwiseAbs().maxCoeff());
    eBg = std::max(eBg, (designed.B[static_cast<std::size_t>(k)] - Br).cwiseAbs().maxCoeff());
    generic.jacobians(x0, u, ref->period(), xg, Ag, Bg);
    eg = std::max({eg, (Ag - Ad).cwiseAbs().maxCoeff(), (Bg - Bd).cwiseAbs().maxCoeff(), (xg - xd).cwiseAbs().maxCoeff()});
  }
  std::printf("design's maps (fused, rtol = atol = 1e-9): |dA| %.2e |dB| %.2e |dx| %.2e (%ld evaluations); "
              "generic at the same tolerances %.2e from them (%ld)\n",
              eAd, eBd, exd, design.stats().evaluations, eg, generic.stats().evaluations);
  std::printf("designTvlqr's A_k, B_k: |dA| %.2e |dB| %.2e\n", eAg, eBg);
  EXPECT_LT(eAd, 1e-8);
  EXPECT_LT(eBd, 1e-8);
  EXPECT_LT(eAg, 1e-8);
  EXPECT_LT(eBg, 1e-8);
  EXPECT_LT(exd, 1e-8);
  EXPECT_EQ(design.stats().evaluations, generic.stats().evaluations);
  // Rounding only (the 1e-12 relative of the right-hand sides over one period, |A| ~ 10).
  EXPECT_LT(eg, 1e-11);
  EXPECT_LT(design.stats().evaluations, fast.stats().evaluations);
  const long fast_evaluations = fast.stats().evaluations, dopri_evaluations = dopri5.stats().evaluations;
  std::printf("SU-1, 300 periods: extrapolation |dA| %.2e |dB| %.2e |dx| %.2e (%ld evaluations); DOPRI5 at 1e-11 "
              "|dA| %.2e |dB| %.2e (%ld)\n",
              eA, eB, ex, fast_evaluations, eA5, eB5, dopri_evaluations);
  EXPECT_LT(eA, 1e-8);
  EXPECT_LT(eB, 1e-8);
  EXPECT_LT(ex, 1e-8);
  EXPECT_LT(fast_evaluations, dopri_evaluations / 2);
}

// A map whose step proposal was reset integrates as a fresh one: the same numbers to the bit
// (DOPRI5 carries its step from call to call, extrapolation a halved one).
TEST(TvlqrPeriodMap, ResetStepProposalStartsAfresh) {
  const auto ref = test::su1Reference();
  for (const PeriodMapMethod method : {PeriodMapMethod::Extrapolation, PeriodMapMethod::Dopri5}) {
    PeriodMapOptions o = tvlqrPeriodMapDefaults();
    o.method = method;
    PeriodMap used(*ref->model(), o);
    Eigen::MatrixXd A(6, 6), B(6, 3), Af(6, 6), Bf(6, 3);
    Eigen::VectorXd x(6), xf(6);
    for (int k = 0; k < 40; ++k)
      used.jacobians(ref->states().col(k), ref->feedForward().col(k), ref->period(), x, A, B);
    const int k = 40;
    used.resetStepProposal();
    used.jacobians(ref->states().col(k), ref->feedForward().col(k), ref->period(), x, A, B);
    PeriodMap fresh(*ref->model(), o);
    fresh.jacobians(ref->states().col(k), ref->feedForward().col(k), ref->period(), xf, Af, Bf);
    EXPECT_TRUE(A == Af && B == Bf && x == xf) << static_cast<int>(method);
  }
}

// The design's period maps on 1, 2 and 3 threads: bit for bit the same A_k, B_k, gains and
// evaluation count (fixed chunks, each from a fresh step proposal, whichever thread takes it).
// DOPRI5 too, whose carried step would otherwise make a chunk depend on the one before it.
TEST(TvlqrPeriodMap, DesignIsTheSameForAnyThreadCount) {
  const auto ref = test::su1Reference();
  TvlqrOptions o;
  for (const PeriodMapMethod method : {PeriodMapMethod::Extrapolation, PeriodMapMethod::Dopri5}) {
    o.period_map.method = method;
    o.threads = 1;
    const Tvlqr one = designTvlqr(*ref, o);
    for (const int threads : {2, 3}) {
      o.threads = threads;
      const Tvlqr many = designTvlqr(*ref, o);
      ASSERT_EQ(many.ticks(), one.ticks());
      bool same = many.integrator_evaluations == one.integrator_evaluations && many.hold_defect == one.hold_defect;
      for (std::size_t k = 0; k < one.A.size(); ++k)
        same = same && many.A[k] == one.A[k] && many.B[k] == one.B[k] && many.K[k] == one.K[k] &&
               many.S[k] == one.S[k];
      EXPECT_TRUE(same) << threads << " threads, method " << static_cast<int>(method);
    }
  }
  o.threads = -1;
  EXPECT_THROW(designTvlqr(*ref, o), std::invalid_argument);
}

TEST(TvlqrPeriodMap, RefusesBadArguments) {
  const test::LinearSystem sys(Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Ones(2, 1));
  PeriodMap map(sys);
  Eigen::VectorXd x_next(2);
  EXPECT_THROW(map.map(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(1), 0.01, x_next), std::invalid_argument);
  EXPECT_THROW(map.map(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(1), 0.0, x_next), std::invalid_argument);
}

}  // namespace
