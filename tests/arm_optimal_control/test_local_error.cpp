// local_error and resimulation_error (docs/formats.md, "Summary JSON"): a trajectory whose knots come
// (and Hermite-Simpson midpoints) come from an accurate simulation under the scheme's own control
// interpolant has a local error at the integrator's tolerance; a trajectory that does not obey the dynamics has a large one; and the
// per-interval errors single out the bad interval.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "arm_optimal_control/helpers.hpp"
#include "armopt/arm_optimal_control.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"

namespace {

namespace ad = armopt::dynamics;
namespace oc = armopt::optimal_control;
using armopt::arm_optimal_control::ArmDynamics;

using armopt::arm_optimal_control::test::arm3;

oc::Problem freeProblem(double T) {
  oc::Problem p;
  p.initial_state = Eigen::VectorXd(6);
  p.initial_state << 0.1, -1.2, 0.4, 0.0, 0.5, -0.3;
  p.duration = T;  // final state free, no bounds
  return p;
}

// Controls u(t) at every node, smooth but not polynomial; knot states from simulating the true
// dynamics (simulate(), Dopri5 at rtol 1e-12) under the transcription's control interpolant.
Eigen::VectorXd simulatedSolution(const oc::Transcription& tr, const ad::Model& model, double T) {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr.numVariables());
  const Eigen::VectorXd t = tr.nodeTimes(z);
  for (int j = 0; j < tr.nodes(); ++j)
    z.segment(tr.controlIndex(j), 3) = Eigen::Vector3d(2 * std::sin(3 * t(j)), 5 * std::cos(2 * t(j)), std::sin(t(j)));
  const int N = tr.intervals();
  const double h = T / N;
  const ad::Input input = ad::Input::callback([&](double time, const Eigen::VectorXd&, Eigen::VectorXd& u) {
    const int k = std::clamp(static_cast<int>(std::floor(time / h)), 0, N - 1);
    tr.control(z, k, (time - t(tr.knotNode(k))) / h, u);
  });
  ad::SimulateOptions so;
  so.rtol = 1e-12;
  so.atol = 1e-14;
  // Sampled at every knot and every interval's middle: the states of both kinds of node.
  const ad::SimulationLog log = ad::simulate(model, tr.problem().initial_state, input, T, 2 * N / T, so);
  EXPECT_EQ(log.samples(), 2 * N + 1);
  for (int k = 0; k <= N; ++k) {
    z.segment(tr.stateIndex(tr.knotNode(k)), 3) = log.q.row(2 * k).transpose();
    z.segment(tr.stateIndex(tr.knotNode(k)) + 3, 3) = log.qd.row(2 * k).transpose();
    if (k < N && tr.nodesPerInterval() == 2) {
      z.segment(tr.stateIndex(tr.knotNode(k) + 1), 3) = log.q.row(2 * k + 1).transpose();
      z.segment(tr.stateIndex(tr.knotNode(k) + 1) + 3, 3) = log.qd.row(2 * k + 1).transpose();
    }
  }
  return z;
}

void checkScheme(const oc::Transcription& tr, const ad::Model& model, double T) {
  const Eigen::VectorXd z = simulatedSolution(tr, model, T);
  const armopt::optimal_control::LocalError le = armopt::optimal_control::localError(tr, z);
  ASSERT_EQ(le.per_interval.size(), tr.intervals());
  EXPECT_LT(le.max, 1e-8) << tr.name();
  EXPECT_EQ(le.max, le.per_interval.maxCoeff());
  EXPECT_LT(armopt::optimal_control::resimulationError(tr, z), 1e-8) << tr.name();

  // Break interval 3: move knot 4's velocity by 0.01. Interval 3 (ending there) sees it; the
  // intervals before it do not.
  Eigen::VectorXd bad = z;
  bad(tr.stateIndex(tr.knotNode(4)) + 4) += 0.01;
  const armopt::optimal_control::LocalError lb = armopt::optimal_control::localError(tr, bad);
  EXPECT_NEAR(lb.per_interval(3), 0.01, 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_LT(lb.per_interval(k), 1e-8);
  EXPECT_GT(lb.per_interval(4), 1e-4);  // starts from the moved state
  // Open-loop replay is untouched by a knot in the middle only through the last knot.
  EXPECT_LT(armopt::optimal_control::resimulationError(tr, bad), 1e-8);

  // Hermite-Simpson: the midpoint state is compared too (where path constraints are imposed).
  if (tr.nodesPerInterval() == 2) {
    Eigen::VectorXd mid = z;
    mid(tr.stateIndex(tr.knotNode(5) + 1) + 1) += 0.02;
    const armopt::optimal_control::LocalError lm = armopt::optimal_control::localError(tr, mid);
    EXPECT_NEAR(lm.per_interval(5), 0.02, 1e-6);
    for (int k = 0; k < tr.intervals(); ++k)
      if (k != 5) {
        EXPECT_LT(lm.per_interval(k), 1e-8) << k;
      }
    // Betts' relative form scales each component by 1 + its largest magnitude.
    EXPECT_LT(lm.max_relative, lm.max);
    EXPECT_GT(lm.max_relative, 0.02 / (1.0 + mid.cwiseAbs().maxCoeff()) * 0.999);
  }

  // The linear guess does not obey the dynamics at all.
  const Eigen::VectorXd guess = tr.initialGuess();
  EXPECT_GT(armopt::optimal_control::localError(tr, guess).max, 1e-2);
  EXPECT_THROW(armopt::optimal_control::localError(tr, z, 1e-9), std::invalid_argument);  // rtol must be <= 1e-10
}

TEST(LocalError, HermiteSimpsonSimulatedKnotsHaveIntegratorSizedError) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::HermiteSimpsonCollocation tr(dyn, freeProblem(1.0), 10);
  checkScheme(tr, model, 1.0);
}

TEST(LocalError, TrapezoidalSimulatedKnotsHaveIntegratorSizedError) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::TrapezoidalCollocation tr(dyn, freeProblem(1.0), 10);
  checkScheme(tr, model, 1.0);
}

// The local error uses the scheme's own interpolant: knots simulated under the quadratic
// (Hermite-Simpson) interpolant are not consistent with the linear (trapezoidal) one.
TEST(LocalError, DependsOnTheControlInterpolant) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::HermiteSimpsonCollocation hs(dyn, freeProblem(1.0), 10);
  const Eigen::VectorXd z = simulatedSolution(hs, model, 1.0);
  // Drop the midpoints: the same knots and knot controls on the trapezoidal layout.
  const oc::TrapezoidalCollocation trap(dyn, freeProblem(1.0), 10);
  Eigen::VectorXd zt(trap.numVariables());
  for (int k = 0; k <= 10; ++k) zt.segment(trap.stateIndex(k), 9) = z.segment(hs.stateIndex(2 * k), 9);
  EXPECT_LT(armopt::optimal_control::localError(hs, z).max, 1e-8);
  EXPECT_GT(armopt::optimal_control::localError(trap, zt).max, 1e-6);
}

}  // namespace

// The fidelity figures checked on bang-bang problems that are not shipped (written here to
// temporary files): a 2-link minimum-time rest-to-rest move, a 1-link minimum-time swing-up and a
// peak-torque move of another 2-link arm. On each: the replay never applies a torque outside the
// bounds; replay_control_overshoot is reported and equals the overshoot found by sampling the
// interpolant densely; the summary's local_error equals this test's own replay (classical RK4 at
// 256 fixed steps per interval under the clamped quadratic control, built here from the node
// controls, compared at the midpoints and ends) to 3 %; refinement ends under the tolerance or stops
// with the stagnation warning naming the intervals.
namespace {

using namespace armopt::arm_optimal_control;
namespace fs = std::filesystem;
using nlohmann::json;

ArmProblem writeAndLoad(const json& problem, const std::string& name) {
  const fs::path file = fs::temp_directory_path() / ("armopt_unseen_" + name + ".json");
  std::ofstream(file) << problem.dump(1);
  ArmProblem p = loadProblem(file.string());
  fs::remove(file);
  return p;
}

json link(double density, double length, const std::vector<double>& axis, const std::vector<double>& a,
          const std::vector<double>& b) {
  return {{"density", density}, {"size", {0.05, length, 0.05}}, {"axis", axis}, {"a", a}, {"b", b}};
}

// The Hermite-Simpson control of interval k at s in [0, 1] (Lagrange through u_k, u_mid, u_k+1),
// written out here rather than taken from the transcription.
Eigen::VectorXd quadratic(const oc::Trajectory& t, int k, double s) {
  const Eigen::VectorXd u0 = t.u.col(2 * k), um = t.u.col(2 * k + 1), u1 = t.u.col(2 * k + 2);
  return 2 * (s - 0.5) * (s - 1) * u0 - 4 * s * (s - 1) * um + 2 * s * (s - 0.5) * u1;
}

struct Replay {
  double local_error = 0.0;  // max over intervals of the max-norm at the midpoint and the end
  Eigen::VectorXd per_interval;
  double overshoot = 0.0;    // of the unclamped quadratic, sampled
};

// Every interval from its knot by RK4 (kSteps fixed steps) under the clamped quadratic.
Replay independentReplay(const ArmProblem& p, const oc::Trajectory& t) {
  constexpr int kSteps = 256;
  const ArmDynamics f(p.model);
  const Eigen::VectorXd lo = p.problem.u_lower, hi = p.problem.u_upper;
  const int N = static_cast<int>(t.t.size() - 1) / 2, nx = f.nx();
  Replay r;
  r.per_interval.resize(N);
  for (int k = 0; k < N; ++k) {
    const double t0 = t.t(2 * k), h = t.t(2 * k + 2) - t0, dt = h / kSteps;
    const auto rhs = [&](double tt, const Eigen::VectorXd& x) {
      const Eigen::VectorXd u = quadratic(t, k, (tt - t0) / h).cwiseMax(lo).cwiseMin(hi);
      Eigen::VectorXd xdot(nx);
      f.eval(x, u, xdot);
      return xdot;
    };
    Eigen::VectorXd x = t.x.col(2 * k);
    double err = 0.0;
    for (int s = 0; s < kSteps; ++s) {
      const double ts = t0 + s * dt;
      const Eigen::VectorXd k1 = rhs(ts, x), k2 = rhs(ts + dt / 2, x + dt / 2 * k1), k3 = rhs(ts + dt / 2, x + dt / 2 * k2),
                            k4 = rhs(ts + dt, x + dt * k3);
      x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      if (s + 1 == kSteps / 2) err = (x - t.x.col(2 * k + 1)).cwiseAbs().maxCoeff();
    }
    err = std::max(err, (x - t.x.col(2 * k + 2)).cwiseAbs().maxCoeff());
    r.per_interval(k) = err;
    r.local_error = std::max(r.local_error, err);
    for (int s = 0; s <= 2000; ++s) {
      const Eigen::VectorXd u = quadratic(t, k, s / 2000.0);
      r.overshoot = std::max({r.overshoot, (lo - u).maxCoeff(), (u - hi).maxCoeff()});
    }
  }
  return r;
}

void checkFidelity(const ArmProblem& p, const std::string& what) {
  const OptimizeReport rep = optimize(p);
  ASSERT_TRUE(rep.result.success) << what << ": " << rep.result.status;
  const oc::Trajectory& traj = rep.result.trajectory;
  const Replay mine = independentReplay(p, traj);
  std::printf("%s: J = %.9g, T = %.6g s, %d intervals after %d passes (%s); local error %.4g (this test's replay "
              "%.4g), overshoot %.4g (sampled %.4g), iterations %d\n",
              what.c_str(), rep.result.cost, rep.result.duration, rep.intervals, rep.refinements,
              rep.refinement_stop.c_str(), rep.local_error, mine.local_error, rep.replay_control_overshoot,
              mine.overshoot, rep.iterations);

  // The local error, as an independent replay measures it: to 3 %, overall and on every interval
  // that matters (within a decade of the largest).
  EXPECT_NEAR(rep.local_error, mine.local_error, 0.03 * mine.local_error) << what;
  ASSERT_EQ(rep.interval_errors.size(), mine.per_interval.size());
  for (Eigen::Index k = 0; k < mine.per_interval.size(); ++k)
    if (mine.per_interval(k) > 0.1 * mine.local_error) {
      EXPECT_NEAR(rep.interval_errors(k), mine.per_interval(k), 0.03 * mine.per_interval(k)) << what << " interval " << k;
    }

  // The overshoot is reported (exact extremes of the quadratics: at least the sampled one, and
  // above it by no more than the sampling misses near a vertex).
  EXPECT_GE(rep.replay_control_overshoot, mine.overshoot - 1e-12) << what;
  EXPECT_LE(rep.replay_control_overshoot, mine.overshoot + 1e-5) << what;
  const json summary = summaryJson(p, rep);
  EXPECT_EQ(summary["replay_control_overshoot"].get<double>(), rep.replay_control_overshoot);
  EXPECT_EQ(summary["refinements"].get<int>(), rep.refinements);
  EXPECT_EQ(summary["refinement_stop"].get<std::string>(), rep.refinement_stop);

  // The replay the library runs applies only torques within the bounds.
  const ArmDynamics dyn(p.model);
  const auto tr = oc::makeTranscription(p.transcription.method, dyn, p.problem, oc::Mesh(rep.mesh));
  const Eigen::VectorXd& lo = p.problem.u_lower;
  const Eigen::VectorXd& hi = p.problem.u_upper;
  double outside = 0.0;
  for (int k = 0; k < tr->intervals(); ++k)
    ASSERT_TRUE(oc::sampleInterval(*tr, rep.result.z, k, 32, [&](double, const Eigen::VectorXd&, const Eigen::VectorXd& u) {
      outside = std::max({outside, (lo - u).maxCoeff(), (u - hi).maxCoeff()});
    }));
  EXPECT_LE(outside, 0.0) << what;

  // Refinement met the tolerance, or stopped on stagnation naming the intervals (and warns).
  if (!p.transcription.tolerance) {
    EXPECT_EQ(rep.refinement_stop, "no tolerance given");
  } else if (!rep.tolerance_met) {
    EXPECT_TRUE(rep.refinement_stagnated) << what << ": " << rep.refinement_stop;
    EXPECT_EQ(rep.refinement_stop.rfind("stagnation: splitting did not halve the local error in [", 0), 0u)
        << rep.refinement_stop;
    bool warned = false;
    for (const std::string& w : optimizeWarnings(p, rep)) warned |= w.find("(refinement: stagnation") != std::string::npos;
    EXPECT_TRUE(warned) << what;
  } else {
    EXPECT_LE(rep.local_error, *p.transcription.tolerance);
  }
}

// Two links in a horizontal plane (both axes vertical: gravity does no work), from rest to rest in
// least time under |u| <= 6, 3 N m.
TEST(UnseenBangBang, TwoLinkMinimumTimeRestToRest) {
  const json model = {{"gravity", 9.81}, {"friction", 0.05},
                      {"links", {link(2700, 0.4, {0, 0, 1}, {0, 0, 0}, {0, 0.2, 0}),
                                 link(2700, 0.3, {0, 0, 1}, {0, 0.2, 0}, {0, 0.15, 0})}}};
  const json problem = {{"model", model},
                        {"initial_state", {0, 0, 0, 0}},
                        {"final_state", {1.2, -0.8, 0, 0}},
                        {"duration", {{"min", 0.2}, {"max", 3.0}}},
                        {"bounds", {{"u", {{-6, 6}, {-3, 3}}}, {"qd", {{-8, 8}, {-8, 8}}}}},
                        {"cost", {{"time", 1.0}, {"effort", 1e-3}}},
                        {"transcription", {{"method", "hermite-simpson"}, {"intervals", 20}, {"tolerance", 1e-4}}}};
  checkFidelity(writeAndLoad(problem, "two_link_min_time"), "2-link minimum time");
}

// One link hanging from a horizontal axis, swung up to the top at rest in least time under
// |u| <= 6 N m (less than its weight's 8.3 N m: it must swing back first).
TEST(UnseenBangBang, OneLinkMinimumTimeSwingUp) {
  const json model = {{"gravity", 9.81}, {"friction", 0.02},
                      {"links", {link(2700, 0.5, {1, 0, 0}, {0, 0, 0}, {0, 0.25, 0})}}};
  const double pi = 3.14159265358979323846;
  const json problem = {{"model", model},
                        {"initial_state", {-pi / 2, 0}},
                        {"final_state", {pi / 2, 0}},
                        {"duration", {{"min", 0.3}, {"max", 5.0}}},
                        {"bounds", {{"u", {{-6, 6}}}}},
                        {"cost", {{"time", 1.0}, {"effort", 1e-3}}},
                        {"transcription", {{"method", "hermite-simpson"}, {"intervals", 30}, {"tolerance", 1e-4}}}};
  checkFidelity(writeAndLoad(problem, "one_link_swing"), "1-link minimum-time swing-up");
}

// Another 2-link arm (a vertical first axis, a heavy second link) moved rest to rest in 1.5 s with
// the least peak torque, the bounds just above that peak (6.15 N m).
TEST(UnseenBangBang, TwoLinkPeakTorque) {
  const json model = {{"gravity", 9.81}, {"friction", {0.1, 0.05}},
                      {"links", {link(1500, 0.3, {0, 0, 1}, {0, 0, 0}, {0, 0.15, 0}),
                                 link(4000, 0.35, {1, 0, 0}, {0, 0.15, 0}, {0, 0.175, 0})}}};
  const json problem = {{"model", model},
                        {"initial_state", {0, 0, 0, 0}},
                        {"final_state", {1.5, 0.6, 0, 0}},
                        {"duration", 1.5},
                        {"bounds", {{"u", {{-6.15, 6.15}, {-6.15, 6.15}}}}},
                        {"cost", {{"peak", 1.0}, {"effort", 1e-3}}},
                        {"transcription", {{"method", "hermite-simpson"}, {"intervals", 20}, {"tolerance", 1e-4}}}};
  checkFidelity(writeAndLoad(problem, "two_link_peak"), "2-link peak torque");
}

// The shipped bang-bang problems, as they are: the same checks (no tolerance is given, so no
// refinement). Disabled: ~12 s of CPU (two 3-link solves on 100 intervals), a measurement for the
// README rather than a suite test; run with --gtest_also_run_disabled_tests.
TEST(BangBangFidelity, DISABLED_ShippedMinimumTimeAndPeakTorque) {
  for (const char* name : {"swing_up_min_time", "swing_up_peak"})
    checkFidelity(loadProblem(std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/" + name + ".json"), name);
}

}  // namespace
