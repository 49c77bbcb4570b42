// A callback that throws inside a solver, as armopt's dynamics do for a non-physical state
// (docs/formats.md, Limits): Ipopt turns the exception into a failed evaluation, backs off its
// line search and still converges to the optimum; NLopt cannot back off, so the run stops at the
// failed evaluation with its message and claims no solution. No exception crosses either solver.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/nlopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;

namespace {

// x = (position, velocity), xdot = (v, sinh u): an actuator whose gain stiffens with the command.
// Beyond |u| = trap it throws std::domain_error, every call counted. From the linear guess (u = 0,
// where sinh is linear) Ipopt's first Newton step is the double integrator's, u = 6 - 12 t, up to
// |u| = 6; the optimum needs |u| <= 3.48 only (sinh 3.48 = 16), so a trap at 4 is entered by the
// full step and never by the optimum.
class StiffeningGain : public oc::ContinuousDynamics {
 public:
  explicit StiffeningGain(double trap) : trap_(trap) {}
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot) const override {
    check(u(0));
    xdot << x(1), std::sinh(u(0));
  }
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot, oc::MatrixRef A,
                oc::MatrixRef B) const override {
    eval(x, u, xdot);
    A << 0, 1, 0, 0;
    B << 0, std::cosh(u(0));
  }
  void hessian(const oc::ConstVectorRef&, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override {
    check(u(0));
    H.setZero();
    H(2, 2) = lambda(1) * std::sinh(u(0));
  }
  bool hessianIsExact() const override { return true; }
  oc::BoolMatrix jacobianPattern() const override {
    oc::BoolMatrix p(2, 3);
    p << false, true, false, false, false, true;
    return p;
  }
  int throws() const { return throws_; }

 private:
  void check(double u) const {
    if (std::abs(u) > trap_) {
      ++throws_;
      throw std::domain_error("actuator command " + std::to_string(u) + " beyond the gain's model");
    }
  }
  double trap_;
  mutable int throws_ = 0;  // the transcription calls the dynamics from one thread
};

using oc::testing::restToRest;  // rest to rest from 0 to 1 in T = 1, cost integral u^2

constexpr double kTrap = 4.0;

}  // namespace

TEST(EvaluationErrors, IpoptBacksOffAndReachesTheSameOptimum) {
  const StiffeningGain untrapped(INFINITY), trapped(kTrap);
  const oc::HermiteSimpsonCollocation tr_free(untrapped, restToRest(), 10), tr_trapped(trapped, restToRest(), 10);
  const oc::IpoptOptions options;
  const oc::Result a = oc::solveIpopt(tr_free, tr_free.initialGuess(), options);
  ASSERT_TRUE(a.success) << a.status << " " << a.detail;
  EXPECT_EQ(a.detail, "SUCCESS");
  EXPECT_EQ(untrapped.throws(), 0);
  const double u_peak = a.trajectory.u.cwiseAbs().maxCoeff();
  EXPECT_LT(u_peak, kTrap - 0.5) << "the optimum must lie clear of the trap";

  oc::Result b;
  ASSERT_NO_THROW(b = oc::solveIpopt(tr_trapped, tr_trapped.initialGuess(), options));
  EXPECT_GT(trapped.throws(), 0) << "the full step should have entered the trap";
  EXPECT_TRUE(b.success) << b.status << " " << b.detail;
  EXPECT_EQ(b.status, "Solve_Succeeded");
  EXPECT_EQ(b.iterate, "solution");
  // The first exception's message is kept after Ipopt's own verdict (ipopt_solver.cpp, collect).
  EXPECT_EQ(b.detail.rfind("SUCCESS; callback error: actuator command ", 0), 0u) << b.detail;
  EXPECT_NE(b.detail.find("beyond the gain's model"), std::string::npos) << b.detail;

  // Both stop with Ipopt's scaled NLP error below tol at the same isolated KKT point; this small
  // problem is well conditioned, so the two points agree to a small multiple of tol (the error
  // bound times the KKT matrix's inverse, O(1) here), and the costs to tol relative. (Here the
  // untrapped run's filter rejects the same two trial points the trap refuses, both line searches
  // accept alpha = 1/4, and the two runs end at the same point: |dz| = 0.)
  const double dz = (a.z - b.z).lpNorm<Eigen::Infinity>();
  std::printf("peak |u| %.4f, %d throws, %d and %d iterations, |dz| %.3e, |dJ| %.3e\n", u_peak, trapped.throws(),
              a.iterations, b.iterations, dz, std::abs(a.cost - b.cost));
  EXPECT_LE(dz, 10 * options.tol * std::max(1.0, a.z.lpNorm<Eigen::Infinity>()));
  EXPECT_LE(std::abs(a.cost - b.cost), options.tol * std::max(1.0, std::abs(a.cost)));
  EXPECT_LT(b.max_defect, 1e-9);
}

// NLopt's callbacks have no failure return: the run stops inside the failing callback (one throw,
// no evaluation after it) with status FORCED_STOP, the exception's message in the detail, and no
// solution claimed. SLSQP's first step enters the trap at 4; AUGLAG's L-BFGS subproblems step more
// cautiously and are caught by a trap at 3 (which also holds the optimum's peak, 3.48).
TEST(EvaluationErrors, NloptStopsWithTheMessageAndClaimsNoSolution) {
  for (const auto& [algorithm, trap] : {std::pair<std::string, double>{"LD_SLSQP", kTrap}, {"AUGLAG", 3.0}}) {
    SCOPED_TRACE(algorithm);
    const StiffeningGain gain(trap);
    const oc::HermiteSimpsonCollocation tr(gain, restToRest(), 10);
    oc::NloptOptions options;
    options.algorithm = algorithm;
    oc::Result r;
    ASSERT_NO_THROW(r = oc::solveNlopt(tr, tr.initialGuess(), options));
    EXPECT_EQ(gain.throws(), 1);
    EXPECT_FALSE(r.success);
    EXPECT_EQ(r.status, "FORCED_STOP");
    EXPECT_NE(r.iterate, "solution");
    EXPECT_EQ(r.detail.rfind("stopped: an evaluation failed (actuator command ", 0), 0u) << r.detail;
    EXPECT_NE(r.detail.find("beyond the gain's model"), std::string::npos) << r.detail;
    EXPECT_NE(r.detail.find("cannot back off"), std::string::npos) << r.detail;
    // The point reported is one NLopt had evaluated: finite, and within the trap's bound.
    EXPECT_TRUE(r.z.allFinite());
    EXPECT_LE(r.trajectory.u.cwiseAbs().maxCoeff(), trap);
  }
  // Without the trap the same solves succeed (the stop above is the trap's, not the problem's).
  for (const char* algorithm : {"LD_SLSQP", "AUGLAG"}) {
    const StiffeningGain gain(INFINITY);
    const oc::HermiteSimpsonCollocation tr(gain, restToRest(), 10);
    oc::NloptOptions options;
    options.algorithm = algorithm;
    const oc::Result r = oc::solveNlopt(tr, tr.initialGuess(), options);
    EXPECT_TRUE(r.success) << algorithm << ": " << r.status << " " << r.detail;
    EXPECT_EQ(r.detail, "") << algorithm;
  }
}

// An option Ipopt takes by name and type but refuses once the solve starts: the Result says so in
// Ipopt's own words (its error journal, silent at print_level 0), with no iterate of its own.
TEST(EvaluationErrors, IpoptOptionRefusedAtTheStartIsNamed) {
  const StiffeningGain gain(INFINITY);
  const oc::HermiteSimpsonCollocation tr(gain, restToRest(), 4);
  oc::IpoptOptions options;
  options.text_options = {{"linear_solver", "ma57"}};  // Debian's Ipopt is built without HSL
  const oc::Result r = oc::solveIpopt(tr, tr.initialGuess(), options);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.status, "Invalid_Option");
  EXPECT_EQ(r.iterate, "none");
  EXPECT_NE(r.detail.find("Ipopt: Selected linear solver MA57 not available"), std::string::npos) << r.detail;
  EXPECT_EQ(r.detail.find('\n'), std::string::npos) << r.detail;
  EXPECT_LE(r.detail.size(), 300u) << r.detail;
}
