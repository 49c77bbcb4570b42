// LQR for linear systems and at equilibria of the arm, the zero-order-hold discretization, the
// equilibrium refusals, and the sampled region of attraction (its determinism across threads).
//
// Tolerances: the Riccati residual bar 1e-10 is the issue's; agreements of two exact computations
// are bounded by their rounding (stated per test); comparisons with an integrator by its
// tolerance; comparisons across step sizes by the order of the approximation.
#include "armopt/control/lqr.hpp"
#include "armopt/control/region_of_attraction.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "control/helpers.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

namespace armopt::control {
namespace {

using dynamics::Model;

using armopt::control::test::gaussian;
using armopt::control::test::scientific;
using armopt::control::test::thrownMessage;
using armopt::control::test::relative;

// The default arm upright: joint 2 turned +90 degrees lifts link 2 (and link 3 in line) above it.
Eigen::VectorXd upright() {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(6);  // not a comma initializer: GCC 12 warns falsely (-Wmaybe-uninitialized) on it
  x[1] = std::numbers::pi / 2;
  return x;
}

Eigen::MatrixXd armQ() {
  // Angles weighted 10x the rates: a stiff hold of the pose, moderate damping.
  return (Eigen::VectorXd(6) << 10, 10, 10, 1, 1, 1).finished().asDiagonal();
}
Eigen::MatrixXd armR() { return Eigen::MatrixXd::Identity(3, 3); }

// ---------------------------------------------------------------------------------------------
// Zero-order hold.

TEST(ZeroOrderHold, DoubleIntegratorClosedForm) {
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double h = 0.05;
  const ZeroOrderHold d = zeroOrderHold(A, B, h);
  Eigen::MatrixXd Ad(2, 2), Bd(2, 1);
  Ad << 1, h, 0, 1;
  Bd << h * h / 2, h;
  // expm of a nilpotent matrix by scaling and squaring: exact up to a few roundings.
  EXPECT_LT(relative(d.A, Ad), 1e-15);
  EXPECT_LT(relative(d.B, Bd), 1e-15);
  EXPECT_THROW(zeroOrderHold(A, B, 0.0), std::invalid_argument);
  EXPECT_THROW(zeroOrderHold(A, B, std::nan("")), std::invalid_argument);
}

// x(h) of xdot = A x + B u (u held) from x0 by DOPRI5 at rtol 1e-12.
Eigen::VectorXd integrateLinear(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::VectorXd& x0,
                                const Eigen::VectorXd& u, double h) {
  core::Dopri5Options o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  core::Dopri5 dopri(static_cast<int>(A.rows()), o);
  Eigen::VectorXd x = x0;
  const Eigen::VectorXd Bu = B * u;
  dopri.integrate([&](double, const Eigen::VectorXd& xs, Eigen::VectorXd& xdot) { xdot.noalias() = A * xs + Bu; }, 0.0,
                  h, x);
  return x;
}

TEST(ZeroOrderHold, MatchesAnIntegrationOfTheLinearSystem) {
  // Each column of [A_d B_d] is one integration: x0 = e_i, u = 0, or x0 = 0, u = e_j. DOPRI5 at
  // rtol 1e-12 with ||expm(A s)|| = O(1) over the period keeps the global error within ~10 rtol
  // of the state's size; the exponential itself is good to ~1e-15. Bound: 1e-10 relative to
  // the largest column entry, 100x over the integrator's error.
  std::mt19937 rng(9);
  const Model model = dynamics::defaultArm();
  dynamics::DifferentiableStep step(model, {dynamics::DerivativeMethod::Jet});
  Eigen::VectorXd f(6);
  Eigen::MatrixXd A_arm(6, 6), B_arm(6, 3);
  step.jacobian(upright(), holdingTorque(model, upright().head(3)), f, A_arm, B_arm);
  struct Case {
    Eigen::MatrixXd A, B;
    double h;
  };
  const std::vector<Case> cases = {{gaussian(4, 4, rng), gaussian(4, 2, rng), 0.1},
                                   {gaussian(5, 5, rng), gaussian(5, 1, rng), 0.37},
                                   {A_arm, B_arm, 0.01},
                                   {A_arm, B_arm, 0.1}};
  double worst = 0;
  for (const Case& c : cases) {
    const Eigen::Index n = c.A.rows(), m = c.B.cols();
    const ZeroOrderHold d = zeroOrderHold(c.A, c.B, c.h);
    Eigen::MatrixXd AB(n, n + m), integrated(n, n + m);
    AB << d.A, d.B;
    for (Eigen::Index i = 0; i < n; ++i)
      integrated.col(i) = integrateLinear(c.A, c.B, Eigen::VectorXd::Unit(n, i), Eigen::VectorXd::Zero(m), c.h);
    for (Eigen::Index j = 0; j < m; ++j)
      integrated.col(n + j) = integrateLinear(c.A, c.B, Eigen::VectorXd::Zero(n), Eigen::VectorXd::Unit(m, j), c.h);
    const double error = (AB - integrated).cwiseAbs().maxCoeff() / AB.cwiseAbs().maxCoeff();
    EXPECT_LT(error, 1e-10) << "n = " << n << ", h = " << c.h;
    worst = std::max(worst, error);
  }
  RecordProperty("worst_zoh_vs_dopri5", scientific(worst));
}

// ---------------------------------------------------------------------------------------------
// LQR at equilibria of the arm.

TEST(ArmLqr, ContinuousAtTheUprightPose) {
  const Model model = dynamics::defaultArm();
  const EquilibriumLqr lqr = linearQuadraticRegulator(model, upright(), armQ(), armR());
  // u* is the holding torque and x* is an equilibrium under it (RNEA at rest vs ABA: rounding).
  EXPECT_LT((lqr.u_equilibrium - holdingTorque(model, upright().head(3))).norm(), 1e-15);
  dynamics::DifferentiableStep step(model, {dynamics::DerivativeMethod::Jet});
  Eigen::VectorXd f(6);
  step.dynamics(lqr.x_equilibrium, lqr.u_equilibrium, f);
  EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_EQ(lqr.K.rows(), 3);
  ASSERT_EQ(lqr.K.cols(), 6);
  EXPECT_FALSE(lqr.discrete());
  // The upright arm is unstable open loop, stable closed loop.
  EXPECT_GT(sortedEigenvalues(lqr.A).real().maxCoeff(), 1.0);
  ASSERT_EQ(lqr.closed_loop_eigenvalues.size(), 6);
  for (Eigen::Index i = 0; i < 6; ++i) EXPECT_LT(lqr.closed_loop_eigenvalues[i].real(), 0.0) << i;
  for (Eigen::Index i = 1; i < 6; ++i) {
    const auto a = lqr.closed_loop_eigenvalues[i - 1], b = lqr.closed_loop_eigenvalues[i];
    EXPECT_TRUE(a.real() < b.real() || (a.real() == b.real() && a.imag() <= b.imag())) << "sorted by (re, im)";
  }
  EXPECT_LE(lqr.riccati_residual, 1e-10);
  EXPECT_LE(careResidual(lqr.A, lqr.B, armQ(), armR(), lqr.S), 1e-10);
  // K = R^-1 B'S exactly as defined, and the closed loop is the one reported.
  EXPECT_LT(relative(lqr.K, armR().llt().solve(lqr.B.transpose() * lqr.S)), 1e-14);
  EXPECT_LT((sortedEigenvalues(lqr.A - lqr.B * lqr.K) - lqr.closed_loop_eigenvalues).norm(), 1e-12);
  // The second method, Newton from Bass' gain, against the plain sign function (without the
  // Newton refinement, so that the two share no algebra): the closed loop's slowest pole is at
  // -0.64, so the equation is well conditioned and both are accurate to ~1e-14; bound 1e-12.
  EquilibriumLqrOptions newton, plain;
  newton.care.method = CareMethod::Newton;
  plain.care.refinement_steps = 0;
  const EquilibriumLqr other = linearQuadraticRegulator(model, upright(), armQ(), armR(), newton);
  const EquilibriumLqr unrefined = linearQuadraticRegulator(model, upright(), armQ(), armR(), plain);
  EXPECT_LT(relative(other.S, unrefined.S), 1e-12);
  EXPECT_LT(relative(other.S, lqr.S), 1e-12);
  RecordProperty("riccati_residual", scientific(lqr.riccati_residual));
  RecordProperty("newton_vs_plain_sign", scientific(relative(other.S, unrefined.S)));
  RecordProperty("plain_sign_residual", scientific(unrefined.riccati_residual));
  RecordProperty("slowest_pole", scientific(lqr.closed_loop_eigenvalues.real().maxCoeff()));
}

TEST(ArmLqr, ContinuousAtAGeneralPoseAndHanging) {
  const Model model = dynamics::defaultArm();
  for (const Eigen::VectorXd& x : {(Eigen::VectorXd(6) << 0.3, 0.8, -0.6, 0, 0, 0).finished(),
                                   (Eigen::VectorXd(6) << 0.0, -std::numbers::pi / 2, 0.0, 0, 0, 0).finished()}) {
    const EquilibriumLqr lqr = linearQuadraticRegulator(model, x, armQ(), armR());
    EXPECT_LE(lqr.riccati_residual, 1e-10);
    EXPECT_LT(lqr.closed_loop_eigenvalues.real().maxCoeff(), 0.0);
    // control() is u* - K (x - x*): u* at x*, linear around it.
    EXPECT_EQ(lqr.control(x), lqr.u_equilibrium);
    const Eigen::VectorXd dx = Eigen::VectorXd::LinSpaced(6, 0.01, 0.06);
    EXPECT_LT((lqr.control(x + dx) - (lqr.u_equilibrium - lqr.K * dx)).norm(), 1e-13);
  }
}

TEST(ArmLqr, DiscreteAtAControllerPeriod) {
  const Model model = dynamics::defaultArm();
  const double h = 0.01;
  const EquilibriumLqr lqr = discreteTimeLinearQuadraticRegulator(model, upright(), h, armQ(), armR());
  EXPECT_TRUE(lqr.discrete());
  EXPECT_EQ(lqr.period, h);
  const ZeroOrderHold zoh = zeroOrderHold(lqr.A, lqr.B, h);
  EXPECT_EQ(lqr.A_d, zoh.A);
  EXPECT_EQ(lqr.B_d, zoh.B);
  for (Eigen::Index i = 0; i < 6; ++i) EXPECT_LT(std::abs(lqr.closed_loop_eigenvalues[i]), 1.0) << i;
  EXPECT_LE(lqr.riccati_residual, 1e-10);
  EXPECT_LE(dareResidual(lqr.A_d, lqr.B_d, armQ(), armR(), lqr.S), 1e-10);
  const Eigen::MatrixXd BtS = lqr.B_d.transpose() * lqr.S;
  EXPECT_LT(relative(lqr.K, (armR() + BtS * lqr.B_d).llt().solve(BtS * lqr.A_d)), 1e-13);
  EquilibriumLqrOptions newton;
  newton.dare.method = DareMethod::Newton;
  const EquilibriumLqr other = discreteTimeLinearQuadraticRegulator(model, upright(), h, armQ(), armR(), newton);
  EXPECT_LT(relative(other.S, lqr.S), 1e-12);
  RecordProperty("riccati_residual", scientific(lqr.riccati_residual));
  RecordProperty("newton_agreement", scientific(relative(other.S, lqr.S)));
  RecordProperty("largest_pole_modulus", scientific(lqr.closed_loop_eigenvalues.cwiseAbs().maxCoeff()));
}

TEST(ArmLqr, DiscreteTendsToContinuousAtFirstOrderInThePeriod) {
  // Per-step weights Q h, R h make the sum a rectangle rule for the integral; the ZOH plant is
  // exact; so K_d(h) = K_c + O(h), and halving h halves the gap (the ratio tends to 2).
  const Model model = dynamics::defaultArm();
  const EquilibriumLqr c = linearQuadraticRegulator(model, upright(), armQ(), armR());
  double previous_gap = 0;
  for (double h : {4e-3, 2e-3, 1e-3}) {
    const EquilibriumLqr d = discreteTimeLinearQuadraticRegulator(model, upright(), h, armQ() * h, armR() * h);
    const double gap = relative(d.K, c.K);
    if (previous_gap > 0) {
      EXPECT_GT(previous_gap / gap, 1.8) << h;
      EXPECT_LT(previous_gap / gap, 2.2) << h;
    }
    previous_gap = gap;
  }
  EXPECT_LT(previous_gap, 1e-2);
}

TEST(ArmLqr, RefusesWhatIsNotAnEquilibrium) {
  const Model model = dynamics::defaultArm();
  Eigen::VectorXd moving = upright();
  moving[4] = 0.1;
  std::string m = thrownMessage([&] { linearQuadraticRegulator(model, moving, armQ(), armR()); });
  EXPECT_NE(m.find("qd2 = 0.1 is not an equilibrium"), std::string::npos) << m;
  EXPECT_NE(m.find("set qd = 0"), std::string::npos) << m;
  // Even a tiny qd is motion, refused before anything is computed.
  moving[4] = 1e-14;
  EXPECT_NE(thrownMessage([&] {
              discreteTimeLinearQuadraticRegulator(model, moving, 0.01, armQ(), armR());
            }).find("not an equilibrium"),
            std::string::npos);
  // A given torque that does not hold the pose: the message gives the one that does.
  const Eigen::VectorXd pose = (Eigen::VectorXd(6) << 0.3, 0.8, -0.6, 0, 0, 0).finished();
  const Eigen::VectorXd hold = holdingTorque(model, pose.head(3));
  EquilibriumLqrOptions o;
  o.u_equilibrium = hold + Eigen::VectorXd::Constant(3, 1e-3);
  m = thrownMessage([&] { linearQuadraticRegulator(model, pose, armQ(), armR(), o); });
  EXPECT_NE(m.find("does not hold the arm"), std::string::npos) << m;
  EXPECT_NE(m.find("the holding torque there is"), std::string::npos) << m;
  // The holding torque itself, given, is accepted (f ~ 1e-15), and so is one off by far less
  // than 1e-9 rad/s^2 in effect.
  o.u_equilibrium = hold;
  EXPECT_NO_THROW(linearQuadraticRegulator(model, pose, armQ(), armR(), o));
  o.u_equilibrium = hold + Eigen::VectorXd::Constant(3, 1e-13);
  EXPECT_NO_THROW(linearQuadraticRegulator(model, pose, armQ(), armR(), o));
  o.u_equilibrium = Eigen::VectorXd::Zero(2);
  EXPECT_NE(thrownMessage([&] { linearQuadraticRegulator(model, pose, armQ(), armR(), o); }).find("3 entries"),
            std::string::npos);
  EXPECT_NE(thrownMessage([&] {
              linearQuadraticRegulator(model, Eigen::VectorXd::Zero(4), armQ(), armR());
            }).find("6 entries"),
            std::string::npos);
  for (double h : {0.0, -0.01, std::nan("")})
    EXPECT_NE(thrownMessage([&] {
                discreteTimeLinearQuadraticRegulator(model, upright(), h, armQ(), armR());
              }).find("period must be positive"),
              std::string::npos);
}

TEST(ArmLqr, RefusesACostBlindToTheBaseAngle) {
  // Upright, the base joint feels no gravity: its angle is a pure integrator (eigenvalue 0). A Q
  // that does not weigh it leaves that mode undetectable, and the refusal says so.
  const Model model = dynamics::defaultArm();
  Eigen::MatrixXd Q = armQ();
  Q(0, 0) = 0;
  const std::string m = thrownMessage([&] { linearQuadraticRegulator(model, upright(), Q, armR()); });
  EXPECT_NE(m.find("(Q, A) is not detectable"), std::string::npos) << m;
  EXPECT_NE(m.find("eigenvalue 0+0i"), std::string::npos) << m;
}

// ---------------------------------------------------------------------------------------------
// Region of attraction.

TEST(RegionOfAttraction, SampleDirectionsAreOnTheUnitMaxNormSphereAndSeeded) {
  std::array<int, 6> faces{};
  for (std::uint64_t j = 0; j < 600; ++j) {
    const Eigen::VectorXd d = sampleDirection(7, j, 3);
    EXPECT_EQ(d.cwiseAbs().maxCoeff(), 1.0);
    EXPECT_EQ(d, sampleDirection(7, j, 3));  // a function of (seed, index) only
    for (int i = 0; i < 3; ++i)
      if (std::abs(d[i]) == 1.0) ++faces[static_cast<std::size_t>(2 * i + (d[i] < 0))];
  }
  // Uniform faces: 100 expected each; 5 sigma of a binomial(600, 1/6) is 46.
  for (int count : faces) {
    EXPECT_GT(count, 100 - 46);
    EXPECT_LT(count, 100 + 46);
  }
  EXPECT_NE(sampleDirection(7, 0, 3), sampleDirection(8, 0, 3));
}

TEST(RegionOfAttraction, SameResultForOneAndTwoThreads) {
  const Model model = dynamics::defaultArm();
  const EquilibriumLqr lqr = linearQuadraticRegulator(model, upright(), armQ(), armR());
  const Eigen::VectorXd u_max = Eigen::VectorXd::Constant(3, 10.0), u_min = -u_max;
  RegionOfAttractionOptions o;
  o.samples = 24;
  o.radius_tolerance = 0.05;
  o.seed = 3;
  o.threads = 1;
  const RegionOfAttractionResult one = estimateRegionOfAttraction(model, lqr, u_min, u_max, o);
  o.threads = 2;
  const RegionOfAttractionResult two = estimateRegionOfAttraction(model, lqr, u_min, u_max, o);
  EXPECT_EQ(one.radius, two.radius);
  EXPECT_EQ(one.fraction, two.fraction);
  EXPECT_EQ(one.failed_radius, two.failed_radius);
  EXPECT_EQ(one.evaluations, two.evaluations);
  ASSERT_EQ(one.trials.size(), two.trials.size());
  for (std::size_t k = 0; k < one.trials.size(); ++k) {
    EXPECT_EQ(one.trials[k].radius, two.trials[k].radius);
    EXPECT_EQ(one.trials[k].converged, two.trials[k].converged);
  }
  // Bit-for-bit per sample, too.
  o.threads = 1;
  const std::vector<double> a = finalDeviations(model, lqr, u_min, u_max, one.failed_radius, o);
  o.threads = 2;
  const std::vector<double> b = finalDeviations(model, lqr, u_min, u_max, one.failed_radius, o);
  EXPECT_EQ(a, b);
  // The estimate is a real bracket: accepted below, refused above, and not trivial. With 10 N m
  // against ~30 N m of gravity torque per radian, the arm cannot be held beyond asin(1/3) ~ 0.34.
  EXPECT_GT(one.radius, 0.05);
  EXPECT_LT(one.radius, 0.34);
  EXPECT_GE(one.fraction, o.success_fraction);
  EXPECT_LT(one.failed_fraction, o.success_fraction);
  EXPECT_LE(one.failed_radius - one.radius, o.radius_tolerance);
  EXPECT_FALSE(one.reached_max_radius);
  RecordProperty("radius", scientific(one.radius));
  RecordProperty("failed_radius", scientific(one.failed_radius));
}

TEST(RegionOfAttraction, DiscreteControllerAndRefusals) {
  const Model model = dynamics::defaultArm();
  const EquilibriumLqr lqr = discreteTimeLinearQuadraticRegulator(model, upright(), 0.02, armQ(), armR());
  const Eigen::VectorXd u_max = Eigen::VectorXd::Constant(3, 10.0), u_min = -u_max;
  RegionOfAttractionOptions o;
  o.samples = 8;
  o.threads = 2;
  // Small deviations converge under the sampled controller; half a radian needs more than 10 N m.
  const std::vector<double> small = finalDeviations(model, lqr, u_min, u_max, 0.02, o);
  for (double d : small) EXPECT_LT(d, o.convergence_tolerance);
  const std::vector<double> big = finalDeviations(model, lqr, u_min, u_max, 0.6, o);
  int converged = 0;
  for (double d : big) converged += d < o.convergence_tolerance;
  EXPECT_LT(converged, 8);
  // The equilibrium torque must lie strictly inside the bounds.
  const Eigen::VectorXd tight = Eigen::VectorXd::Constant(3, 0.0);
  EXPECT_NE(thrownMessage([&] { estimateRegionOfAttraction(model, lqr, tight, u_max, o); }).find("strictly inside"),
            std::string::npos);
  EXPECT_THROW(estimateRegionOfAttraction(model, lqr, Eigen::VectorXd::Constant(2, -1.0), u_max, o),
               std::invalid_argument);
  o.samples = 0;
  EXPECT_THROW(estimateRegionOfAttraction(model, lqr, u_min, u_max, o), std::invalid_argument);
}

}  // namespace
}  // namespace armopt::control
