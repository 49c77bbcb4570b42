// The arm behind optimal_control's interface: ArmDynamics (f, exact Jacobian, exact Hessian up to
// 4 links, the difference path beyond) and JointLoadConstraint (loads of constraintDynamics, exact
// Jacobian) against finite differences, plus the sparsity pattern the transcription relies on.
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

namespace {

namespace ad = armopt::dynamics;
using armopt::arm_optimal_control::ArmDynamics;
using armopt::arm_optimal_control::JointLoadConstraint;

ad::Model arm3() { return ad::loadModel(std::string(ARMOPT_SOURCE_DIR) + "/examples/models/arm3.json"); }

// A 5-link arm with a skew axis and pins off the joint location: beyond the exact-Hessian path.
ad::Model arm5() {
  nlohmann::json links = nlohmann::json::array();
  const double axes[5][3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  for (int i = 0; i < 5; ++i)
    links.push_back({{"density", 1000.0 + 300 * i},
                     {"size", {0.05, 0.30 - 0.03 * i, 0.05}},
                     {"axis", {axes[i][0], axes[i][1], axes[i][2]}},
                     {"a", {0.01 * i, i == 0 ? 0.0 : 0.15, 0.02}},
                     {"b", {0.0, 0.12, 0.01}}});
  return ad::modelFromJson({{"name", "arm5"}, {"gravity", 9.81}, {"friction", {0.1, 0.2, 0.1, 0.05, 0.3}}, {"links", links}});
}

// The default arm with reaction pins off the joint locations (they change r_i, not the motion).
ad::Model pinnedArm() { return ad::loadModel(std::string(ARMOPT_SOURCE_DIR) + "/tests/data/arm3_pins.json"); }

// A 3-link arm with non-coordinate axes (the general rotation path of the exact Hessian).
ad::Model skewArm() {
  nlohmann::json j = ad::modelToJson(arm3());
  j["links"][1]["axis"] = {1, 0.3, -0.2};
  j["links"][2]["axis"] = {0, -1, 0};
  return ad::modelFromJson(j);
}

// Central differences of a vector function F: R^m -> R^p at z, Richardson-extrapolated (h, h/2).
template <class F>
Eigen::MatrixXd richardson(F&& f, const Eigen::VectorXd& z, double h) {
  const Eigen::VectorXd f0 = f(z);
  Eigen::MatrixXd D(f0.size(), z.size());
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    auto cd = [&](double s) {
      Eigen::VectorXd zp = z, zm = z;
      zp(i) += s;
      zm(i) -= s;
      return Eigen::VectorXd((f(zp) - f(zm)) / (2 * s));
    };
    D.col(i) = (4 * cd(h / 2) - cd(h)) / 3;
  }
  return D;
}

void expectClose(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double rel, const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  EXPECT_LE((a - b).cwiseAbs().maxCoeff(), rel * scale) << what << "\n" << a << "\nvs\n" << b;
}

struct Point {
  Eigen::VectorXd x, u, lambda;
};

std::vector<Point> points(int n, int count) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<Point> pts;
  for (int k = 0; k < count; ++k) {
    Point p{Eigen::VectorXd(2 * n), Eigen::VectorXd(n), Eigen::VectorXd(2 * n)};
    for (int i = 0; i < n; ++i) {
      p.x(i) = 2.5 * U(rng);
      p.x(n + i) = 3.0 * U(rng);
      p.u(i) = 10.0 * U(rng);
    }
    for (int i = 0; i < 2 * n; ++i) p.lambda(i) = U(rng);
    pts.push_back(p);
  }
  return pts;
}

TEST(ArmDynamics, EvalAndJacobianAgreeWithFiniteDifferences) {
  for (const ad::Model& model : {arm3(), skewArm(), arm5()}) {
    const ArmDynamics dyn(model);
    const int n = model.nq(), nx = 2 * n;
    ASSERT_EQ(dyn.nx(), nx);
    ASSERT_EQ(dyn.nu(), n);
    for (const Point& p : points(n, 3)) {
      Eigen::VectorXd xdot(nx), xdot2(nx);
      Eigen::MatrixXd A(nx, nx), B(nx, n);
      dyn.eval(p.x, p.u, xdot);
      dyn.jacobian(p.x, p.u, xdot2, A, B);
      // Two routes (eval: ABA; jacobian: the step's exact-derivative path through M(q)^-1)
      // agree to rounding, amplified by |M^-1| ~ 1e3 on the default arm: 1e-12, not 1e-13.
      expectClose(xdot2, xdot, 1e-12, "xdot of jacobian() vs eval()");
      EXPECT_EQ(xdot.head(n), p.x.tail(n));
      Eigen::VectorXd z(nx + n);
      z << p.x, p.u;
      const Eigen::MatrixXd D = richardson(
          [&](const Eigen::VectorXd& zz) {
            Eigen::VectorXd out(nx);
            dyn.eval(zz.head(nx), zz.tail(n), out);
            return out;
          },
          z, 1e-3);
      Eigen::MatrixXd AB(nx, nx + n);
      AB << A, B;
      expectClose(AB, D, 1e-8, model.name + " [A B]");
      // The pattern: zero where it says so.
      const auto pattern = dyn.jacobianPattern();
      for (int r = 0; r < nx; ++r)
        for (int c = 0; c < nx + n; ++c)
          if (!pattern(r, c)) {
            EXPECT_EQ(AB(r, c), 0.0) << r << "," << c;
          }
    }
  }
}

TEST(ArmDynamics, HessianAgreesWithDifferencesOfTheExactJacobian) {
  for (const ad::Model& model : {arm3(), skewArm(), arm5()}) {
    ArmDynamics dyn(model);
    const int n = model.nq(), nx = 2 * n, nz = 3 * n;
    EXPECT_EQ(dyn.hessianIsExact(), n <= 4) << model.name;
    for (const Point& p : points(n, 3)) {
      Eigen::VectorXd z(nz);
      z << p.x, p.u;
      // lambda' [A B] as a function of z; its Jacobian is the Hessian of lambda' f.
      const Eigen::MatrixXd ref = richardson(
          [&](const Eigen::VectorXd& zz) {
            Eigen::VectorXd xdot(nx);
            Eigen::MatrixXd A(nx, nx), B(nx, n);
            dyn.jacobian(zz.head(nx), zz.tail(n), xdot, A, B);
            Eigen::VectorXd g(nz);
            g << A.transpose() * p.lambda, B.transpose() * p.lambda;
            return g;
          },
          z, 1e-3);
      Eigen::MatrixXd H(nz, nz);
      dyn.hessian(p.x, p.u, p.lambda, H);
      EXPECT_EQ(H, H.transpose()) << "not symmetric";
      // The reference's own error: rounding eps |J| / h with Jacobian entries up to |M^-1| ~ 1e3.
      expectClose(H, 0.5 * (ref + ref.transpose()), 1e-7, model.name + " Hessian");
      EXPECT_EQ(H.bottomRightCorner(n, n), Eigen::MatrixXd::Zero(n, n));  // qdd is affine in u
      // The difference path (used beyond 4 links) agrees with the exact one.
      dyn.useDifferenceHessian(true);
      EXPECT_FALSE(dyn.hessianIsExact());
      Eigen::MatrixXd Hd(nz, nz);
      dyn.hessian(p.x, p.u, p.lambda, Hd);
      // An approximation whose error grows with |M^-1| (~1e3 here: the light last link).
      expectClose(Hd, H, 1e-4, model.name + " difference path");
      dyn.useDifferenceHessian(false);
      // Multipliers on the qd rows only: those rows are linear.
      Eigen::VectorXd lq = p.lambda;
      lq.tail(n).setZero();
      dyn.hessian(p.x, p.u, lq, H);
      EXPECT_EQ(H, Eigen::MatrixXd::Zero(nz, nz));
    }
  }
}

TEST(JointLoadConstraint, RowsBoundsAndValuesComeFromConstraintDynamics) {
  const ad::Model model = arm3();
  const double inf = std::numeric_limits<double>::infinity();
  const JointLoadConstraint c(model, Eigen::Vector3d(500, inf, 100), Eigen::Vector3d(inf, 12, inf));
  ASSERT_EQ(c.ng(), 3);
  EXPECT_EQ(c.rows()[0].joint, 0);
  EXPECT_FALSE(c.rows()[0].torque);
  EXPECT_EQ(c.rows()[1].joint, 2);
  EXPECT_EQ(c.rows()[2].joint, 1);
  EXPECT_TRUE(c.rows()[2].torque);
  Eigen::VectorXd lo(3), hi(3);
  c.bounds(lo, hi);
  EXPECT_TRUE(std::isinf(lo(0)) && lo(0) < 0);
  EXPECT_EQ(hi, Eigen::Vector3d::Ones());
  for (const Point& p : points(3, 3)) {
    ad::Data d(model);
    ad::constraintDynamics(model, d, p.x.head(3), p.x.tail(3), p.u);
    Eigen::VectorXd g(3);
    c.eval(p.x, p.u, g);
    EXPECT_NEAR(g(0), d.f[0].squaredNorm() / (500.0 * 500.0), 1e-14 * std::max(1.0, g(0)));
    EXPECT_NEAR(g(1), d.f[2].squaredNorm() / (100.0 * 100.0), 1e-14 * std::max(1.0, g(1)));
    EXPECT_NEAR(g(2), d.r[1].squaredNorm() / (12.0 * 12.0), 1e-14 * std::max(1.0, g(2)));
    Eigen::VectorXd fn, rn;
    c.loadNorms(p.x, p.u, fn, rn);
    EXPECT_NEAR(fn(0), d.f[0].norm(), 1e-12 * fn(0));
    EXPECT_NEAR(rn(1), d.r[1].norm(), 1e-12 * std::max(1.0, rn(1)));
  }
  EXPECT_THROW(JointLoadConstraint(model, Eigen::Vector3d(-1, inf, inf), Eigen::Vector3d::Constant(inf)),
               std::invalid_argument);
}

TEST(JointLoadConstraint, JacobianAgreesWithFiniteDifferences) {
  const double inf = std::numeric_limits<double>::infinity();
  for (const ad::Model& model : {arm3(), pinnedArm(), skewArm(), arm5()}) {
    const int n = model.nq(), nx = 2 * n;
    Eigen::VectorXd F = Eigen::VectorXd::Constant(n, 400.0), R = Eigen::VectorXd::Constant(n, 20.0);
    F(1) = inf;
    R(0) = inf;
    const JointLoadConstraint c(model, F, R);
    const int ng = c.ng();
    for (const Point& p : points(n, 3)) {
      Eigen::VectorXd g(ng), g2(ng);
      Eigen::MatrixXd Gx(ng, nx), Gu(ng, n);
      c.eval(p.x, p.u, g);
      c.jacobian(p.x, p.u, g2, Gx, Gu);
      expectClose(g2, g, 1e-13, "value");
      Eigen::VectorXd z(nx + n);
      z << p.x, p.u;
      const Eigen::MatrixXd D = richardson(
          [&](const Eigen::VectorXd& zz) {
            Eigen::VectorXd out(ng);
            c.eval(zz.head(nx), zz.tail(n), out);
            return out;
          },
          z, 1e-3);
      Eigen::MatrixXd G(ng, nx + n);
      G << Gx, Gu;
      expectClose(G, D, 1e-7, model.name + " load Jacobian");
      // The Hessian: exact up to 4 links (the difference default beyond), against differences of
      // the exact Jacobian.
      EXPECT_EQ(c.hessianIsExact(), n <= 4);
      Eigen::VectorXd lambda = Eigen::VectorXd::LinSpaced(ng, 0.5, 2.0);
      Eigen::MatrixXd H(nx + n, nx + n);
      c.hessian(p.x, p.u, lambda, H);
      const Eigen::MatrixXd ref = richardson(
          [&](const Eigen::VectorXd& zz) {
            Eigen::VectorXd gg(ng);
            Eigen::MatrixXd Gxx(ng, nx), Guu(ng, n);
            c.jacobian(zz.head(nx), zz.tail(n), gg, Gxx, Guu);
            Eigen::VectorXd out(nx + n);
            out << Gxx.transpose() * lambda, Guu.transpose() * lambda;
            return out;
          },
          z, 1e-3);
      expectClose(H, 0.5 * (ref + ref.transpose()), n <= 4 ? 1e-7 : 1e-5, model.name + " load Hessian");
    }
  }
}

}  // namespace
