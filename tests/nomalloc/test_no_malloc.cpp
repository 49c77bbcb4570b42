// Proves that the differentiable step, the dynamics algorithms and the integrators allocate
// nothing per call, in the library exactly as it is built and installed (this executable links
// armopt::dynamics; nothing is recompiled with other flags).
//
// The count sits under every allocator (tests/allocation_counter.hpp says how): Eigen's heap
// matrices, operator new and any C code all pass through it.
#include "armopt/core/integrators.hpp"
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_derivatives.hpp"
#include "armopt/dynamics/step.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "allocation_counter.hpp"  // after the standard headers: its definitions match their declarations

namespace armopt::dynamics {
namespace {

using armopt::test::allocationsDuring;

class NoMalloc : public ::testing::TestWithParam<DerivativeMethod> {};

TEST_P(NoMalloc, DifferentiableStepAllocatesNothingPerCall) {
  const Model model = defaultArm();
  DifferentiableStep step(model, {GetParam()});
  Eigen::VectorXd x = (Eigen::VectorXd(6) << 0.3, -1.0, 2.0, 1.0, -2.0, 0.5).finished();
  Eigen::VectorXd u = (Eigen::VectorXd(3) << 3.0, -4.0, 1.0).finished();
  Eigen::VectorXd xdot(6), xn(6);
  Eigen::MatrixXd A(6, 6), B(6, 3), P(6, 4), Px(6, 6), Pu(6, 3), Pp(6, 4);
  Eigen::VectorXd p = step.nominalParameters();
  const long count = allocationsDuring([&] {
    for (int k = 0; k < 3; ++k) {
      step.dynamics(x, u, xdot);
      step.jacobian(x, u, xdot, A, B);
      step.parameterJacobian(x, u, xdot, P);
      step.step(x, u, 0.01, xn);
      step.stepJacobian(x, u, 0.01, xn, Px, Pu);
      step.stepJacobian(x, u, 0.01, xn, Px, Pu, Pp);
      step.setParameters(p);
      x[0] += 0.1;
    }
  });
  EXPECT_EQ(count, 0);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, NoMalloc,
                         ::testing::Values(DerivativeMethod::Central, DerivativeMethod::Forward,
                                           DerivativeMethod::Jet, DerivativeMethod::JetDirect),
                         [](const ::testing::TestParamInfo<DerivativeMethod>& info) {
                           switch (info.param) {
                             case DerivativeMethod::Central: return std::string("Central");
                             case DerivativeMethod::Forward: return std::string("Forward");
                             case DerivativeMethod::Jet: return std::string("Jet");
                             case DerivativeMethod::JetDirect: return std::string("JetDirect");
                           }
                           return std::string("Unknown");
                         });

TEST(NoMallocAlgorithms, ReducedAndConstraintPathsAllocateNothing) {
  const Model model = defaultArm();
  Data data(model);
  const Eigen::VectorXd q = (Eigen::VectorXd(3) << 0.3, -1.0, 2.0).finished();
  const Eigen::VectorXd qd = (Eigen::VectorXd(3) << 1.0, -2.0, 0.5).finished();
  const Eigen::VectorXd u = (Eigen::VectorXd(3) << 3.0, -4.0, 1.0).finished();
  RneaDerivativeWorkspace<double> rnea(model);
  Eigen::MatrixXd dtau(3, 6);
  // And a 5-link chain: the analytic derivatives' run-time lane count (3 links: compile time).
  Model five = defaultArm();
  while (five.links.size() < 5) five.links.push_back(five.links.back());
  five.friction = {0.1};
  Data data5(five);
  RneaDerivativeWorkspace<double> rnea5(five);
  Eigen::MatrixXd dtau5(5, 10);
  const Eigen::VectorXd z5 = Eigen::VectorXd::Constant(5, 0.3);
  const long count = allocationsDuring([&] {
    aba(model, data, q, qd, u);
    constraintDynamics(model, data, q, qd, u);
    inverseDynamics(model, data, q, qd, data.qdd);
    jointReactions(model, data);
    inverseDynamicsDerivatives(model, data, rnea, q, qd, u, dtau);
    inverseDynamicsDerivatives(five, data5, rnea5, z5, z5, z5, dtau5);
    inverseDynamicsDerivativesFromBias(model, data, rnea, qd, u, dtau);
  });
  EXPECT_EQ(count, 0);
}

TEST(NoMallocAlgorithms, TheCountSeesEveryAllocator) {
  // Each kind of allocation must be counted, or the zeros above prove nothing. The volatile sink
  // keeps the optimizer from eliding the allocations it can see through.
  volatile double sink = 0.0;
  EXPECT_EQ(allocationsDuring([&] {
              Eigen::VectorXd v = Eigen::VectorXd::Constant(100, 1.0);  // Eigen: aligned_malloc
              sink = sink + v.sum();
            }),
            1);
  EXPECT_EQ(allocationsDuring([&] {
              std::vector<double> w(100, 1.0);  // operator new
              sink = sink + w[50];
            }),
            1);
  EXPECT_GE(allocationsDuring([&] {
              std::string s(200, 'x');  // beyond the small-string buffer
              sink = sink + s.size();
            }),
            1);
  EXPECT_EQ(allocationsDuring([] {}), 0);
}

// After construction, stepping allocates nothing: the integrators run the arm's dynamics (aba,
// itself allocation-free) with outputs and breakpoints.
TEST(NoMallocIntegrators, Dopri5AndRk4AllocateNothingWhileStepping) {
  armopt::dynamics::Model model = armopt::dynamics::defaultArm();
  armopt::dynamics::Data data(model);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(3);
  auto rhs = [&](double t, const Eigen::VectorXd& x, Eigen::VectorXd& xd) {
    u[1] = t < 0.5 ? 1.0 : -1.0;
    xd.head(3) = x.tail(3);
    xd.tail(3) = armopt::dynamics::aba(model, data, x.head(3), x.tail(3), u);
  };
  armopt::core::Dopri5 solver(6);
  armopt::core::RungeKutta4 rk(6);
  Eigen::VectorXd x(6);
  x << 0.3, -0.5, 2.0, 1.0, -2.0, 0.5;
  const std::vector<double> outs{0.1, 0.25, 0.5, 0.9};
  const std::vector<double> bps{0.5};
  double sum = 0.0;
  const long count = allocationsDuring([&] {
    solver.integrate(rhs, 0.0, 1.0, x, outs, [&](double, const Eigen::VectorXd& y) { sum += y[0]; }, bps);
    rk.integrate(rhs, 1.0, 1.5, 50, x);
  });
  EXPECT_EQ(count, 0);
  EXPECT_TRUE(x.allFinite());
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace armopt::dynamics
