// Warm starts of optimize() from a trajectory file: with the multipliers saved beside it
// (traj.duals.json) a warm start from an optimum stays there in a few iterations, at the same
// cost; without them (primal only) it stays there too; multipliers that do not fit (another
// mesh, another solve) are not used and the report says why; a refined solution restarts on
// its own mesh; a malformed duals file is refused naming the key.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"

namespace {

using namespace armopt::arm_optimal_control;
namespace fs = std::filesystem;

std::string problemPath(const std::string& name) {
  return std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/" + name + ".json";
}

void print(const std::string& what, const OptimizeReport& r) {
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
  print("SU-1 cold", cold);
  print("SU-1 primal-dual warm start from its optimum", dual);
  ASSERT_TRUE(dual.result.success);
  EXPECT_TRUE(dual.dual_warm_start) << dual.warm_start_note;
  EXPECT_LE(dual.iterations, 5);
  EXPECT_NEAR(dual.result.cost, cold.result.cost, 1e-9 * cold.result.cost);
  EXPECT_NE(dual.start_description.find("with multipliers"), std::string::npos);

  // Primal only (no duals file): the on-mesh warm settings keep it at the optimum too.
  fs::remove(dualsPathFor(file));
  const OptimizeReport primal = optimize(q);
  print("SU-1 primal warm start from its optimum", primal);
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
  print("MT-1 N=25 from the N=20 files", other);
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
  print("MT-1 refined from 12 intervals to 2e-5", refined);
  print("MT-1 warm start from the refined files", warm);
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
