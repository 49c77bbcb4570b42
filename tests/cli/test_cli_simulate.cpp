// `armopt simulate` end to end: the sample grid, the zero-order hold of --inputs as recorded in the
// u columns, a round trip through the files (the log's accelerations from `armopt dynamics` agree
// with finite differences of its qd), reproducible noise, the tolerance honoured, the summary, and
// every kind of bad input refused with one stderr line and no output file.
#include "cli_helpers.hpp"

#include <cmath>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace ad = armopt::dynamics;

const std::string kX0 = "0.3,-0.5,0.8,0.5,-1,0.5";

class CliSimulate : public CliTest {
 protected:
  // Runs simulate with the default model and the given extra arguments; expects success.
  RunResult simulate(const std::string& extra) const {
    const auto r = run(args({"simulate", "--model", defaultModel(), "--x0", kX0}) + " " + extra);
    expectSuccess(r);
    return r;
  }
};

TEST_F(CliSimulate, SamplesAtEveryPeriodUpToTheDurationInclusive) {
  simulate(args({"--duration", "1", "--rate", "30", "--out", "L.csv"}));
  const armopt::core::Table log = armopt::core::readCsv(path("L.csv"));
  std::vector<std::string> names{"t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "u1", "u2", "u3"};
  EXPECT_EQ(log.names, names);
  ASSERT_EQ(log.rows(), 31);
  for (int k = 0; k < 31; ++k) EXPECT_DOUBLE_EQ(log.column("t")[k], k / 30.0) << k;
  EXPECT_EQ(log.column("t")[30], 1.0);
  // The first sample is the initial state itself; without --inputs the torques are zero.
  const Eigen::VectorXd x0 = armopt::core::parseNumberList(kX0, "x0");
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(log.column(indexed("q", i + 1))[0], x0[i]);
    EXPECT_EQ(log.column(indexed("qd", i + 1))[0], x0[3 + i]);
  }
  EXPECT_TRUE(log.columns("u", 3).isZero(0.0));

  // A duration that is not a whole number of periods ends at the last sample before it.
  simulate(args({"--duration", "0.105", "--rate", "100", "--out", "M.csv"}));
  const armopt::core::Table short_log = armopt::core::readCsv(path("M.csv"));
  ASSERT_EQ(short_log.rows(), 11);
  EXPECT_DOUBLE_EQ(short_log.column("t")[10], 0.1);
}

// u from U.csv (columns by name, in any order, extras ignored) held from each row to the next and
// past the last one; before the first row, the first row's value.
TEST_F(CliSimulate, InputsAreHeldBetweenRowsAndPastTheEnd) {
  writeFile(path("U.csv"),
            "u3,t,note,u1,u2\n"
            "3,0.05,9,1,2\n"
            "0,0.1,9,-1,0.5\n"
            "2,0.25,9,0,0\n");
  simulate(args({"--inputs", "U.csv", "--duration", "0.5", "--rate", "100", "--out", "L.csv"}));
  const armopt::core::Table log = armopt::core::readCsv(path("L.csv"));
  ASSERT_EQ(log.rows(), 51);
  const Eigen::MatrixXd u = log.columns("u", 3);
  for (int k = 0; k < log.rows(); ++k) {
    const double t = log.column("t")[k];
    Eigen::RowVector3d expected;
    if (t < 0.1) expected << 1, 2, 3;
    else if (t < 0.25) expected << -1, 0.5, 0;
    else expected << 0, 0, 2;
    EXPECT_EQ(u.row(k), expected) << "t = " << t;
  }
  // The torque acts on the motion: the same start without inputs goes elsewhere.
  simulate(args({"--duration", "0.5", "--rate", "100", "--out", "Z.csv"}));
  const armopt::core::Table free = armopt::core::readCsv(path("Z.csv"));
  EXPECT_GT((free.columns("q", 3).bottomRows(1) - log.columns("q", 3).bottomRows(1)).norm(), 1e-3);
}

// A round trip through the files: simulate writes a log, dynamics reads it (t and the extra
// columns ignored) and gives qdd, which must match central differences of the logged qd away from
// the input's jumps, and a one-sided difference at a jump (the recorded u is the one in force
// from that sample on).
TEST_F(CliSimulate, DynamicsOfTheLogMatchFiniteDifferencesOfQd) {
  writeFile(path("U.csv"), "t,u1,u2,u3\n0,1.5,-4,0.5\n0.2,-2,6,-1\n0.4,0,0,0\n");
  const double rate = 1000.0, h = 1.0 / rate;
  simulate(args({"--inputs", "U.csv", "--duration", "0.6", "--rate", "1000", "--out", "L.csv"}));
  const auto d = run(args({"dynamics", "--model", defaultModel(), "--states", "L.csv", "--out", "D.csv"}));
  expectSuccess(d);
  const armopt::core::Table log = armopt::core::readCsv(path("L.csv"));
  const armopt::core::Table acc = armopt::core::readCsv(path("D.csv"));
  ASSERT_EQ(log.rows(), 601);
  ASSERT_EQ(acc.rows(), 601);
  const Eigen::MatrixXd qd = log.columns("qd", 3);
  const Eigen::MatrixXd qdd = acc.columns("qdd", 3);
  const double scale = std::max(1.0, qdd.cwiseAbs().maxCoeff());
  double worst = 0.0;
  int compared = 0;
  for (int k = 2; k + 2 < log.rows(); ++k) {
    // The input jumps at t = 0.2 and 0.4 (k = 200, 400): qdd jumps there and the stencil must not
    // straddle a jump.
    if (std::abs(k - 200) <= 1 || std::abs(k - 400) <= 1) continue;
    // Fourth-order central difference: error h^4/30 |qd^(5)|, ~1e-7 of the largest acceleration
    // here (the light third link swings at several Hz; a second-order difference would err by 2e-4).
    const Eigen::RowVectorXd fd = (-qd.row(k + 2) + 8 * qd.row(k + 1) - 8 * qd.row(k - 1) + qd.row(k - 2)) / (12 * h);
    worst = std::max(worst, (fd - qdd.row(k)).cwiseAbs().maxCoeff());
    ++compared;
  }
  EXPECT_EQ(compared, 591);
  EXPECT_LT(worst, 1e-6 * scale) << "largest |qdd| " << scale;
  for (int k : {200, 400}) {
    const Eigen::RowVectorXd right = (qd.row(k + 1) - qd.row(k)) / h;  // O(h) one-sided
    const Eigen::RowVectorXd left = (qd.row(k) - qd.row(k - 1)) / h;
    EXPECT_LT((right - qdd.row(k)).cwiseAbs().maxCoeff(), 0.05 * scale) << "at the jump k = " << k;
    EXPECT_GT((left - qdd.row(k)).cwiseAbs().maxCoeff(), 0.5) << "the jump should be visible at k = " << k;
  }
}

TEST_F(CliSimulate, NoiseIsReproducibleForASeedAndDiffersBetweenSeeds) {
  const std::string common = args({"--duration", "2", "--rate", "100"});
  const std::string noise = args({"--noise-q", "1e-3", "--noise-qd", "1e-2"});
  simulate(common + " " + args({"--out", "clean.csv"}));
  simulate(common + " " + noise + " " + args({"--seed", "7", "--out", "a.csv"}));
  simulate(common + " " + noise + " " + args({"--seed", "7", "--out", "b.csv"}));
  simulate(common + " " + noise + " " + args({"--seed", "8", "--out", "c.csv"}));
  simulate(common + " " + noise + " " + args({"--out", "default.csv"}));
  simulate(common + " " + noise + " " + args({"--seed", "0", "--out", "zero.csv"}));
  EXPECT_EQ(readFile(path("a.csv")), readFile(path("b.csv")));
  EXPECT_NE(readFile(path("a.csv")), readFile(path("c.csv")));
  EXPECT_EQ(readFile(path("default.csv")), readFile(path("zero.csv")));  // seed 0 by default
  EXPECT_NE(readFile(path("default.csv")), readFile(path("a.csv")));

  const armopt::core::Table clean = armopt::core::readCsv(path("clean.csv"));
  for (const char* f : {"a.csv", "c.csv"}) {
    const armopt::core::Table noisy = armopt::core::readCsv(path(f));
    EXPECT_EQ(noisy.column("t"), clean.column("t"));
    EXPECT_EQ(noisy.columns("u", 3), clean.columns("u", 3));  // the recorded u is the true u
    for (const auto& [prefix, sigma] : {std::pair<std::string, double>{"q", 1e-3}, {"qd", 1e-2}}) {
      const Eigen::MatrixXd e = noisy.columns(prefix, 3) - clean.columns(prefix, 3);
      const double N = static_cast<double>(e.size());
      const double mean = e.mean();
      const double sd = std::sqrt((e.array() - mean).square().sum() / (N - 1));
      EXPECT_NEAR(sd, sigma, 0.15 * sigma) << f << " " << prefix;
      EXPECT_LT(std::abs(mean), 5 * sigma / std::sqrt(N)) << f << " " << prefix;
    }
  }
  // Different seeds: independent draws (the differences are essentially uncorrelated).
  const Eigen::MatrixXd ea = armopt::core::readCsv(path("a.csv")).columns("q", 3) - clean.columns("q", 3);
  const Eigen::MatrixXd ec = armopt::core::readCsv(path("c.csv")).columns("q", 3) - clean.columns("q", 3);
  const double corr = (ea.array() * ec.array()).sum() / (ea.norm() * ec.norm());
  EXPECT_LT(std::abs(corr), 0.2);
}

// --rtol is honoured: the error against a much tighter run shrinks with the tolerance, and the
// integrator works harder for it.
TEST_F(CliSimulate, RelativeToleranceIsHonoured) {
  const std::string common = args({"--duration", "1", "--rate", "50", "--json"});
  auto runAt = [&](const std::string& rtol, const std::string& out) {
    const auto r = simulate(common + " " + args({"--rtol", rtol, "--out", out}));
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.at("rtol").get<double>(), std::stod(rtol));
    return j.at("steps").get<long>();
  };
  const long s_ref = runAt("1e-13", "ref.csv");
  const long s4 = runAt("1e-4", "r4.csv");
  const long s7 = runAt("1e-7", "r7.csv");
  const long s10 = runAt("1e-10", "r10.csv");
  const auto defaults = simulate(args({"--duration", "1", "--rate", "50", "--json", "--out", "def.csv"}));
  EXPECT_EQ(nlohmann::json::parse(defaults.out).at("rtol").get<double>(), 1e-10);  // the default
  EXPECT_EQ(readFile(path("def.csv")), readFile(path("r10.csv")));
  EXPECT_LT(s4, s7);
  EXPECT_LT(s7, s10);
  EXPECT_LT(s10, s_ref);

  const armopt::core::Table ref = armopt::core::readCsv(path("ref.csv"));
  auto error = [&](const char* f) {
    const armopt::core::Table t = armopt::core::readCsv(path(f));
    const Eigen::MatrixXd d = t.values.middleCols(1, 6) - ref.values.middleCols(1, 6);
    return d.cwiseAbs().maxCoeff();
  };
  const double e4 = error("r4.csv"), e7 = error("r7.csv"), e10 = error("r10.csv");
  EXPECT_GT(e4, 10 * e7);
  EXPECT_GT(e7, 10 * e10);
  EXPECT_LT(e10, 1e-8);
  EXPECT_GT(e4, 1e-8);
}

TEST_F(CliSimulate, PrintsASummaryOrJson) {
  const auto plain = simulate(args({"--duration", "0.5", "--rate", "20", "--out", "L.csv"}));
  for (const char* s : {"11 samples", "steps", "final state", "q = [", "qd = [", "L.csv"})
    EXPECT_NE(plain.out.find(s), std::string::npos) << "summary lacks '" << s << "':\n" << plain.out;

  const auto json = simulate(args({"--duration", "0.5", "--rate", "20", "--out", "J.csv", "--json"}));
  const auto j = nlohmann::json::parse(json.out);
  const armopt::core::Table log = armopt::core::readCsv(path("J.csv"));
  EXPECT_EQ(j.at("samples").get<int>(), log.rows());
  EXPECT_EQ(j.at("out"), "J.csv");
  EXPECT_GT(j.at("steps").get<long>(), 0);
  EXPECT_EQ(j.at("final_time").get<double>(), 0.5);
  const auto x = j.at("final_state").get<std::vector<double>>();
  ASSERT_EQ(x.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(x[i], log.values(log.rows() - 1, 1 + i)) << i;  // exact: 17 digits
  EXPECT_EQ(readFile(path("J.csv")), readFile(path("L.csv")));
}

// ---- failures ----

class CliSimulateFailure : public CliTest {
 protected:
  // Runs simulate with the default model, x0 and grid unless overridden in `extra`; expects
  // failure naming every one of `parts`, and no L.csv.
  void expectRefused(const std::string& extra, std::initializer_list<std::string> parts,
                     const std::string& x0 = kX0, const std::string& model = "") {
    const auto before = files();
    const auto r = run(args({"simulate", "--model", model.empty() ? defaultModel() : model, "--x0", x0, "--out",
                             "L.csv"}) + " " + extra);
    expectFailure(r, "armopt simulate: ", parts, before);
  }
  void expectInputsRefused(const std::string& csv, std::initializer_list<std::string> parts) {
    writeFile(path("U.csv"), csv);
    expectRefused(args({"--inputs", "U.csv", "--duration", "1", "--rate", "10"}), parts);
  }
  const std::string grid = args({"--duration", "1", "--rate", "10"});
};

TEST_F(CliSimulateFailure, WrongX0Length) {
  expectRefused(grid, {"--x0", "expected 6", "got 5"}, "0,0,0,0,0");
  expectRefused(grid, {"--x0", "expected 6", "got 7"}, "0,0,0,0,0,0,0");
}

TEST_F(CliSimulateFailure, X0NotANumber) {
  expectRefused(grid, {"--x0", "abc"}, "0,abc,0,0,0,0");
  expectRefused(grid, {"--x0", "nan"}, "0,nan,0,0,0,0");
}

TEST_F(CliSimulateFailure, NonPositiveDurationOrRate) {
  expectRefused(args({"--duration", "-1", "--rate", "10"}), {"--duration", "-1"});
  expectRefused(args({"--duration", "0", "--rate", "10"}), {"--duration"});
  expectRefused(args({"--duration", "1", "--rate", "0"}), {"--rate"});
  expectRefused(args({"--duration", "1", "--rate", "-5"}), {"--rate"});
  expectRefused(args({"--duration", "inf", "--rate", "10"}), {"--duration"});
}

TEST_F(CliSimulateFailure, BadNumbersAndOptions) {
  expectRefused(args({"--duration", "1", "--rate", "abc"}), {"--rate", "abc"});
  expectRefused(grid + " " + args({"--rtol", "0"}), {"--rtol"});
  expectRefused(grid + " " + args({"--rtol", "1e-20"}), {"--rtol"});
  expectRefused(grid + " " + args({"--noise-q", "-1"}), {"--noise-q"});
  expectRefused(grid + " " + args({"--noise-qd", "nan"}), {"--noise-qd"});
  expectRefused(grid + " " + args({"--seed", "-3"}), {"--seed"});
  expectRefused(grid + " " + args({"--bogus", "1"}), {"--bogus"});
  expectRefused(args({"--rate", "10"}), {"--duration", "required"});
  const auto before = files();
  expectFailure(run(args({"simulate", "--model", defaultModel(), "--x0", kX0}) + " " + grid), "armopt simulate: ",
                {"--out", "required"}, before);
}

TEST_F(CliSimulateFailure, BadModel) {
  expectRefused(grid, {"missing.json"}, kX0, "missing.json");
  writeFile(path("broken.json"), "{\"name\": \"arm\",, }");
  expectRefused(grid, {"broken.json", "JSON"}, kX0, "broken.json");
  std::string text = readFile(defaultModel());
  text.replace(text.find("\"axis\": [1, 0, 0]"), 17, "\"axis\": [0, 0, 0]");
  writeFile(path("zero_axis.json"), text);
  expectRefused(grid, {"zero_axis.json", "axis", "link 2"}, kX0, "zero_axis.json");
}

TEST_F(CliSimulateFailure, InputsNotIncreasing) {
  expectInputsRefused("t,u1,u2,u3\n0,1,1,1\n0.5,0,0,0\n0.5,1,1,1\n", {"U.csv:4", "'t'", "increase"});
  expectInputsRefused("t,u1,u2,u3\n0,1,1,1\n0.5,0,0,0\n0.25,1,1,1\n", {"U.csv:4", "increase"});
}

TEST_F(CliSimulateFailure, InputsRaggedNonNumberNaN) {
  expectInputsRefused("t,u1,u2,u3\n0,1,1,1\n0.5,0,0\n", {"U.csv:3", "fields"});
  expectInputsRefused("t,u1,u2,u3\n0,1,x,1\n", {"U.csv:2", "u2", "'x'"});
  expectInputsRefused("t,u1,u2,u3\n0,1,1,1\n0.1,1,1,1\nNaN,1,1,1\n", {"U.csv:4", "finite"});
}

TEST_F(CliSimulateFailure, InputsMissingOrExtraColumn) {
  expectInputsRefused("t,u1,u2\n0,1,1\n", {"U.csv", "'u3'"});
  expectInputsRefused("u1,u2,u3\n1,1,1\n", {"U.csv", "'t'"});
  expectInputsRefused("t,u1,u2,u3,u4\n0,1,1,1,1\n", {"U.csv", "u4"});
  expectRefused(args({"--inputs", "absent.csv"}) + " " + grid, {"absent.csv"});
}

TEST_F(CliSimulateFailure, OutputDirectoryMissing) {
  const auto before = files();
  const auto r = run(args({"simulate", "--model", defaultModel(), "--x0", kX0, "--out", "nowhere/L.csv"}) + " " + grid);
  expectFailure(r, "armopt simulate: ", {"--out", "nowhere"}, before);
}

TEST_F(CliSimulate, HelpMentionsEveryOption) {
  const auto r = run(args({"simulate", "--help"}));
  expectSuccess(r);
  for (const char* o : {"--model", "--x0", "--inputs", "--duration", "--rate", "--rtol", "--noise-q", "--noise-qd",
                        "--seed", "--out", "--json"})
    EXPECT_NE(r.out.find(o), std::string::npos) << "armopt simulate --help does not mention " << o << ":\n" << r.out;
}

}  // namespace
