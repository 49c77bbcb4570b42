// Warm starts of optimize() from a trajectory file: with the multipliers saved beside it
// (traj.duals.json) a warm start from an optimum stays there in a few iterations, at the same
// cost; without them (primal only) it stays there too; multipliers that do not fit (another
// mesh, another solve) are not used and the report says why; a refined solution restarts on
// its own mesh; a malformed duals file is refused naming the key.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "arm_optimal_control/helpers.hpp"
#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/optimal_control/mesh_refinement.hpp"

namespace {

using namespace armopt::arm_optimal_control;
namespace fs = std::filesystem;

using armopt::arm_optimal_control::test::problemPath;

void printSolve(const std::string& what, const OptimizeReport& r) {
  std::printf("%s: %s, J = %.12f, %d iterations, %d intervals, %.3f s (functions %.3f s); %s\n", what.c_str(),
              r.result.status.c_str(), r.result.cost, r.iterations, r.intervals, r.solve_seconds, r.function_seconds,
              r.warm_start_note.c_str());
}

// A scratch directory per test.
class WarmStartFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("armopt_warm_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // What `armopt optimize --out file` writes: the trajectory and its multipliers.
  std::string save(const OptimizeReport& r, const std::string& name) const {
    const std::string file = path(name);
    writeTrajectory(file, r.result.trajectory, 3);
    writeDuals(dualsPathFor(file), r.method, r.mesh, r.result);
    return file;
  }
  fs::path dir_;
};

TEST(DualsFile, PathIsBesideTheTrajectory) {
  EXPECT_EQ(dualsPathFor("out/traj.csv"), "out/traj.duals.json");
  EXPECT_EQ(dualsPathFor("traj"), "traj.duals.json");
  EXPECT_EQ(dualsPathFor("a.b/traj.txt"), "a.b/traj.txt.duals.json");
}

TEST_F(WarmStartFile, SwingUpFromItsOptimumWithAndWithoutMultipliers) {
  const ArmProblem p = loadProblem(problemPath("swing_up"));  // SU-1, HS N = 100
  const OptimizeReport cold = optimize(p);
  ASSERT_TRUE(cold.result.success);
  const std::string file = save(cold, "su.csv");

  // The saved multipliers round-trip exactly.
  const SavedDuals saved = readDuals(dualsPathFor(file));
  EXPECT_EQ(saved.z, cold.result.z);
  EXPECT_EQ(saved.duals.lambda, cold.result.lambda);
  EXPECT_EQ(saved.duals.z_upper, cold.result.z_upper);
  EXPECT_EQ(saved.duals.barrier, cold.result.barrier);
  EXPECT_EQ(saved.method, armopt::optimal_control::Transcription::Method::HermiteSimpson);
  EXPECT_TRUE(saved.success);

  ArmProblem q = p;
  q.initial_guess.file = file;
  const OptimizeReport dual = optimize(q);
  printSolve("SU-1 cold", cold);
  printSolve("SU-1 primal-dual warm start from its optimum", dual);
  ASSERT_TRUE(dual.result.success);
  EXPECT_TRUE(dual.dual_warm_start) << dual.warm_start_note;
  EXPECT_LE(dual.iterations, 5);
  EXPECT_NEAR(dual.result.cost, cold.result.cost, 1e-9 * cold.result.cost);
  EXPECT_NE(dual.start_description.find("with multipliers"), std::string::npos);

  // Primal only (no duals file): the on-mesh warm settings keep it at the optimum too.
  fs::remove(dualsPathFor(file));
  const OptimizeReport primal = optimize(q);
  printSolve("SU-1 primal warm start from its optimum", primal);
  ASSERT_TRUE(primal.result.success);
  EXPECT_FALSE(primal.dual_warm_start);
  EXPECT_NE(primal.warm_start_note.find("no saved multipliers"), std::string::npos) << primal.warm_start_note;
  EXPECT_LE(primal.iterations, 10);
  EXPECT_NEAR(primal.result.cost, cold.result.cost, 1e-9 * cold.result.cost);
}

TEST_F(WarmStartFile, MultipliersThatDoNotFitAreNotUsed) {
  ArmProblem p = loadProblem(problemPath("min_torque"));
  p.transcription.intervals = 20;
  const OptimizeReport r20 = optimize(p);
  ASSERT_TRUE(r20.result.success);
  const std::string f20 = save(r20, "mt20.csv");

  // Another mesh: primal only (interpolated), the note names the mismatch.
  ArmProblem q = p;
  q.transcription.intervals = 25;
  q.initial_guess.file = f20;
  const OptimizeReport other = optimize(q);
  printSolve("MT-1 N=25 from the N=20 files", other);
  ASSERT_TRUE(other.result.success);
  EXPECT_FALSE(other.dual_warm_start);
  EXPECT_NE(other.warm_start_note.find("20 intervals"), std::string::npos) << other.warm_start_note;

  // Another method on the same number of intervals.
  q = p;
  q.transcription.method = armopt::optimal_control::Transcription::Method::Trapezoidal;
  q.initial_guess.file = f20;
  const OptimizeReport trap = optimize(q);
  EXPECT_FALSE(trap.dual_warm_start);
  EXPECT_NE(trap.warm_start_note.find("hermite-simpson"), std::string::npos) << trap.warm_start_note;

  // A stale duals file: the trajectory was overwritten by another solve.
  ArmProblem other_task = p;
  other_task.problem.final_state(0) = 1.0;
  const OptimizeReport r_other = optimize(other_task);
  ASSERT_TRUE(r_other.result.success);
  writeTrajectory(f20, r_other.result.trajectory, 3);  // the duals file still holds r20's
  q = p;
  q.initial_guess.file = f20;
  const OptimizeReport stale = optimize(q);
  EXPECT_FALSE(stale.dual_warm_start);
  EXPECT_NE(stale.warm_start_note.find("another solve"), std::string::npos) << stale.warm_start_note;
  ASSERT_TRUE(stale.result.success);
  EXPECT_NEAR(stale.result.cost, r20.result.cost, 1e-6 * r20.result.cost);
}

TEST_F(WarmStartFile, ARefinedSolutionRestartsOnItsOwnMesh) {
  ArmProblem p = loadProblem(problemPath("min_torque"));
  p.transcription.intervals = 12;
  p.transcription.tolerance = 2e-5;
  const OptimizeReport refined = optimize(p);
  ASSERT_TRUE(refined.result.success);
  ASSERT_GE(refined.refinements, 1);
  ASSERT_TRUE(refined.tolerance_met);
  ArmProblem q = p;
  q.initial_guess.file = save(refined, "refined.csv");
  const OptimizeReport warm = optimize(q);
  printSolve("MT-1 refined from 12 intervals to 2e-5", refined);
  printSolve("MT-1 warm start from the refined files", warm);
  ASSERT_TRUE(warm.result.success);
  EXPECT_TRUE(warm.dual_warm_start) << warm.warm_start_note;
  EXPECT_EQ(warm.intervals, refined.intervals);
  EXPECT_EQ(warm.refinements, 0);
  EXPECT_LE(warm.iterations, 5);
  EXPECT_NEAR(warm.result.cost, refined.result.cost, 1e-9 * refined.result.cost);
}

TEST_F(WarmStartFile, AMalformedDualsFileIsRefusedNamingTheKey) {
  ArmProblem p = loadProblem(problemPath("min_torque"));
  p.transcription.intervals = 8;
  const OptimizeReport r = optimize(p);
  const std::string file = save(r, "mt8.csv");
  nlohmann::json j = nlohmann::json::parse(std::ifstream(dualsPathFor(file)));
  j["lambda"].erase(0);
  std::ofstream(dualsPathFor(file)) << j.dump();
  ArmProblem q = p;
  q.initial_guess.file = file;
  try {
    optimize(q);
    FAIL() << "a malformed duals file was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mt8.duals.json"), std::string::npos) << what;
    EXPECT_NE(what.find("lambda"), std::string::npos) << what;
    EXPECT_NE(what.find("delete it"), std::string::npos) << what;
  }
}

TEST_F(WarmStartFile, ADualsFileWithAKeyGivenTwiceIsRefused) {
  const std::string file = path("twice.duals.json");
  std::ofstream(file) << R"({"format": "armopt duals 1", "method": "trapezoidal", "method": "hermite-simpson"})";
  try {
    readDuals(file);
    FAIL() << "a duals file with a key given twice was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file + ": method: duplicate key"), std::string::npos) << what;
    EXPECT_NE(what.find("delete it"), std::string::npos) << what;
  }
}

}  // namespace

// Multipliers carried to a refined mesh (optimal_control::interpolateDuals): onto the same mesh
// they come back unchanged; onto a finer one they approach the fine solve's own as h shrinks
// (a copy would not); across a mesh-refinement pass they let the re-solve start primal-dual, which
// takes markedly fewer Ipopt iterations than the primal-only start and ends at the same optimum.
namespace {

using namespace armopt::arm_optimal_control;

ArmProblem minTorque(int intervals, double tolerance) {
  ArmProblem p = loadProblem(std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/min_torque.json");
  p.transcription.intervals = intervals;
  p.transcription.tolerance = tolerance;
  return p;
}

void printPasses(const char* what, const OptimizeReport& r) {
  std::printf("%s: J = %.12f on %d intervals, %d passes (%s), iterations:", what, r.result.cost, r.intervals,
              r.refinements, r.refinement_stop.c_str());
  for (const SolveRecord& s : r.history) std::printf(" %d%s", s.iterations, s.duals ? "pd" : "");
  std::printf(", local error %.3g\n", r.local_error);
}

// Onto its own mesh every multiplier maps to itself: the density conversions (divide by the old
// node weight or interval length, multiply by the new) cancel, and the interpolation is at the
// sample times. A problem with joint-load rows, a free final time and a peak cost has every kind.
TEST(InterpolateDuals, OntoTheSameMeshTheyAreUnchanged) {
  ArmProblem p = minTorque(8, 1e-3);
  p.joint_torque_limit(1) = 40.0;
  p.problem.free_time = armopt::optimal_control::FreeTime{1.5, 2.5, 2.0};
  p.problem.cost.peak = 0.1;
  const ArmDynamics dyn(p.model);
  const JointLoadConstraint loads(p.model, p.joint_force_limit, p.joint_torque_limit);
  for (const auto method : {armopt::optimal_control::Transcription::Method::HermiteSimpson,
                            armopt::optimal_control::Transcription::Method::Trapezoidal}) {
    const auto tr = armopt::optimal_control::makeTranscription(method, dyn, p.problem,
                                                               armopt::optimal_control::Mesh({1, 2, 1, 3, 1}), &loads);
    const Eigen::VectorXd z = tr->initialGuess();
    armopt::optimal_control::Duals d;
    d.lambda = Eigen::VectorXd::LinSpaced(tr->numConstraints(), -3.0, 5.0);
    d.z_lower = Eigen::VectorXd::LinSpaced(tr->numVariables(), 0.5, 2.0);
    d.z_upper = Eigen::VectorXd::LinSpaced(tr->numVariables(), 3.0, 0.1);
    d.barrier = 1e-9;
    const armopt::optimal_control::Duals e = armopt::optimal_control::interpolateDuals(*tr, z, d, *tr, z);
    EXPECT_LE((e.lambda - d.lambda).cwiseAbs().maxCoeff(), 1e-13 * 5.0) << tr->name();
    EXPECT_LE((e.z_lower - d.z_lower).cwiseAbs().maxCoeff(), 1e-13 * 2.0) << tr->name();
    EXPECT_LE((e.z_upper - d.z_upper).cwiseAbs().maxCoeff(), 1e-13 * 3.0) << tr->name();
    EXPECT_EQ(e.barrier, d.barrier);
    d.lambda.resize(3);
    EXPECT_THROW(armopt::optimal_control::interpolateDuals(*tr, z, d, *tr, z), std::invalid_argument);
  }
}

// The carried multipliers approximate the fine mesh's own: MT-1 solved on N intervals and carried
// onto 2N (every interval halved), against the 2N-interval solve's, for N = 20 and 40. Both are
// discretizations of the same costate and path multipliers, so the difference shrinks with h; a
// Hermite row's multiplier merely copied from its coarse interval stays off by h_old / h_new = 2.
struct Carried {
  double hermite = 0, simpson = 0, copied = 0;  // RMS differences relative to the fine values' RMS
};

Carried carriedAgainstFine(const ArmProblem& p, int coarse_intervals) {
  namespace oc = armopt::optimal_control;
  const ArmDynamics dyn(p.model);
  const auto coarse = oc::makeTranscription(p.transcription.method, dyn, p.problem, oc::Mesh(coarse_intervals));
  const auto fine = oc::makeTranscription(p.transcription.method, dyn, p.problem, oc::Mesh(2 * coarse_intervals));
  const oc::IpoptOptions o = ipoptOptionsFor(p, WarmStart::cold, {});
  const oc::Result rc = oc::solveIpopt(*coarse, coarse->initialGuess(), o);
  const oc::Result rf = oc::solveIpopt(*fine, fine->initialGuess(), o);
  EXPECT_TRUE(rc.success && rf.success);
  const Eigen::VectorXd z0 = oc::interpolateSolution(*coarse, rc.z, *fine);
  const oc::Duals carried =
      oc::interpolateDuals(*coarse, rc.z, oc::Duals{rc.lambda, rc.z_lower, rc.z_upper, rc.barrier}, *fine, z0);
  // Root-mean-square differences over the rows of each kind, relative to the fine values' own:
  // the max-norm would be set by the junctions of the velocity-bound arcs, where the costate has
  // a corner that no mesh resolves better than its own spacing.
  const int nx = fine->nx(), rows = 2 * nx;
  double hermite_scale = 0, simpson_scale = 0;
  Carried c;
  for (int k = 0; k < fine->intervals(); ++k) {
    const auto a = carried.lambda.segment(k * rows, rows), b = rf.lambda.segment(k * rows, rows);
    c.hermite += (a.head(nx) - b.head(nx)).squaredNorm();
    c.simpson += (a.tail(nx) - b.tail(nx)).squaredNorm();
    c.copied += (rc.lambda.segment((k / 2) * rows, nx) - b.head(nx)).squaredNorm();
    hermite_scale += b.head(nx).squaredNorm();
    simpson_scale += b.tail(nx).squaredNorm();
  }
  c.hermite = std::sqrt(c.hermite / hermite_scale);
  c.copied = std::sqrt(c.copied / hermite_scale);
  c.simpson = std::sqrt(c.simpson / simpson_scale);
  std::printf("N = %d carried onto %d, against its own solve: Hermite rows %.3g (copied: %.3g), Simpson rows %.3g\n",
              coarse_intervals, 2 * coarse_intervals, c.hermite, c.copied, c.simpson);
  return c;
}

TEST(InterpolateDuals, ApproximateTheFineMeshsOwnMultipliers) {
  const ArmProblem p = minTorque(20, 1e-3);
  const Carried c20 = carriedAgainstFine(p, 20), c40 = carriedAgainstFine(p, 40);
  // First order in h at least: halving h at least halves the difference (a little slack for
  // the pre-asymptotic regime).
  EXPECT_LT(c40.hermite, 0.6 * c20.hermite);
  EXPECT_LT(c40.simpson, 0.6 * c20.simpson);
  // A copy does not converge: it stays off by about the factor 2 (relative difference ~1).
  EXPECT_GT(c40.copied, 0.5);
  EXPECT_GT(c40.copied, 5 * c40.hermite);
}

// optimize(): a refinement pass whose interpolated point is near its optimum starts primal-dual
// from the carried multipliers, in markedly fewer iterations than the primal-only start, and the
// refinement reaches the same optimum on the same meshes. MT-1 from 12 intervals to 2e-5: the
// first pass starts too far (its interpolated point's scaled defect is over
// refinement_duals_max_defect) and is primal only either way; the later two are primal-dual.
TEST(RefinementDuals, PassesStartPrimalDualInFewerIterationsToTheSameOptimum) {
  const ArmProblem p = minTorque(12, 2e-5);
  OptimizeOptions primal_only;
  primal_only.refinement_duals = false;
  const OptimizeReport primal = optimize(p, primal_only);
  const OptimizeReport dual = optimize(p);
  printPasses("MT-1 from 12 intervals to 2e-5, primal-only passes", primal);
  printPasses("MT-1 from 12 intervals to 2e-5, primal-dual passes", dual);
  ASSERT_TRUE(primal.result.success && dual.result.success);
  EXPECT_EQ(dual.refinement_stop, "tolerance met");
  EXPECT_EQ(dual.refinements, primal.refinements);
  EXPECT_EQ(dual.mesh, primal.mesh);
  ASSERT_EQ(dual.history.size(), primal.history.size());  // no pass needed a retry
  for (const SolveRecord& s : primal.history) EXPECT_FALSE(s.duals) << s.phase;
  // The same optimum: both meet Ipopt's tol = 1e-8 on the same NLP.
  EXPECT_NEAR(dual.result.cost, primal.result.cost, 1e-9 * primal.result.cost);
  // The passes that started primal-dual took at most half the iterations of the same passes
  // started primal only.
  int pd = 0, pd_primal = 0, passes = 0;
  for (std::size_t k = 1; k < dual.history.size(); ++k)
    if (dual.history[k].duals) {
      ++passes;
      pd += dual.history[k].iterations;
      pd_primal += primal.history[k].iterations;
    }
  EXPECT_GE(passes, 2);
  EXPECT_LE(2 * pd, pd_primal);
  // The summary says how many passes, why the loop ended and how each pass started.
  const nlohmann::json j = summaryJson(p, dual);
  EXPECT_EQ(j["refinements"], dual.refinements);
  EXPECT_EQ(j["refinement_stop"], "tolerance met");
  EXPECT_TRUE(j["history"].back()["duals"].get<bool>());
  EXPECT_FALSE(j["history"][1]["duals"].get<bool>());
}

}  // namespace
