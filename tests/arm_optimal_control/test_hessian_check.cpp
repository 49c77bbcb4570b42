// The exact Hessians, checked where they are claimed (1 to 4 links: dynamics::kSecondOrderMaxLinks)
// by Ipopt's own derivative checker (derivative_test = second-order: the Hessian of the objective
// and of every constraint row, each against forward differences of the exact gradient and
// Jacobian) on small arm NLPs with a free final time and joint-load rows, one of them at its
// limit at the point checked: no entry may deviate by more than 1e-5 (see runChecker for why that
// figure). Ipopt writes its verdict to its journal; the test reads it from an output_file. A
// Hessian off by 1 % is caught (the check can fail).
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

#include "armopt/arm_optimal_control.hpp"
#include "armopt/dynamics/model.hpp"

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
