// The differentiable step: derivatives from central and forward differences against the exact
// Jet derivatives, RK4 against its own definition, parameter Jacobians, both dynamics paths.
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/step.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace armopt::dynamics {
namespace {

Eigen::VectorXd uniform(int n, double lo, double hi, std::mt19937& rng) {
  std::uniform_real_distribution<double> d(lo, hi);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = d(rng);
  return v;
}

// max|J_a - J_b| / max(1, max|J_b|): the measure of agreement.
double relativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

struct Jacobians {
  Eigen::VectorXd value;
  Eigen::MatrixXd A, B, P;
};

Jacobians continuous(DifferentiableStep& step, const Eigen::VectorXd& x, const Eigen::VectorXd& u) {
  Jacobians j{Eigen::VectorXd(step.nx()), Eigen::MatrixXd(step.nx(), step.nx()),
              Eigen::MatrixXd(step.nx(), step.nu()), Eigen::MatrixXd(step.nx(), step.np())};
  step.jacobian(x, u, j.value, j.A, j.B);
  Eigen::VectorXd v2(step.nx());
  step.parameterJacobian(x, u, v2, j.P);
  return j;
}

Jacobians discrete(DifferentiableStep& step, const Eigen::VectorXd& x, const Eigen::VectorXd& u, double h) {
  Jacobians j{Eigen::VectorXd(step.nx()), Eigen::MatrixXd(step.nx(), step.nx()),
              Eigen::MatrixXd(step.nx(), step.nu()), Eigen::MatrixXd(step.nx(), step.np())};
  step.stepJacobian(x, u, h, j.value, j.A, j.B, j.P);
  return j;
}

TEST(Step, CentralDifferencesMatchJetOnTheDefaultArm) {
  const Model model = defaultArm();
  DifferentiableStep fd(model, {DerivativeMethod::Central});
  DifferentiableStep jet(model, {DerivativeMethod::Jet});
  std::mt19937 rng(7);
  double worst = 0.0, worst_p = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd x = (Eigen::VectorXd(6) << uniform(3, -3.2, 3.2, rng), uniform(3, -4, 4, rng)).finished();
    const Eigen::VectorXd u = uniform(3, -20, 20, rng);
    const Jacobians a = continuous(fd, x, u), b = continuous(jet, x, u);
    EXPECT_LT((a.value - b.value).norm(), 1e-13 * std::max(1.0, b.value.norm()));
    worst = std::max({worst, relativeError(a.A, b.A), relativeError(a.B, b.B)});
    worst_p = std::max(worst_p, relativeError(a.P, b.P));
  }
  // The bar is 1e-7; central differences with h = eps^(1/3) max(1,|z|) reach ~1e-9.
  EXPECT_LT(worst, 1e-7);
  EXPECT_LT(worst_p, 1e-7);
}

TEST(Step, JetThroughRneaEqualsJetThroughTheForwardDynamics) {
  // Two exact routes that share no derivative algebra: Jets through RNEA with the identity
  // dqdd/dz = -M^-1 dtau/dz, and Jets pushed through ABA and the RK4 stages themselves.
  const Model model = defaultArm();
  DifferentiableStep fast(model, {DerivativeMethod::Jet});
  DifferentiableStep direct(model, {DerivativeMethod::JetDirect});
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd x = (Eigen::VectorXd(6) << uniform(3, -3.2, 3.2, rng), uniform(3, -4, 4, rng)).finished();
    const Eigen::VectorXd u = uniform(3, -20, 20, rng);
    const Jacobians a = continuous(fast, x, u), b = continuous(direct, x, u);
    // Both are exact; they differ by rounding through different operation orders.
    EXPECT_LT(relativeError(a.A, b.A), 1e-12);
    EXPECT_LT(relativeError(a.B, b.B), 1e-12);
    EXPECT_LT(relativeError(a.P, b.P), 1e-12);
    const Jacobians c = discrete(fast, x, u, 0.01), d = discrete(direct, x, u, 0.01);
    EXPECT_LT((c.value - d.value).norm(), 1e-14 * d.value.norm());
    EXPECT_LT(relativeError(c.A, d.A), 1e-12);
    EXPECT_LT(relativeError(c.B, d.B), 1e-12);
    EXPECT_LT(relativeError(c.P, d.P), 1e-12);
  }
}

TEST(Step, ForwardDifferencesAreFirstOrderAccurate) {
  const Model model = defaultArm();
  DifferentiableStep fd(model, {DerivativeMethod::Forward});
  DifferentiableStep jet(model, {DerivativeMethod::Jet});
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd x = (Eigen::VectorXd(6) << uniform(3, -3, 3, rng), uniform(3, -3, 3, rng)).finished();
    const Eigen::VectorXd u = uniform(3, -10, 10, rng);
    const Jacobians a = continuous(fd, x, u), b = continuous(jet, x, u);
    // Truncation h/2 |f''| with h = sqrt(eps) ~ 1.5e-8 times curvatures of order 1e2.
    EXPECT_LT(relativeError(a.A, b.A), 1e-5);
    EXPECT_LT(relativeError(a.B, b.B), 1e-5);
  }
}

TEST(Step, JetJacobianIsExactForALinearInput) {
  // qdd is affine in u: B's lower block is M^{-1}, so B u-columns from two accelerations match.
  const Model model = defaultArm();
  DifferentiableStep jet(model, {DerivativeMethod::Jet});
  Data data(model);
  const Eigen::VectorXd x = (Eigen::VectorXd(6) << 0.3, -0.4, 1.2, 0.5, -1.0, 2.0).finished();
  Eigen::VectorXd u = Eigen::VectorXd::Zero(3);
  const Jacobians j = continuous(jet, x, u);
  const Eigen::VectorXd qdd0 = aba(model, data, x.head(3), x.tail(3), u);
  for (int c = 0; c < 3; ++c) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(3);
    e[c] = 1.0;
    const Eigen::VectorXd qdd1 = aba(model, data, x.head(3), x.tail(3), e);
    EXPECT_LT((j.B.col(c).tail(3) - (qdd1 - qdd0)).norm(), 1e-12 * (qdd1 - qdd0).norm());
    EXPECT_EQ(j.B.col(c).head(3).norm(), 0.0);
  }
  // dqd/dqd = I exactly in the upper-right block.
  EXPECT_EQ((j.A.topRightCorner(3, 3) - Eigen::Matrix3d::Identity()).norm(), 0.0);
  EXPECT_EQ(j.A.topLeftCorner(3, 3).norm(), 0.0);
}

TEST(Step, Rk4StepAndItsJacobians) {
  const Model model = defaultArm();
  DifferentiableStep fd(model, {DerivativeMethod::Central});
  DifferentiableStep jet(model, {DerivativeMethod::Jet});
  const Eigen::VectorXd x = (Eigen::VectorXd(6) << 0.3, -1.0, 2.0, 1.0, -2.0, 0.5).finished();
  const Eigen::VectorXd u = (Eigen::VectorXd(3) << 3.0, -4.0, 1.0).finished();
  const double h = 0.01;
  // RK4 by its definition, from the continuous dynamics.
  Eigen::VectorXd k1(6), k2(6), k3(6), k4(6);
  fd.dynamics(x, u, k1);
  fd.dynamics(x + 0.5 * h * k1, u, k2);
  fd.dynamics(x + 0.5 * h * k2, u, k3);
  fd.dynamics(x + h * k3, u, k4);
  const Eigen::VectorXd expected = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  Eigen::VectorXd xn(6);
  fd.step(x, u, h, xn);
  EXPECT_LT((xn - expected).norm(), 1e-15 * expected.norm() * 10);
  const Jacobians a = discrete(fd, x, u, h), b = discrete(jet, x, u, h);
  EXPECT_LT((a.value - xn).norm(), 1e-15 * 10 * xn.norm());
  EXPECT_LT((b.value - xn).norm(), 1e-15 * 10 * xn.norm());
  EXPECT_LT(relativeError(a.A, b.A), 1e-7);
  EXPECT_LT(relativeError(a.B, b.B), 1e-7);
  EXPECT_LT(relativeError(a.P, b.P), 1e-7);
  // For small h, Phi_x ~ I + h A: a check of the Jet step against the Jet continuous Jacobian.
  const Jacobians c = continuous(jet, x, u);
  const Eigen::MatrixXd approx = Eigen::MatrixXd::Identity(6, 6) + h * c.A;
  EXPECT_LT((b.A - approx).cwiseAbs().maxCoeff(), 0.5 * h * h * (c.A * c.A).cwiseAbs().maxCoeff() * 1.5 + 1e-12);
}

TEST(Step, ParametersChangeTheDynamicsWithoutTouchingTheModel) {
  const Model model = defaultArm();
  DifferentiableStep step(model, {DerivativeMethod::Jet});
  ASSERT_EQ(step.np(), 4);  // three densities and one shared friction
  const Eigen::VectorXd x = (Eigen::VectorXd(6) << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6).finished();
  const Eigen::VectorXd u = (Eigen::VectorXd(3) << 1.0, 2.0, 3.0).finished();
  Eigen::VectorXd p = step.nominalParameters();
  p[1] *= 1.5;
  p[3] = 0.7;
  step.setParameters(p);
  Eigen::VectorXd xdot(6);
  step.dynamics(x, u, xdot);
  Model changed = model;
  changed.links[1].density *= 1.5;
  changed.friction = {0.7};
  Data data(changed);
  const Eigen::VectorXd qdd = aba(changed, data, x.head(3), x.tail(3), u);
  EXPECT_LT((xdot.tail(3) - qdd).norm(), 1e-13 * qdd.norm());
  EXPECT_EQ(model.links[1].density, 2700.0);
  // Per-joint friction layout.
  DifferentiableStep per_joint(model, {DerivativeMethod::Central, DynamicsPath::Reduced, true});
  EXPECT_EQ(per_joint.np(), 6);
  EXPECT_THROW(step.setParameters(Eigen::VectorXd::Zero(5)), std::invalid_argument);
}

// Non-physical parameters are refused by name (docs/formats.md, Limits) instead of giving NaN;
// the smallest positive density and zero friction are physical.
TEST(Step, NonPhysicalParametersAreRefused) {
  const Model model = defaultArm();
  DifferentiableStep step(model, {DerivativeMethod::Jet});
  const Eigen::VectorXd nominal = step.nominalParameters();
  auto refused = [&](int index, double value, const std::string& words) {
    Eigen::VectorXd p = nominal;
    p[index] = value;
    try {
      step.setParameters(p);
      ADD_FAILURE() << "parameter " << index << " = " << value << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    EXPECT_EQ(step.parameters(), nominal) << "a refused set must leave the parameters as they were";
  };
  refused(1, -5.0, "density 2 = -5.0 is not physical");
  refused(1, 0.0, "density 2 = 0.0");
  refused(0, std::nan(""), "density 1 = nan");
  refused(2, std::numeric_limits<double>::infinity(), "density 3 = inf");
  refused(3, -0.1, "friction 1 = -0.1");
  refused(3, std::nan(""), "friction 1 = nan");
  Eigen::VectorXd p = nominal;
  p[1] = std::numeric_limits<double>::denorm_min();
  p[3] = 0.0;
  EXPECT_NO_THROW(step.setParameters(p));
}

TEST(Step, ConstraintPathGivesTheSameDerivatives) {
  const Model model = defaultArm();
  DifferentiableStep reduced(model, {DerivativeMethod::Jet, DynamicsPath::Reduced});
  DifferentiableStep constraint(model, {DerivativeMethod::JetDirect, DynamicsPath::Constraint});
  std::mt19937 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd x = (Eigen::VectorXd(6) << uniform(3, -3, 3, rng), uniform(3, -3, 3, rng)).finished();
    const Eigen::VectorXd u = uniform(3, -10, 10, rng);
    const Jacobians a = continuous(reduced, x, u), b = continuous(constraint, x, u);
    EXPECT_LT(relativeError(a.A, b.A), 1e-10);
    EXPECT_LT(relativeError(a.B, b.B), 1e-10);
    EXPECT_LT(relativeError(a.P, b.P), 1e-10);
  }
}

TEST(Step, DifferenceStepIsExactlyRepresentableAndScaled) {
  for (double z : {0.0, 1e-3, 0.7, -3.0, 2700.0, 1e6}) {
    const double h = DifferentiableStep::differenceStep(z, DerivativeMethod::Central);
    EXPECT_EQ((z + h) - z, h);
    EXPECT_NEAR(h / std::max(1.0, std::abs(z)), std::cbrt(2.220446049250313e-16), 1e-7);
  }
}

TEST(Step, RefusesWrongSizes) {
  const Model model = defaultArm();
  DifferentiableStep step(model);
  Eigen::VectorXd xdot(6);
  EXPECT_THROW(step.dynamics(Eigen::VectorXd::Zero(5), Eigen::VectorXd::Zero(3), xdot), std::invalid_argument);
  EXPECT_THROW(derivativeMethodFromString("spline"), std::invalid_argument);
}

}  // namespace
}  // namespace armopt::dynamics
