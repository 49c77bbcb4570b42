// The double integrator x'' = u against closed-form optima.

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/nlopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;

namespace {

using oc::testing::restToRest;  // u* = 6 - 12 t, J* = 12

oc::Problem with_control_bound(oc::Problem p, double umax) {
  p.u_lower = Eigen::VectorXd::Constant(1, -umax);
  p.u_upper = Eigen::VectorXd::Constant(1, umax);
  return p;
}

oc::Result ipopt(const oc::Transcription& tr, oc::IpoptOptions o = {}) {
  return oc::solveIpopt(tr, tr.initialGuess(), o);
}

const oc::testing::DoubleIntegrator di;

}  // namespace

TEST(DoubleIntegrator, TrapezoidalCostConvergesAtSecondOrder) {
  double err[3];
  const int N[3] = {10, 20, 40};
  for (int i = 0; i < 3; ++i) {
    const oc::TrapezoidalCollocation tr(di, restToRest(), N[i]);
    const oc::Result r = ipopt(tr);
    ASSERT_TRUE(r.success) << r.status;
    err[i] = std::abs(r.cost - 12.0);
    std::printf("trapezoidal N=%d: J = %.12f, |J - 12| = %.3e, %d iterations\n", N[i], r.cost, err[i], r.iterations);
  }
  for (int i = 0; i < 2; ++i) {
    const double order = std::log2(err[i] / err[i + 1]);
    EXPECT_GT(order, 1.8) << "N = " << N[i] << " -> " << N[i + 1];
    EXPECT_LT(order, 2.2) << "N = " << N[i] << " -> " << N[i + 1];
  }
}

TEST(DoubleIntegrator, HermiteSimpsonIsExact) {
  for (int N : {5, 10, 20}) {
    const oc::HermiteSimpsonCollocation tr(di, restToRest(), N);
    const oc::Result r = ipopt(tr);
    ASSERT_TRUE(r.success) << r.status;
    EXPECT_NEAR(r.cost, 12.0, 1e-8) << "N = " << N;
    EXPECT_LT(r.max_defect, 1e-10);
    ASSERT_EQ(r.trajectory.t.size(), 2 * N + 1);
    for (Eigen::Index j = 0; j < r.trajectory.t.size(); ++j) {
      const double t = r.trajectory.t(j);
      EXPECT_NEAR(r.trajectory.u(0, j), 6.0 - 12.0 * t, 1e-6) << "t = " << t;
      EXPECT_NEAR(r.trajectory.x(0, j), 3.0 * t * t - 2.0 * t * t * t, 1e-8) << "t = " << t;
    }
  }
}

TEST(DoubleIntegrator, NonUniformMeshHermiteSimpsonIsExact) {
  const oc::HermiteSimpsonCollocation tr(di, restToRest(), oc::Mesh({1.0, 3.0, 0.5, 2.0, 1.0}));
  const oc::Result r = ipopt(tr);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.cost, 12.0, 1e-8);
  for (Eigen::Index j = 0; j < r.trajectory.t.size(); ++j)
    EXPECT_NEAR(r.trajectory.u(0, j), 6.0 - 12.0 * r.trajectory.t(j), 1e-6);
}

TEST(DoubleIntegrator, LimitedMemoryHessianConverges) {
  const oc::HermiteSimpsonCollocation tr(di, restToRest(), 10);
  oc::IpoptOptions o;
  o.hessian = oc::HessianMode::LimitedMemory;
  const oc::Result r = ipopt(tr, o);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_EQ(r.hessian, "limited-memory");
  EXPECT_NEAR(r.cost, 12.0, 1e-6);
}

TEST(DoubleIntegrator, ExactHessianIsReportedAsExact) {
  const oc::HermiteSimpsonCollocation tr(di, restToRest(), 5);
  EXPECT_EQ(ipopt(tr).hessian, "exact");
}

// Minimum time with |u| <= 1 from rest at 0 to rest at 1: bang-bang, T* = 2. With N even the switch
// falls on a knot; Hermite-Simpson then gives T = 2 exactly (its velocity at the switching knot is
// off, 29h/6 instead of 5h for N = 10, but Simpson's rule still gets the distance right), while
// the trapezoidal T_N - 2 falls at second order (about 2/N^2).
TEST(DoubleIntegrator, MinimumTimeBangBang) {
  oc::Problem p = with_control_bound(restToRest(), 1.0);
  p.free_time = oc::FreeTime{0.5, 5.0};
  p.cost = {0.0, 1.0, 0.0};
  double trap_error[2];
  const int N[2] = {10, 40};
  for (int i = 0; i < 2; ++i) {
    const oc::TrapezoidalCollocation trap(di, p, N[i]);
    const oc::HermiteSimpsonCollocation hs(di, p, N[i]);
    const oc::Result a = ipopt(trap), b = ipopt(hs);
    std::printf("minimum time N=%d: trapezoidal T = %.12f (%d iterations), hermite-simpson T = %.12f (%d iterations)\n",
                N[i], a.duration, a.iterations, b.duration, b.iterations);
    ASSERT_TRUE(a.success) << a.status;
    ASSERT_TRUE(b.success) << b.status;
    EXPECT_NEAR(b.duration, 2.0, 1e-6);
    EXPECT_NEAR(b.cost, b.duration, 1e-12);
    trap_error[i] = a.duration - 2.0;
    EXPECT_GT(trap_error[i], 0.0);
    EXPECT_LT(trap_error[i], 3.0 / (N[i] * N[i]));
  }
  const double order = std::log(trap_error[0] / trap_error[1]) / std::log(4.0);
  EXPECT_GT(order, 1.8);
  EXPECT_LT(order, 2.2);
}

// Cost 2.25 T + integral u^2: for each T the best effort is 12/T^3, so T* = (36/2.25)^(1/4) = 2,
// J* = 4.5 + 1.5 = 6. Hermite-Simpson is exact for it at any N.
TEST(DoubleIntegrator, FreeTimeWithEffortHasClosedForm) {
  oc::Problem p = restToRest();
  p.free_time = oc::FreeTime{0.5, 5.0, 1.0};
  p.cost = {1.0, 2.25, 0.0};
  const oc::HermiteSimpsonCollocation tr(di, p, 8);
  const oc::Result r = ipopt(tr);
  ASSERT_TRUE(r.success) << r.status;
  EXPECT_NEAR(r.duration, 2.0, 1e-8);
  EXPECT_NEAR(r.cost, 6.0, 1e-8);
  EXPECT_NEAR(r.trajectory.t(r.trajectory.t.size() - 1), 2.0, 1e-8);
}

// Minimum peak |u| in T = 1: bang-bang with |u| = 4.
TEST(DoubleIntegrator, MinimumPeak) {
  oc::Problem p = restToRest();
  p.cost = {0.0, 0.0, 1.0};
  for (int N : {10, 40}) {
    const oc::HermiteSimpsonCollocation tr(di, p, N);
    const oc::Result r = ipopt(tr);
    std::printf("minimum peak N=%d: s = %.12f, %s\n", N, r.cost, r.status.c_str());
    ASSERT_TRUE(r.success) << r.status;
    EXPECT_NEAR(r.cost, 4.0, 1e-6);
    EXPECT_LE(r.trajectory.u.cwiseAbs().maxCoeff(), r.cost + 1e-8);
  }
}

// Reaching 1 needs |u| >= 4 somewhere; |u| <= 0.1 reaches at most 0.025.
TEST(DoubleIntegrator, InfeasibleIsReportedAsInfeasible) {
  const oc::HermiteSimpsonCollocation tr(di, with_control_bound(restToRest(), 0.1), 10);
  const oc::Result r = ipopt(tr);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.status, "Infeasible_Problem_Detected");
  EXPECT_GT(r.max_violation, 1e-2);
}

TEST(DoubleIntegrator, NloptSlsqpAgreesWithIpopt) {
  const oc::Problem p = with_control_bound(restToRest(), 5.0);  // the bound is active near t = 0, 1
  const oc::TrapezoidalCollocation trap(di, p, 10);
  const oc::HermiteSimpsonCollocation hs(di, p, 10);
  for (const oc::Transcription* tr : {static_cast<const oc::Transcription*>(&trap),
                                      static_cast<const oc::Transcription*>(&hs)}) {
    const oc::Result a = ipopt(*tr);
    const oc::Result b = oc::solveNlopt(*tr, tr->initialGuess());
    std::printf("%s N=10, |u| <= 5: ipopt J = %.12f (%d iterations), %s J = %.12f (%s, %d evaluations)\n",
                tr->name().c_str(), a.cost, a.iterations, b.solver.c_str(), b.cost, b.status.c_str(), b.iterations);
    ASSERT_TRUE(a.success) << a.status;
    ASSERT_TRUE(b.success) << b.status << " " << b.detail;
    EXPECT_NEAR(a.cost, b.cost, 1e-7 * a.cost);
    EXPECT_LT((a.trajectory.u - b.trajectory.u).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT(b.max_violation, 1e-7);
  }
}

TEST(DoubleIntegrator, NloptAuglagAgreesWithIpopt) {
  const oc::HermiteSimpsonCollocation tr(di, restToRest(), 5);
  oc::NloptOptions o;
  o.algorithm = "AUGLAG";
  const oc::Result b = oc::solveNlopt(tr, tr.initialGuess(), o);
  std::printf("%s N=5: J = %.12f (%s, %d evaluations, %.3f s)\n", b.solver.c_str(), b.cost, b.status.c_str(),
              b.iterations, b.solve_seconds);
  ASSERT_TRUE(b.success) << b.status << " " << b.detail;
  EXPECT_NEAR(b.cost, 12.0, 1e-4);
}

// docs/formats.md, Limits: LD_SLSQP is refused above NloptOptions::max_slsqp_variables free
// variables (its dense subproblems cannot be interrupted by maxtime) and runs at the cap.
TEST(DoubleIntegrator, NloptSlsqpVariableCapAtItsBoundary) {
  const oc::TrapezoidalCollocation tr(di, with_control_bound(restToRest(), 5.0), 10);
  oc::NloptOptions o;
  EXPECT_EQ(o.max_slsqp_variables, 400);
  EXPECT_EQ(o.max_seconds, 60.0);
  o.max_slsqp_variables = 1;
  int n = 0;
  try {
    oc::solveNlopt(tr, tr.initialGuess(), o);
    FAIL() << "expected a refusal";
  } catch (const std::invalid_argument& e) {
    ASSERT_EQ(std::sscanf(e.what(), "solveNlopt: LD_SLSQP on %d free variables", &n), 1) << e.what();
    EXPECT_NE(std::string(e.what()).find("cap of 1"), std::string::npos) << e.what();
  }
  ASSERT_GT(n, 1);
  o.max_slsqp_variables = n - 1;
  EXPECT_THROW(oc::solveNlopt(tr, tr.initialGuess(), o), std::invalid_argument);
  o.max_slsqp_variables = n;
  EXPECT_TRUE(oc::solveNlopt(tr, tr.initialGuess(), o).success);
}
