// `armopt optimize` end to end: the trajectory CSV (columns, rows, node markers) and the summary
// JSON (every field of docs/formats.md), --json, the local-error warning, a failed solve (non-zero exit,
// one plain stderr line, files written for inspection) and bad input (one line naming the key, no
// file written).
#include "cli_helpers.hpp"

#include <cmath>
#include <filesystem>
#include <string>

namespace {

using namespace armopt::cli_test;
using json = nlohmann::json;

class CliOptimize : public CliTest {
 protected:
  // MT-1 with the model given by absolute path, so the problem can live in the work directory.
  json minTorque() const {
    json j = json::parse(readFile(sourcePath("examples/problems/min_torque.json")));
    j["model"] = defaultModel();
    return j;
  }
  std::string writeProblem(const json& j, const std::string& name = "p.json") const {
    writeFile(path(name), j.dump(2));
    return name;
  }
};

const std::vector<std::string> kSummaryFields = {"status",     "success",   "cost",
                                                 "duration",   "intervals", "iterations",
                                                 "solve_seconds", "max_defect", "local_error",
                                                 "resimulation_error", "variables", "constraints"};

// MT-1 as shipped (N = 50), with a tolerance its local error meets (3.3e-3, knots and midpoints):
// no refinement, no warning, so stderr stays empty.
TEST_F(CliOptimize, WritesTheTrajectoryAndTheSummary) {
  json j = minTorque();
  j["transcription"]["tolerance"] = 5e-3;
  writeProblem(j);
  const auto r = run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--summary", "s.json"}));
  expectSuccess(r);
  for (const char* part : {"status: Solve_Succeeded", "cost: 150.4282", "iterations: ", "local error: ", "solve time: "})
    EXPECT_NE(r.out.find(part), std::string::npos) << part << " missing in:\n" << r.out;
  // The multipliers beside the trajectory (for a warm start); no temporary file left.
  EXPECT_EQ(files(), (std::set<std::string>{"p.json", "traj.csv", "traj.duals.json", "s.json"}));
  for (const char* part : {"solve time: ", " s (functions ", " s, solver "})
    EXPECT_NE(r.out.find(part), std::string::npos) << part << " missing in:\n" << r.out;

  const armopt::core::Table t = armopt::core::readCsv(path("traj.csv"));
  EXPECT_EQ(t.names, (std::vector<std::string>{"t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "u1", "u2", "u3", "node"}));
  ASSERT_EQ(t.rows(), 101);  // 50 Hermite-Simpson intervals: knots and midpoints
  const Eigen::VectorXd time = t.column("t"), node = t.column("node");
  EXPECT_EQ(time(0), 0.0);
  EXPECT_NEAR(time(100), 2.0, 1e-15);
  for (int k = 0; k < 101; ++k) {
    EXPECT_EQ(node(k), k % 2) << k;
    if (k) {
      EXPECT_GT(time(k), time(k - 1));
    }
  }
  EXPECT_NEAR(t.column("q1")(100), 1.5707963267948966, 1e-12);

  const json s = json::parse(readFile(path("s.json")));
  for (const auto& f : kSummaryFields) EXPECT_TRUE(s.contains(f)) << f;
  EXPECT_EQ(s["status"], "Solve_Succeeded");
  EXPECT_EQ(s["success"], true);
  EXPECT_NEAR(s["cost"].get<double>(), 150.428209757, 1e-6 * 150.43);
  EXPECT_EQ(s["duration"], 2.0);
  EXPECT_EQ(s["intervals"], 50);
  EXPECT_GT(s["iterations"].get<int>(), 0);
  EXPECT_GT(s["solve_seconds"].get<double>(), 0.0);
  EXPECT_LT(s["max_defect"].get<double>(), 1e-6);
  EXPECT_LT(s["local_error"].get<double>(), 5e-3);
  EXPECT_EQ(s["tolerance_met"], true);
  EXPECT_EQ(s["refinements"], 0);
  EXPECT_EQ(s["refinement_stop"], "tolerance met");
  for (const char* f : {"local_error_relative", "max_scaled_defect", "replay_control_overshoot", "acceptable", "iterate",
                        "start_processes"})
    EXPECT_TRUE(s.contains(f)) << f;
  EXPECT_GT(s["max_scaled_defect"].get<double>(), s["max_defect"].get<double>());  // divided by h < 1 s
  EXPECT_EQ(s["iterate"], "solution");
  EXPECT_GT(s["resimulation_error"].get<double>(), 0.0);
  EXPECT_EQ(s["variables"], 101 * 9);
  EXPECT_EQ(s["constraints"], 50 * 2 * 6);
  EXPECT_EQ(s["start"]["index"], 0);
  EXPECT_EQ(s["hessian"], "exact cost and dynamics");
  // Where the time went: callbacks (transcription, dynamics) and Ipopt's own work.
  EXPECT_GT(s["function_seconds"].get<double>(), 0.0);
  EXPECT_GT(s["solver_seconds"].get<double>(), 0.0);
  EXPECT_LE(s["function_seconds"].get<double>() + s["solver_seconds"].get<double>(), s["solve_seconds"].get<double>());
  EXPECT_FALSE(s.contains("warm_start"));  // a linear guess

  const json d = json::parse(readFile(path("traj.duals.json")));
  EXPECT_EQ(d["format"], "armopt duals 1");
  EXPECT_EQ(d["method"], "hermite-simpson");
  EXPECT_EQ(d["intervals"], 50);
  EXPECT_EQ(d["success"], true);
  EXPECT_EQ(d["lambda"].size(), 600u);
  EXPECT_EQ(d["z_lower"].size(), 909u);
}

TEST_F(CliOptimize, NoDualsWritesTheTrajectoryOnly) {
  json j = minTorque();
  j["transcription"]["intervals"] = 10;
  const auto r = run(args({"optimize", "--problem", writeProblem(j), "--out", "traj.csv", "--no-duals"}));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(files(), (std::set<std::string>{"p.json", "traj.csv"}));
}

TEST_F(CliOptimize, JsonPrintsTheSummary) {
  json j = minTorque();
  j["transcription"]["tolerance"] = 5e-3;
  writeProblem(j);
  const auto r = run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--summary", "s.json", "--json"}));
  expectSuccess(r);
  const json out = json::parse(r.out);
  const json file = json::parse(readFile(path("s.json")));
  EXPECT_EQ(out, file);
  for (const auto& f : kSummaryFields) EXPECT_TRUE(out.contains(f)) << f;
}

TEST_F(CliOptimize, TrapezoidalHasKnotsOnlyAndWarnsAboutALargeLocalError) {
  json j = minTorque();
  j["transcription"] = {{"method", "trapezoidal"}, {"intervals", 10}};
  const auto r = run(args({"optimize", "--problem", writeProblem(j), "--out", "traj.csv"}));
  EXPECT_EQ(r.code, 0) << r.err;
  const auto l = lines(r.err);
  ASSERT_EQ(l.size(), 1u) << r.err;
  EXPECT_NE(l[0].find("armopt optimize: warning: local error"), std::string::npos) << r.err;
  EXPECT_NE(l[0].find("default tolerance 0.001"), std::string::npos) << r.err;
  const armopt::core::Table t = armopt::core::readCsv(path("traj.csv"));
  ASSERT_EQ(t.rows(), 11);
  EXPECT_EQ(t.column("node"), Eigen::VectorXd::Zero(11));
}

TEST_F(CliOptimize, StartsAndGuessFromAFile) {
  json j = minTorque();
  j["transcription"]["intervals"] = 20;
  const std::string p = writeProblem(j);
  // (20 intervals: a local-error warning on stderr is expected, the exit code is 0.)
  const auto first = run(args({"optimize", "--problem", p, "--out", "a.csv", "--summary", "a.json", "--starts", "3"}));
  EXPECT_EQ(first.code, 0) << first.err;
  EXPECT_NE(first.out.find("best start: "), std::string::npos) << first.out;
  const json a = json::parse(readFile(path("a.json")));
  EXPECT_EQ(a["starts"], 3);
  EXPECT_EQ(a["history"].size(), 3u);
  // The problem's own initial_guess, a file relative to the problem file.
  j["initial_guess"] = {{"file", "a.csv"}};
  const auto second = run(args({"optimize", "--problem", writeProblem(j, "q.json"), "--out", "b.csv", "--summary", "b.json"}));
  EXPECT_EQ(second.code, 0) << second.err;
  const json b = json::parse(readFile(path("b.json")));
  // a.duals.json beside a.csv: a primal-dual warm start that stays at the optimum.
  EXPECT_EQ(b["warm_start"]["duals"], true) << b["warm_start"];
  EXPECT_NE(second.out.find("warm start: primal-dual"), std::string::npos) << second.out;
  EXPECT_LE(b["iterations"].get<int>(), 5);
  EXPECT_NEAR(b["cost"].get<double>(), a["cost"].get<double>(), 1e-9 * a["cost"].get<double>());
  // --guess does the same from the command line.
  const auto third = run(args({"optimize", "--problem", p, "--out", "c.csv", "--summary", "c.json", "--guess", "a.csv"}));
  EXPECT_EQ(third.code, 0) << third.err;
  const json c = json::parse(readFile(path("c.json")));
  EXPECT_EQ(c["warm_start"]["duals"], true) << c["warm_start"];
  EXPECT_LE(c["iterations"].get<int>(), 5);
  // Without the duals file: primal only, still at the optimum.
  std::filesystem::remove(path("a.duals.json"));
  const auto fourth = run(args({"optimize", "--problem", p, "--out", "d.csv", "--summary", "d.json", "--guess", "a.csv"}));
  EXPECT_EQ(fourth.code, 0) << fourth.err;
  const json d = json::parse(readFile(path("d.json")));
  EXPECT_EQ(d["warm_start"]["duals"], false);
  EXPECT_LE(d["iterations"].get<int>(), 12);
  EXPECT_NEAR(d["cost"].get<double>(), a["cost"].get<double>(), 1e-8 * a["cost"].get<double>());
}

TEST_F(CliOptimize, AFailedSolveSaysSoAndExitsNonZero) {
  json j = minTorque();
  j["transcription"]["intervals"] = 10;
  j["bounds"]["u"] = {{-1, 1}, {-1, 1}, {-1, 1}};  // far too weak to lift the arm
  const auto r = run(args({"optimize", "--problem", writeProblem(j), "--out", "traj.csv", "--summary", "s.json"}));
  EXPECT_NE(r.code, 0);
  const auto l = lines(r.err);
  ASSERT_EQ(l.size(), 1u) << r.err;
  EXPECT_EQ(l[0].rfind("armopt optimize: the solve failed: ", 0), 0u) << r.err;
  EXPECT_NE(l[0].find("for inspection"), std::string::npos) << r.err;
  // Written whole, for inspection, and marked as failed.
  const json s = json::parse(readFile(path("s.json")));
  EXPECT_EQ(s["success"], false);
  EXPECT_NE(s["status"], "Solve_Succeeded");
  EXPECT_EQ(armopt::core::readCsv(path("traj.csv")).rows(), 21);
  EXPECT_NE(r.out.find("(not solved)"), std::string::npos) << r.out;
}

TEST_F(CliOptimize, BadInputIsRefusedWithOneLineAndNoFile) {
  json j = minTorque();
  j["transcription"]["intervals"] = -3;
  writeProblem(j);
  auto before = files();
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--summary", "s.json"})),
                "armopt optimize: ", {"p.json", "transcription.intervals"}, before);

  j = minTorque();
  j["solver"]["linear_solver"] = "ma27";
  writeProblem(j);
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "traj.csv"})), "armopt optimize: ",
                {"solver.linear_solver", "unknown key"}, before);

  expectFailure(run(args({"optimize", "--problem", "missing.json", "--out", "traj.csv"})), "armopt optimize: ",
                {"missing.json"}, before);
  writeProblem(minTorque());  // valid again: the next errors are the options'
  before = files();
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--guess", "nope.csv"})),
                "armopt optimize: ", {"nope.csv"}, before);
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--ipopt", "tol"})),
                "armopt optimize: ", {"--ipopt"}, before);
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "no/such/dir/traj.csv"})), "armopt optimize: ",
                {"no/such/dir"}, before);
  // CLI11's own checks: a required option, a range.
  const auto missing = run(args({"optimize", "--out", "traj.csv"}));
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("--problem"), std::string::npos) << missing.err;
  const auto zero = run(args({"optimize", "--problem", "p.json", "--out", "traj.csv", "--starts", "0"}));
  EXPECT_NE(zero.code, 0);
  EXPECT_EQ(files(), before);
  // An output that is an input, or another output, is refused before anything is written; the
  // paths are compared resolved (./p.json is p.json), not as typed.
  const std::string problem_text = readFile(path("p.json"));
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "./p.json"})), "armopt optimize: ",
                {"--out", "--problem", "overwritten"}, before);
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "t.csv", "--summary", "t.csv"})),
                "armopt optimize: ", {"--summary", "--out", "another output"}, before);
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "t.csv", "--summary", "t.duals.json"})),
                "armopt optimize: ", {"--summary", "duals"}, before);
  EXPECT_EQ(readFile(path("p.json")), problem_text);
  // Ipopt options are typed by Ipopt's registry; an unknown one is named, and NLopt takes none.
  expectFailure(run(args({"optimize", "--problem", "p.json", "--out", "t.csv", "--ipopt", "bogus=1"})),
                "armopt optimize: ", {"bogus"}, before);
  json nl = minTorque();
  nl["solver"] = {{"name", "nlopt"}};
  writeProblem(nl, "nl.json");
  before = files();
  expectFailure(run(args({"optimize", "--problem", "nl.json", "--out", "t.csv", "--ipopt", "mu_init=1"})),
                "armopt optimize: ", {"--ipopt", "nlopt"}, before);
}

TEST_F(CliOptimize, IpoptOptionsWrittenLikeIntegersAreNumbers) {
  json j = minTorque();
  j["transcription"]["intervals"] = 10;
  writeProblem(j);
  const auto r = run(args({"optimize", "--problem", "p.json", "--out", "t.csv", "--ipopt", "max_cpu_time=60",
                           "--ipopt", "mu_init=1"}));
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST_F(CliOptimize, HelpDescribesEveryOption) {
  const auto r = run(args({"optimize", "--help"}));
  EXPECT_EQ(r.code, 0);
  for (const char* opt :
       {"--problem", "--out", "--summary", "--starts", "--guess", "--no-duals", "--ipopt", "--json", "local error"})
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
}

}  // namespace
