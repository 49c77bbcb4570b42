// optimize() on the arm: MT-1 and SU-1 reach the CasADi + Ipopt reference optima, mesh refinement
// reaches its tolerance, several starts keep the best, a trajectory file warm-starts, joint-load
// limits hold, free final time and peak cost work, and NLopt agrees with Ipopt on a small mesh.
// The figures README.md quotes ("Trajectory optimization": the joint-load example, mesh
// refinement, "Against CasADi") are asserted here, at tolerances from the method:
// - cost: 1e-6 relative. Ipopt stops at tol 1e-8 on the scaled problem (defect rows divided by
//   h_k), so the optimum is known to about that; 1e-6 leaves room for roundoff on another build
//   and is 5 times finer than the closest two optima quoted (SU-1 N = 200 and refined: 5e-6).
// - iterations: +-5 %. The path is deterministic for one build, but its roundoff (MUMPS's pivots,
//   BLAS kernels chosen by CPU) is not the same on every machine, and a few iterations move with
//   it; a lost warm start or a broken derivative costs far more than 5 %.
// - intervals and refinement passes: exactly. A split is decided by an interval's error against
//   the tolerance; roundoff moves the errors by ~1e-7 relative, which flips a split only for an
//   interval that close to the tolerance.
// - local error: to the digits the README prints (the replay is DOPRI5 at rtol 1e-10).
//
// Outside references: CasADi 3.7 with Ipopt 3.11.9 (MUMPS, exact Hessian by CasADi's AD, tol 1e-8,
// CasADi's other defaults, so Ipopt's gradient-based scaling), the same transcription and mesh,
// linear guess; the README's "Against CasADi" table lists them with CasADi's iterations and times:
//   MT-1 Hermite-Simpson N = 50:  J = 150.428209757
//   MT-1 Hermite-Simpson N = 100: J = 150.427003843
//   SU-1 Hermite-Simpson N = 100: J = 136.102506994
//   SU-1 Hermite-Simpson N = 200: J = 136.079906402
//   SU-1 Hermite-Simpson N = 400: J = 136.081274 (quoted to 9 digits)
//   SU-1 trapezoidal N = 100:     J = 140.976319481, a local optimum above armopt's (136.98)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "arm_optimal_control/helpers.hpp"
#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"

namespace {

using namespace armopt::arm_optimal_control;

using armopt::arm_optimal_control::test::problemPath;

void print(const std::string& what, const OptimizeReport& r) {
  std::printf("%s: %s, J = %.10f, %d iterations, %d intervals, local error %.3g, resimulation %.3g, %.3f s\n",
              what.c_str(), r.result.status.c_str(), r.result.cost, r.iterations, r.intervals, r.local_error,
              r.resimulation_error, r.solve_seconds);
  if (r.history.size() > 1) {
    std::printf("  iterations per solve:");
    for (const SolveRecord& s : r.history) std::printf(" %d%s", s.iterations, s.duals ? " (primal-dual)" : "");
    std::printf("\n");
  }
}

// Iterations against the README's figure: within 5 % (rounded up; see the top for why).
void expectIterations(int iterations, int readme) {
  EXPECT_NEAR(iterations, readme, std::ceil(0.05 * readme)) << "README quotes " << readme << " iterations";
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
  EXPECT_NEAR(r.result.cost, 150.428209757, 1e-6 * 150.428209757);  // CasADi (see the top)
  EXPECT_NEAR(r.result.cost, 150.428209703, 1e-6 * 150.428209703);  // README, armopt's own
  expectIterations(r.iterations, 25);
  // The local error compares the midpoints too, whose Hermite interpolation is an order less
  // accurate than the knots (Betts 2010, §4.6.5): 3.26e-3 at N = 50 (README) where the knots
  // alone gave 4.8e-4; the relative form is smaller (states of order 1-6).
  EXPECT_NEAR(r.local_error, 3.26e-3, 0.005e-3);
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

TEST(Optimize, MinTorqueOnAFinerMesh) {
  const OptimizeReport r = optimize(minTorque(100));
  print("MT-1 HS N=100", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 150.427003843, 1e-6 * 150.427003843);  // CasADi (see the top)
  EXPECT_NEAR(r.result.cost, 150.427003848, 1e-6 * 150.427003848);  // README, armopt's own
  expectIterations(r.iterations, 29);
  // README: 5.44e-4, under the default 1e-3: the one row of the table that does not warn.
  EXPECT_NEAR(r.local_error, 5.44e-4, 0.005e-4);
}

TEST(Optimize, SwingUpReachesTheReferenceOptimum) {
  const OptimizeReport r = optimize(loadProblem(problemPath("swing_up")));
  print("SU-1 HS N=100", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 136.102506994, 1e-6 * 136.102506994);  // CasADi (see the top)
  EXPECT_NEAR(r.result.cost, 136.102506641, 1e-6 * 136.102506641);  // README, armopt's own
  expectIterations(r.iterations, 180);
  // Knots and midpoints (see MinTorque): README 1.08e-2 where the knots alone gave 8e-4 — this
  // mesh is too coarse for the default 1e-3, and the CLI warns.
  EXPECT_NEAR(r.local_error, 1.08e-2, 0.005e-2);
  EXPECT_GT(r.local_error, kDefaultLocalErrorTolerance);
  // u3 switches between its bounds: the quadratic interpolant overshoots +-8 N m a little.
  EXPECT_GT(r.replay_control_overshoot, 0.0);
  EXPECT_LT(r.replay_control_overshoot, 0.1);
  EXPECT_LE(r.result.trajectory.u.row(2).cwiseAbs().maxCoeff(), 8 + 1e-6);
  EXPECT_LE(r.result.trajectory.x.bottomRows(3).cwiseAbs().maxCoeff(), 6 + 1e-6);
  // README: joint 2's constraint torque peaks at 15.6 N m at the nodes of this optimum (what the
  // load-limit example's |r2| <= 7 cuts).
  EXPECT_NEAR(r.peak_joint_torque(1), 15.6, 0.05);
}

TEST(Optimize, SwingUpOnAFinerMesh) {
  ArmProblem p = loadProblem(problemPath("swing_up"));
  p.transcription.intervals = 200;
  const OptimizeReport r = optimize(p);
  print("SU-1 HS N=200", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 136.079906402, 1e-6 * 136.079906402);  // CasADi (see the top)
  EXPECT_NEAR(r.result.cost, 136.079906202, 1e-6 * 136.079906202);  // README, armopt's own
  expectIterations(r.iterations, 180);
  // README: 4.50e-3, still over the default 1e-3 (and the CLI warns).
  EXPECT_NEAR(r.local_error, 4.50e-3, 0.005e-3);
}

TEST(Optimize, SwingUpTrapezoidal) {
  ArmProblem p = loadProblem(problemPath("swing_up"));
  p.transcription.method = armopt::optimal_control::Transcription::Method::Trapezoidal;
  const OptimizeReport r = optimize(p);
  print("SU-1 trapezoidal N=100", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  // armopt's own optimum (README); CasADi's solve of the same NLP from the same guess ends in
  // another local optimum, 140.976319481 (see the top), 2.9 % above it.
  EXPECT_NEAR(r.result.cost, 136.981833928, 1e-6 * 136.981833928);
  EXPECT_LT(r.result.cost, 140.976319481);
  expectIterations(r.iterations, 138);
  EXPECT_NEAR(r.local_error, 5.17e-2, 0.005e-2);                    // README: 5.17e-2 (warns)
  EXPECT_EQ(r.replay_control_overshoot, 0.0);  // the linear interpolant stays within the bounds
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
  // The finer mesh's optimum is close to the fine uniform one (MT-1 HS N=100: 150.427003843,
  // CasADi, see the top).
  EXPECT_NEAR(r.result.cost, 150.427003843, 1e-3);
}

// README ("Mesh refinement", "Against CasADi"): SU-1 from 25 intervals refined to 1e-4.
TEST(Optimize, SwingUpRefinedFrom25IntervalsReachesTheTolerance) {
  ArmProblem p = loadProblem(problemPath("swing_up"));
  p.transcription.intervals = 25;
  p.transcription.tolerance = 1e-4;
  const OptimizeReport r = optimize(p);
  print("SU-1 HS from N=25 refined to 1e-4", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_NEAR(r.result.cost, 136.080532775, 1e-6 * 136.080532775);
  EXPECT_EQ(r.intervals, 169);
  EXPECT_EQ(r.refinements, 4);
  ASSERT_EQ(r.history.size(), 5u);  // no pass needed a retry
  expectIterations(r.iterations, 291);
  EXPECT_NEAR(r.local_error, 8.22e-5, 0.005e-5);
  // The first three passes start too far from their optimum for the carried multipliers (their
  // interpolated points' scaled defects exceed refinement_duals_max_defect): primal only, 149,
  // 41 and 19 iterations; the last starts primal-dual and takes 4 (primal only: 18).
  for (std::size_t k = 1; k < 4; ++k) EXPECT_FALSE(r.history[k].duals) << k;
  EXPECT_TRUE(r.history[4].duals);
  EXPECT_LE(r.history[4].iterations, 6);
  EXPECT_TRUE(r.tolerance_met);
  EXPECT_EQ(r.refinement_stop, "tolerance met");
  EXPECT_FALSE(r.refinement_stagnated);
  // Against the finest reference, CasADi's N = 400 (see the top): within the spread of the fine
  // uniform optima (N = 200 136.079906 to N = 400 136.081274: 1.4e-3), the discretization's own
  // effect on the cost at these meshes.
  EXPECT_NEAR(r.result.cost, 136.081274, 1.4e-3);
}

// README ("The joint-load example"): examples/problems/swing_up_load_limit.json as the example
// program and `armopt optimize` solve it. The most expensive test of the file (~11-14 s of CPU,
// two thirds of it the first solve): it is the figure the README and the example quote, and no
// cheaper problem has the same figures.
TEST(Optimize, LoadLimitExampleStagnatesWhereBoundsSwitch) {
  const ArmProblem p = loadProblem(problemPath("swing_up_load_limit"));
  const double limit = p.joint_torque_limit(1);
  ASSERT_EQ(limit, 7.0);
  const OptimizeReport r = optimize(p);
  print("SU-1 with |r2| <= 7, refined towards 1e-4", r);
  ASSERT_TRUE(r.result.success) << r.result.status;
  EXPECT_EQ(r.result.status, "Solve_Succeeded");
  // The first mesh (N = 100), then one refinement pass.
  ASSERT_EQ(r.history.size(), 2u);
  EXPECT_EQ(r.history[0].intervals, 100);
  EXPECT_NEAR(r.history[0].cost, 145.918705090, 1e-6 * 145.918705090);
  expectIterations(r.history[0].iterations, 289);
  EXPECT_NEAR(r.result.cost, 145.694766760, 1e-6 * 145.694766760);
  EXPECT_GT(r.result.cost, 136.102506641);  // SU-1 without the limit, N = 100 (README)
  EXPECT_EQ(r.intervals, 151);
  EXPECT_EQ(r.refinements, 1);
  expectIterations(r.iterations, 354);
  // The pass split the intervals over 1e-4, but the error fails to halve where a bound switches
  // (qd3 reaches -6 rad/s at 0.49 s, u3 leaves +8 N m at 2.04 s: corners of the solution):
  // refinement stops and names them, with the tolerance not met.
  EXPECT_NEAR(r.local_error, 6.02e-3, 0.005e-3);
  EXPECT_FALSE(r.tolerance_met);
  EXPECT_TRUE(r.refinement_stagnated);
  EXPECT_EQ(r.refinement_stop,
            "stagnation: splitting did not halve the local error in [0.48, 0.51] s, [2.01, 2.04] s (typically a "
            "control switch: more intervals there will not converge at the scheme's order)");
  // The limit is active: at the nodes the load is at it to Ipopt's constraint tolerance.
  EXPECT_NEAR(r.peak_joint_torque(1), limit, 1e-6 * limit);

  // Between the nodes the replay may exceed it. Replayed from every knot, its peak is at least the
  // nodes' (the knots are samples). Above: each replayed state is within the local error e of the
  // solution (max-norm; measured at the midpoints and ends, the replay's deviation grows from 0 at
  // the knot in between), which moves |r2| by at most sum_i |d|r2|/dx_i| e to first order; the
  // clamped control, within the overshoot, moves it by at most sum_i |d|r2|/du_i| times that. The
  // gradients, from the constraint's exact Jacobian (row g = |r2|^2 / R^2), at their largest over
  // the nodes: the band assumes the solution's own load varies little between nodes 0.01 s apart.
  JointLoadConstraint c(p.model, Eigen::VectorXd::Constant(3, INFINITY), Eigen::Vector3d(INFINITY, limit, INFINITY));
  ASSERT_EQ(c.ng(), 1);
  double grad_x = 0.0, grad_u = 0.0;
  Eigen::VectorXd g(1);
  Eigen::MatrixXd Gx(1, 6), Gu(1, 3);
  const auto& traj = r.result.trajectory;
  for (Eigen::Index j = 0; j < traj.x.cols(); ++j) {
    c.jacobian(traj.x.col(j), traj.u.col(j), g, Gx, Gu);
    const double load = limit * std::sqrt(g(0));          // |r2|
    const double scale = limit * limit / (2.0 * load);  // d|r2| = R^2 / (2 |r2|) dg
    grad_x = std::max(grad_x, scale * Gx.cwiseAbs().sum());
    grad_u = std::max(grad_u, scale * Gu.cwiseAbs().sum());
  }
  const double band = grad_x * r.local_error + grad_u * r.replay_control_overshoot;
  const double replayed = r.replayed_peak_joint_torque(1);
  std::printf("  |r2|: nodes %.9g, replayed %.9g (%+.3f %%), band from the local error %.3g (gradients %.3g, %.3g)\n",
              r.peak_joint_torque(1), replayed, 100.0 * (replayed / limit - 1.0), band, grad_x, grad_u);
  EXPECT_GE(replayed, r.peak_joint_torque(1));
  EXPECT_LE(replayed - limit, band);
  // README: 7.0184, 0.26 % over the limit, and the warning says so.
  EXPECT_NEAR(replayed, 7.0184, 0.00005);
  const std::vector<std::string> warnings = optimizeWarnings(p, r);
  bool load_warning = false, tolerance_warning = false;
  for (const std::string& w : warnings) {
    load_warning |= w.find("joint load |r2| reaches 7.01839 between the nodes (replayed), over its limit 7 by 0.26 %") == 0;
    tolerance_warning |= w.find("local error 0.00602 exceeds transcription.tolerance 0.0001 (refinement: stagnation") == 0;
  }
  EXPECT_TRUE(load_warning);
  EXPECT_TRUE(tolerance_warning);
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
  // error 2.7e-2) by 1.0 %, in the load-limit example (local error 6e-3) by 0.26 %. A broken replay
  // is far off either way.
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
