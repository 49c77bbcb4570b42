// optimize() on the arm: MT-1 and SU-1 reach the CasADi + Ipopt reference optima, mesh refinement
// reaches its tolerance, several starts keep the best, a trajectory file warm-starts, joint-load
// limits hold, free final time and peak cost work, and NLopt agrees with Ipopt on a small mesh.
//
// References (CasADi 3.7 + Ipopt 3.11.9, exact Hessian, tol 1e-8, linear guess):
//   MT-1 Hermite-Simpson N = 50:  J = 150.428209757
//   SU-1 Hermite-Simpson N = 100: J = 136.102506994
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"

namespace {

using namespace armopt::arm_optimal_control;

std::string problemPath(const std::string& name) {
  return std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/" + name + ".json";
}

void print(const std::string& what, const OptimizeReport& r) {
  std::printf("%s: %s, J = %.10f, %d iterations, %d intervals, local error %.3g, resimulation %.3g, %.3f s\n",
              what.c_str(), r.result.status.c_str(), r.result.cost, r.iterations, r.intervals, r.local_error,
              r.resimulation_error, r.solve_seconds);
}

ArmProblem minTorque(int intervals) {
  ArmProblem p = loadProblem(problemPath("min_torque"));
  p.transcription.intervals = intervals;
  return p;
}

TEST(Optimize, MinTorqueReachesTheReferenceOptimum) {
  const OptimizeReport r = optimize(loadProblem(problemPath("min_torque")));
  print("MT-1 HS N=50", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 150.428209757, 1e-6 * 150.428209757);
  // The local error compares the midpoints too, whose Hermite interpolation is an order less
  // accurate than the knots (Betts 2010, §4.6.5): 3.3e-3 at N = 50 where the knots alone gave
  // 4.8e-4; the relative form is smaller (states of order 1-6).
  EXPECT_LT(r.local_error, 5e-3);
  EXPECT_LT(r.local_error_relative, r.local_error);
  EXPECT_EQ(r.replay_control_overshoot, 0.0);  // no control reaches its bound
  EXPECT_LT(r.result.max_defect, 1e-6);
  EXPECT_EQ(r.intervals, 50);
  EXPECT_EQ(r.hessian, "exact cost and dynamics");
  EXPECT_EQ(r.start, 0);
  EXPECT_EQ(r.start_description, "linear");
  // The boundary conditions hold exactly; the bounds hold.
  const auto& x = r.result.trajectory.x;
  EXPECT_NEAR(x(0, x.cols() - 1), 1.5707963267948966, 1e-12);
  EXPECT_LE(r.result.trajectory.u.cwiseAbs().maxCoeff(), 50 + 1e-6);
}

TEST(Optimize, SwingUpReachesTheReferenceOptimum) {
  const OptimizeReport r = optimize(loadProblem(problemPath("swing_up")));
  print("SU-1 HS N=100", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 136.102506994, 1e-6 * 136.102506994);
  // Knots and midpoints (see MinTorque): 1.1e-2 where the knots alone gave 8e-4 — this mesh is
  // too coarse for the default 1e-3, and the CLI warns.
  EXPECT_LT(r.local_error, 2e-2);
  EXPECT_GT(r.local_error, 1e-3);
  // u3 switches between its bounds: the quadratic interpolant overshoots +-8 N m a little.
  EXPECT_GT(r.replay_control_overshoot, 0.0);
  EXPECT_LT(r.replay_control_overshoot, 0.1);
  EXPECT_LE(r.result.trajectory.u.row(2).cwiseAbs().maxCoeff(), 8 + 1e-6);
  EXPECT_LE(r.result.trajectory.x.bottomRows(3).cwiseAbs().maxCoeff(), 6 + 1e-6);
}

TEST(Optimize, MeshRefinementReachesTheTolerance) {
  ArmProblem p = minTorque(12);
  p.transcription.tolerance = 2e-5;
  std::vector<std::string> lines;
  OptimizeOptions o;
  o.progress = [&](const std::string& s) { lines.push_back(s); };
  const OptimizeReport r = optimize(p, o);
  print("MT-1 refined from 12 intervals to 2e-5", r);
  ASSERT_TRUE(r.result.success);
  EXPECT_TRUE(r.tolerance_met);
  EXPECT_LE(r.local_error, 2e-5);
  EXPECT_GE(r.refinements, 1);
  EXPECT_GT(r.intervals, 12);
  EXPECT_EQ(static_cast<int>(r.mesh.size()), r.intervals);
  // Only the intervals over the tolerance were split: the mesh is not uniform.
  const auto [lo, hi] = std::minmax_element(r.mesh.begin(), r.mesh.end());
  EXPECT_GT(*hi / *lo, 1.5);
  int iterations = 0;
  for (const SolveRecord& s : r.history) iterations += s.iterations;
  EXPECT_EQ(iterations, r.iterations);
  // One progress line per solve, then why refinement ended.
  ASSERT_EQ(lines.size(), r.history.size() + 1);
  EXPECT_EQ(lines.back(), "refinement: tolerance met");
  EXPECT_EQ(r.refinement_stop, "tolerance met");
  // Warm starts: each refinement pass needs far fewer iterations than the cold first solve.
  ASSERT_GE(r.history.size(), 2u);
  EXPECT_LT(r.history.back().iterations, r.history.front().iterations);
  // The finer mesh's optimum is close to the fine uniform one (MT-1 HS N=100: 150.427003843).
  EXPECT_NEAR(r.result.cost, 150.427003843, 1e-3);
}

TEST(Optimize, SeveralStartsKeepTheBest) {
  OptimizeOptions o;
  o.starts = 4;
  const OptimizeReport r = optimize(minTorque(20), o);
  print("MT-1 N=20, 4 starts", r);
  ASSERT_EQ(r.history.size(), 4u);
  double best = INFINITY;
  std::set<std::string> phases;
  for (const SolveRecord& s : r.history) {
    phases.insert(s.phase);
    if (s.success) best = std::min(best, s.cost);
  }
  EXPECT_EQ(phases.size(), 4u);  // genuinely different starts
  EXPECT_NE(r.history[1].phase.find("swing back"), std::string::npos);
  EXPECT_NE(r.history[3].phase.find("perturbed"), std::string::npos);
  ASSERT_TRUE(r.result.success);
  EXPECT_EQ(r.result.cost, best);
  EXPECT_EQ(r.history[static_cast<std::size_t>(r.start)].cost, best);
  EXPECT_FALSE(r.start_description.empty());
}

TEST(Optimize, WarmStartFromATrajectoryFile) {
  const ArmProblem p = minTorque(30);
  const OptimizeReport cold = optimize(p);
  ASSERT_TRUE(cold.result.success);
  const std::string file = (std::filesystem::temp_directory_path() / "armopt_warm_start_test.csv").string();
  writeTrajectory(file, cold.result.trajectory, 3);
  ArmProblem q = p;
  q.initial_guess.file = file;
  const OptimizeReport warm = optimize(q);
  std::filesystem::remove(file);
  print("MT-1 N=30 cold", cold);
  print("MT-1 N=30 warm from its own optimum", warm);
  ASSERT_TRUE(warm.result.success);
  EXPECT_NEAR(warm.result.cost, cold.result.cost, 1e-8 * cold.result.cost);
  EXPECT_LE(warm.iterations, 12);
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_EQ(warm.start_description, "file " + file);
}

TEST(Optimize, JointTorqueLimitIsActiveAndHolds) {
  const ArmProblem p = minTorque(20);
  const OptimizeReport free = optimize(p);
  ASSERT_TRUE(free.result.success);
  const double limit = 0.8 * free.peak_joint_torque(1);
  ArmProblem q = p;
  q.joint_torque_limit(1) = limit;
  const OptimizeReport r = optimize(q);
  print("MT-1 N=20 with |r_2| <= 0.8 x free peak", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_LE(r.peak_joint_torque(1), limit * (1 + 1e-6));
  EXPECT_GT(r.peak_joint_torque(1), limit * (1 - 1e-3));  // active
  EXPECT_GT(r.result.cost, free.result.cost);
  EXPECT_EQ(r.hessian, "exact cost and dynamics; exact joint-load constraint");
  // Checked afterwards along the replayed trajectory (the NLP sees the nodes only): the replay
  // starts at every knot, so its peak is at least the knots'; between the nodes the load may
  // overshoot the limit the NLP imposes at the nodes only: on this coarse mesh (N = 20, local
  // error 1e-2) by 1.0 %, on SU-1 refined to 1e-4 by 0.24 %. A broken replay is far off either way.
  std::printf("  replayed peak |r_2| %.9g vs limit %.9g (nodes %.9g)\n", r.replayed_peak_joint_torque(1), limit,
              r.peak_joint_torque(1));
  EXPECT_GE(r.replayed_peak_joint_torque(1), limit * (1 - 1e-3));
  EXPECT_LE(r.replayed_peak_joint_torque(1), limit * 1.02);
  EXPECT_GE(r.replayed_peak_joint_force(0), r.peak_joint_force(0) * (1 - 1e-2));
}

TEST(Optimize, FreeFinalTimeAndPeakCost) {
  ArmProblem p = minTorque(20);
  p.problem.free_time = armopt::optimal_control::FreeTime{0.3, 4.0};
  p.problem.cost = {0.002, 1.0, 0.0};
  const OptimizeReport t = optimize(p);
  print("MT-1 N=20 minimum time", t);
  ASSERT_TRUE(t.result.success) << t.result.status;
  EXPECT_GE(t.result.duration, 0.3 - 1e-9);
  EXPECT_LE(t.result.duration, 4.0 + 1e-9);
  EXPECT_LT(t.result.duration, 2.0);  // faster than MT-1's fixed 2 s
  EXPECT_NEAR(t.result.trajectory.t(t.result.trajectory.t.size() - 1), t.result.duration, 1e-12);

  ArmProblem q = minTorque(20);
  const OptimizeReport effort = optimize(q);
  q.problem.cost = {0.01, 0.0, 1.0};
  const OptimizeReport peak = optimize(q);
  print("MT-1 N=20 peak", peak);
  ASSERT_TRUE(peak.result.success) << peak.result.status;
  EXPECT_LT(peak.peak_u.maxCoeff(), effort.peak_u.maxCoeff());
}

// Starts in parallel processes are the same computation as starts one by one: every record and
// the optimum agree to the last bit (doubles compared with ==), whatever the number of processes.
TEST(Optimize, ParallelStartsEqualSequentialStarts) {
  OptimizeOptions o;
  o.starts = 4;
  o.threads = 1;
  const OptimizeReport one = optimize(minTorque(16), o);
  EXPECT_EQ(one.start_processes, 1);
  for (int threads : {2, 3}) {
    o.threads = threads;
    const OptimizeReport par = optimize(minTorque(16), o);
    EXPECT_EQ(par.start_processes, threads);
    ASSERT_EQ(par.history.size(), one.history.size());
    for (std::size_t k = 0; k < one.history.size(); ++k) {
      EXPECT_EQ(par.history[k].phase, one.history[k].phase);
      EXPECT_EQ(par.history[k].cost, one.history[k].cost) << par.history[k].phase;
      EXPECT_EQ(par.history[k].iterations, one.history[k].iterations) << par.history[k].phase;
      EXPECT_EQ(par.history[k].status, one.history[k].status);
    }
    EXPECT_EQ(par.start, one.start);
    EXPECT_EQ(par.result.cost, one.result.cost);
    EXPECT_TRUE(par.result.z == one.result.z);
    EXPECT_TRUE(par.result.lambda == one.result.lambda);
    EXPECT_TRUE(par.result.trajectory.x == one.result.trajectory.x);
    EXPECT_EQ(par.local_error, one.local_error);
  }
  o.threads = -1;
  EXPECT_THROW(optimize(minTorque(16), o), std::invalid_argument);
}

TEST(Optimize, NloptAgreesWithIpoptOnASmallMesh) {
  // The same NLP through both back ends: NLopt's SLSQP started at Ipopt's optimum stays there
  // (from the linear guess, on so coarse a mesh, the two may find different local optima).
  ArmProblem p = minTorque(8);
  const OptimizeReport ip = optimize(p);
  ASSERT_TRUE(ip.result.success);
  p.solver.name = Solver::Nlopt;
  p.solver.algorithm = "LD_SLSQP";
  OptimizeOptions o;
  o.guess = &ip.result.trajectory;
  const OptimizeReport nl = optimize(p, o);
  print("MT-1 N=8 ipopt", ip);
  print("MT-1 N=8 nlopt from ipopt's optimum", nl);
  ASSERT_TRUE(nl.result.success) << nl.result.status << " " << nl.result.detail;
  EXPECT_NEAR(nl.result.cost, ip.result.cost, 1e-6 * ip.result.cost);
  EXPECT_EQ(nl.hessian, "none (NLopt LD_SLSQP)");
  // Ipopt options make no sense for an NLopt problem: refused, not ignored.
  o.ipopt_options = {{"mu_init", "1"}};
  EXPECT_THROW(optimize(p, o), std::invalid_argument);
}

TEST(Optimize, AnInfeasibleProblemFailsPlainly) {
  ArmProblem p = minTorque(10);
  p.problem.u_lower = -Eigen::Vector3d::Ones();
  p.problem.u_upper = Eigen::Vector3d::Ones();  // 1 N m cannot lift the arm in 2 s at |qd| <= 6
  const OptimizeReport r = optimize(p);
  EXPECT_FALSE(r.result.success);
  EXPECT_FALSE(r.result.status.empty());
  EXPECT_EQ(r.result.trajectory.t.size(), 21);  // the last iterate, for inspection
}

}  // namespace
