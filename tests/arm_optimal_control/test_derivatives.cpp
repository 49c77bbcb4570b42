// The arm behind optimal_control's interface: ArmDynamics (f, exact Jacobian, exact Hessian up to
// 4 links, the difference path beyond) and JointLoadConstraint (loads of constraintDynamics, exact
// Jacobian) against finite differences, plus the sparsity pattern the transcription relies on.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "arm_optimal_control/helpers.hpp"
#include "armopt/arm_optimal_control.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

namespace {

namespace ad = armopt::dynamics;
using armopt::arm_optimal_control::ArmDynamics;
using armopt::arm_optimal_control::JointLoadConstraint;

using armopt::arm_optimal_control::test::arm3;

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

// The exact Hessians, checked where they are claimed (1 to 4 links: dynamics::kSecondOrderMaxLinks)
// by Ipopt's own derivative checker (derivative_test = second-order: the Hessian of the objective
// and of every constraint row, each against forward differences of the exact gradient and
// Jacobian) on small arm NLPs with a free final time and joint-load rows, one of them at its
// limit at the point checked: no entry may deviate by more than 1e-5 (see runChecker for why that
// figure). Ipopt writes its verdict to its journal; the test reads it from an output_file. A
// Hessian off by 1 % is caught (the check can fail).
namespace {

namespace ad = armopt::dynamics;
namespace oc = armopt::optimal_control;
using armopt::arm_optimal_control::ArmDynamics;
using armopt::arm_optimal_control::JointLoadConstraint;

// A chain of n links with axes x, z, y and a skew one, offsets off the axes, per-joint friction.
ad::Model chain(int n) {
  nlohmann::json links = nlohmann::json::array();
  // Every axis across its link (the links lie along y): a slender link spun about its own long
  // axis has a tiny inertia there, qdd ~ 1/I, and derivatives so steep that forward differences
  // cannot check them to a tolerance worth having.
  const double axes[4][3] = {{1, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}};
  nlohmann::json friction = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    links.push_back({{"density", 1500.0 + 300 * i},
                     {"size", {0.08, 0.40 - 0.05 * i, 0.08}},
                     {"axis", {axes[i][0], axes[i][1], axes[i][2]}},
                     {"a", {0.01 * i, i == 0 ? 0.0 : 0.20 - 0.025 * i, 0.02}},
                     {"b", {0.0, 0.20 - 0.025 * i, 0.01}}});
    friction.push_back(0.1 + 0.05 * i);
  }
  return ad::modelFromJson({{"name", "chain" + std::to_string(n)}, {"gravity", 9.81}, {"friction", friction}, {"links", links}});
}

// A path constraint whose Hessian is off by a factor: what the checker must catch.
class WrongHessian : public oc::PathConstraint {
 public:
  explicit WrongHessian(const oc::PathConstraint& c) : c_(c) {}
  int ng() const override { return c_.ng(); }
  void bounds(oc::VectorRef lo, oc::VectorRef hi) const override { c_.bounds(lo, hi); }
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g) const override { c_.eval(x, u, g); }
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g, oc::MatrixRef Gx,
                oc::MatrixRef Gu) const override {
    c_.jacobian(x, u, g, Gx, Gu);
  }
  void hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override {
    c_.hessian(x, u, lambda, H);
    H *= 1.01;
  }
  bool hessianIsExact() const override { return true; }

 private:
  const oc::PathConstraint& c_;
};

struct CheckOutcome {
  int errors = -1;           // "Derivative checker detected N error(s)", 0 for "No errors detected"
  bool second_order = false;  // the second-order check ran
  std::string journal;
};

// Runs Ipopt's derivative checker (no iterations) at z on tr and reads its verdict.
CheckOutcome runChecker(const oc::Transcription& tr, const Eigen::VectorXd& z, const std::string& name) {
  const std::filesystem::path file = std::filesystem::temp_directory_path() / ("armopt_hessian_check_" + name + ".txt");
  oc::IpoptOptions o;
  o.max_iter = 0;
  o.string_options["derivative_test"] = "second-order";
  o.string_options["output_file"] = file.string();
  o.integer_options["file_print_level"] = 5;
  // Checked at z itself (Ipopt's default perturbs the point at random by up to 10).
  o.numeric_options["point_perturbation_radius"] = 0.0;
  // The deviation Ipopt flags: relative, absolute below 1. Its forward differences of exact first
  // derivatives, step delta = 1e-7 max(1, |z_i|), err by ~ delta / 2 |third derivative|
  // (truncation, ~1e-6 here) plus ~ eps |first derivative| / delta (rounding, ~1e-8): measured, the
  // largest deviation on these NLPs is 3.2e-6 (2 links), and a step of 1e-8 or 1e-6 gives more
  // (rounding, truncation). So 1e-5: three times what differences can resolve, a thousandth of the
  // 1 % error the last test plants.
  o.numeric_options["derivative_test_tol"] = 1e-5;
  o.numeric_options["derivative_test_perturbation"] = 1e-7;
  const oc::Result r = oc::solveIpopt(tr, z, o);
  (void)r;
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  std::filesystem::remove(file);
  CheckOutcome out;
  out.journal = ss.str();
  out.second_order = out.journal.find("Starting derivative checker for second derivatives") != std::string::npos;
  const std::string detected = "Derivative checker detected ";
  if (const std::size_t at = out.journal.find(detected); at != std::string::npos)
    out.errors = std::stoi(out.journal.substr(at + detected.size()));
  else if (out.journal.find("No errors detected by derivative checker") != std::string::npos)
    out.errors = 0;
  return out;
}

constexpr int kIntervals = 2;

// A small NLP of n links: Hermite-Simpson on kIntervals intervals, free final time, effort and time cost,
// |f_n| and |r_1| limited; the point checked is random, with |f_n| at its limit at node 0.
struct SmallNlp {
  ad::Model model;
  ArmDynamics dynamics;
  std::unique_ptr<JointLoadConstraint> loads;
  oc::Problem problem;
  Eigen::VectorXd z;

  explicit SmallNlp(int n) : model(chain(n)), dynamics(model) {
    std::mt19937 rng(100 + n);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    problem.initial_state = Eigen::VectorXd::Zero(2 * n);
    for (int i = 0; i < n; ++i) problem.initial_state(i) = 0.3 * U(rng);
    problem.final_state = Eigen::VectorXd::Constant(2 * n, std::numeric_limits<double>::quiet_NaN());
    problem.final_state.tail(n).setZero();  // at rest, pose free
    problem.free_time = oc::FreeTime{0.5, 3.0, 1.2};
    problem.cost.effort = 1.0;
    problem.cost.time = 2.0;
    // The point: random states and controls at the nodes, T = 1.2.
    const JointLoadConstraint probe(model, Eigen::VectorXd::Constant(n, INFINITY), Eigen::VectorXd::Constant(n, INFINITY));
    const oc::HermiteSimpsonCollocation layout(dynamics, problem, oc::Mesh(kIntervals));
    z = layout.initialGuess();
    for (int j = 0; j < layout.nodes(); ++j) {
      for (int i = 0; i < 2 * n; ++i)
        if (j > 0) z(layout.stateIndex(j) + i) = (i < n ? 1.0 : 2.0) * U(rng);
      for (int i = 0; i < n; ++i) z(layout.controlIndex(j) + i) = 5.0 * U(rng);
    }
    for (int i = n; i < 2 * n; ++i) z(layout.stateIndex(layout.nodes() - 1) + i) = 0.0;
    Eigen::VectorXd force, torque;
    probe.loadNorms(z.segment(layout.stateIndex(0), 2 * n), z.segment(layout.controlIndex(0), n), force, torque);
    Eigen::VectorXd force_limit = Eigen::VectorXd::Constant(n, INFINITY), torque_limit = force_limit;
    force_limit(n - 1) = force(n - 1);  // active at node 0
    torque_limit(0) = std::max(2.0 * torque(0), 1.0);  // (a planar first link has none)
    loads = std::make_unique<JointLoadConstraint>(model, force_limit, torque_limit);
  }
};

void checkLinks(int n) {
  const SmallNlp nlp(n);
  ASSERT_TRUE(nlp.dynamics.hessianIsExact());
  ASSERT_TRUE(nlp.loads->hessianIsExact());
  const oc::HermiteSimpsonCollocation tr(nlp.dynamics, nlp.problem, oc::Mesh(kIntervals), nlp.loads.get());
  ASSERT_EQ(tr.ng(), 2);
  ASSERT_TRUE(tr.freeTime());
  // A load row is at its limit (g = 1) at node 0.
  Eigen::VectorXd g(tr.numConstraints());
  tr.constraints(nlp.z, g);
  ASSERT_NEAR(g.segment(tr.numDefectRows(), 2).maxCoeff(), 1.0, 1e-12);
  const CheckOutcome c = runChecker(tr, nlp.z, std::to_string(n));
  EXPECT_TRUE(c.second_order) << c.journal;
  EXPECT_EQ(c.errors, 0) << c.journal;
}

TEST(HessianCheck, OneLinkPassesIpoptsSecondOrderDerivativeTest) { checkLinks(1); }
TEST(HessianCheck, TwoLinksPassIpoptsSecondOrderDerivativeTest) { checkLinks(2); }
TEST(HessianCheck, ThreeLinksPassIpoptsSecondOrderDerivativeTest) { checkLinks(3); }
TEST(HessianCheck, FourLinksPassIpoptsSecondOrderDerivativeTest) { checkLinks(4); }

// The checker is not blind: the joint-load Hessian scaled by 1.01 is flagged.
TEST(HessianCheck, AHessianOffByOnePercentIsFlagged) {
  const SmallNlp nlp(2);
  const WrongHessian wrong(*nlp.loads);
  const oc::HermiteSimpsonCollocation tr(nlp.dynamics, nlp.problem, oc::Mesh(kIntervals), &wrong);
  const CheckOutcome c = runChecker(tr, nlp.z, "wrong");
  EXPECT_TRUE(c.second_order) << c.journal;
  EXPECT_GT(c.errors, 0) << c.journal;
}

}  // namespace
