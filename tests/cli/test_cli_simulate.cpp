// `armopt simulate` end to end: the sample grid, the zero-order hold of --inputs as recorded in the
// u columns, a round trip through the files (the log's accelerations from `armopt dynamics` agree
// with finite differences of its qd), reproducible noise, the tolerance honoured, the summary, and
// every kind of bad input refused with one stderr line and no output file.
#include "cli_helpers.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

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

// ---- issue 10's reproducers, as one table ----
// Each case: the files it needs (written into the work directory first; a name ending in '/' is a
// directory), the arguments, whether it must succeed or be refused, the words of the one stderr
// line, and a time limit. For every case the inputs are unchanged afterwards; a refusal writes
// nothing and exits non-zero without a signal in under a second.

namespace {

using nlohmann::json;

struct Reproducer {
  std::string name;
  std::vector<std::pair<std::string, std::string>> files;
  std::vector<std::string> arguments;
  bool refused = true;
  std::vector<std::string> words;  // in the stderr line of a refusal
  double max_seconds = 1.0;        // refusals; a run that must succeed gets more
};

json exampleModel() { return json::parse(readFile(defaultModel())); }

// arm3.json with the value at `pointer` ("/gravity", "/links/1/size/0") replaced.
std::string modelWith(const std::string& pointer, double value) {
  json j = exampleModel();
  j[json::json_pointer(pointer)] = value;
  return j.dump();
}

// MT-1 (examples/problems/min_torque.json) with its model by absolute path and `edit` applied.
template <class Edit>
std::string mt1With(Edit edit) {
  json j = json::parse(readFile(sourcePath("examples/problems/min_torque.json")));
  j["model"] = defaultModel();
  edit(j);
  return j.dump();
}

const char* kStates = "q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n0.1,0.2,0.3,0,0,0,0,0,0\n0,-1,0.5,1,0,0,1,2,3\n";

std::string justAbove(double v) { return json(std::nextafter(v, INFINITY)).dump(); }

// 0.2 s of simulation at 10 Hz from `x0`, into L.csv.
std::vector<std::string> sim(const std::string& model, const std::string& x0, std::vector<std::string> extra = {}) {
  std::vector<std::string> a{"simulate", "--model", model, "--x0", x0, "--duration", "0.2", "--rate", "10",
                             "--out", "L.csv"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

const std::string rest = "0,0.5,0.5,0,0,0";

// Model magnitudes (docs/formats.md, Limits), initial states and noise levels.
void addMagnitudeRows(std::vector<Reproducer>& t) {
  auto model = [&](const std::string& name, const std::string& pointer, double value, bool refused,
                   std::vector<std::string> words) {
    t.push_back({name, {{"M.json", modelWith(pointer, value)}}, sim("M.json", rest), refused, std::move(words), 1.0});
    if (!refused) t.back().max_seconds = 30.0;
  };
  // Model magnitudes (docs/formats.md, Limits): the hangs of the issue, then each limit's boundary.
  model("gravity 1e30", "/gravity", 1e30, true, {"M.json: gravity", "1000.0 m/s^2", "1e+30"});
  model("gravity 2^64", "/gravity", 18446744073709551616.0, true, {"M.json: gravity", "1000.0", "1.8446744073709552e+19"});
  model("friction 1e7", "/friction", 1e7, true, {"M.json: friction", "10000.0 N m s/rad", "10000000.0"});
  model("gravity -1e3 accepted", "/gravity", -1e3, false, {});
  model("gravity just above 1e3", "/gravity", std::nextafter(1e3, INFINITY), true, {"gravity", justAbove(1e3)});
  model("friction 1e4 accepted", "/friction", 1e4, false, {});
  model("friction just above 1e4", "/friction", std::nextafter(1e4, INFINITY), true, {"friction", justAbove(1e4)});
  model("density 1e5 accepted", "/links/1/density", 1e5, false, {});
  model("density just above 1e5", "/links/1/density", std::nextafter(1e5, INFINITY), true,
        {"links[1].density (link 2)", "100000.0 kg/m^3"});
  model("size 100 m accepted", "/links/2/size/1", 100.0, false, {});
  model("size just above 100 m", "/links/2/size/1", std::nextafter(100.0, INFINITY), true,
        {"links[2].size[1] (link 3)", "100.0 m"});
  model("a -100 m accepted", "/links/1/a/0", -100.0, false, {});
  model("a just below -100 m", "/links/1/a/0", std::nextafter(-100.0, -INFINITY), true, {"links[1].a[0]", "100.0 m"});

  // Initial states and noise levels.
  const std::string m = defaultModel();
  t.push_back({"x0 1e308", {}, sim(m, "1e308,0,0,0,0,0"), true, {"--x0", "q1 = 1e+308", "1e4 rad"}});
  t.push_back({"x0 q 1e4 accepted", {}, sim(m, "10000,0.5,0.5,0,0,0"), false, {}, 30.0});
  t.push_back({"x0 q just above 1e4", {}, sim(m, "10000.000000000002,0,0,0,0,0"), true, {"--x0", "q1", "1e4 rad"}});
  t.push_back({"x0 qd 1e3 accepted", {}, sim(m, "0,0.5,0.5,1000,0,0"), false, {}, 30.0});
  t.push_back({"x0 qd just above 1e3", {}, sim(m, "0,0,0,0,-1000.0000000000001,0"), true, {"--x0", "qd2", "1e3 rad/s"}});
  t.push_back({"noise-q 1e308", {}, sim(m, rest, {"--noise-q", "1e308"}), true, {"--noise-q", "10 rad", "1e+308"}});
  t.push_back({"noise-q 10 accepted", {}, sim(m, rest, {"--noise-q", "10"}), false, {}, 30.0});
  t.push_back({"noise-q just above 10", {}, sim(m, rest, {"--noise-q", "10.000000000000002"}), true, {"--noise-q", "10 rad"}});
  t.push_back({"noise-qd 1e3 accepted", {}, sim(m, rest, {"--noise-qd", "1000"}), false, {}, 30.0});
  t.push_back({"noise-qd just above 1e3", {}, sim(m, rest, {"--noise-qd", "1000.0000000000001"}), true,
               {"--noise-qd", "1000 rad/s"}});

}

// Problem files: intervals, the NLopt SLSQP cap, states.
void addProblemRows(std::vector<Reproducer>& t) {
  const std::vector<std::string> opt{"optimize", "--problem", "P.json", "--out", "T.csv"};
  t.push_back({"intervals 100000", {{"P.json", mt1With([](json& j) { j["transcription"]["intervals"] = 100000; })}},
               opt, true, {"P.json: transcription.intervals", "1 to 4000", "100000"}});
  t.push_back({"intervals 4001", {{"P.json", mt1With([](json& j) { j["transcription"]["intervals"] = 4001; })}},
               opt, true, {"transcription.intervals", "4000"}});
  t.push_back({"MT-1 with nlopt", {{"P.json", mt1With([](json& j) { j["solver"] = {{"name", "nlopt"}}; })}}, opt,
               true, {"P.json: solver", "LD_SLSQP", "897 free variables", "400"}});
  t.push_back({"initial_state 1e308", {{"P.json", mt1With([](json& j) { j["initial_state"][0] = 1e308; })}}, opt,
               true, {"P.json: initial_state", "q1 = 1e+308"}});
  t.push_back({"final_state qd beyond 1e3", {{"P.json", mt1With([](json& j) { j["final_state"][4] = -2e3; })}}, opt,
               true, {"P.json: final_state", "qd2 = -2000.0"}});
}

// The issue's other reproducers, already fixed: they must stay fixed.
void addFixedRows(std::vector<Reproducer>& t) {
  const std::string m = defaultModel();
  std::string huge_times = "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n";
  for (int k = 0; k < 6; ++k) huge_times += json(k * 1e300).dump() + ",0,0,0,0,0,0,0,0,0\n";
  t.push_back({"identify, times 0, 1e300, 2e300 ...", {{"L.csv", huge_times}},
               {"identify", "--model", m, "--log", "L.csv", "--out", "F.json"}, true,
               {"L.csv:7", "spans", "1e5 s"}});
  std::string huge_steps = "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n";
  for (int k = 0; k < 6; ++k) huge_steps += json(k * 1e10).dump() + ",0,0,0,0,0,0,0,0,0\n";
  t.push_back({"identify, steps of 1e10 s", {{"L.csv", huge_steps}},
               {"identify", "--model", m, "--log", "L.csv", "--out", "F.json"}, true, {"L.csv:7", "1e5 s"}});
  t.push_back({"simulate --out = --model", {{"M.json", exampleModel().dump()}}, [&] {
                 auto a = sim("M.json", rest);
                 a.back() = "./M.json";  // the same file by another name
                 return a;
               }(), true, {"--out", "--model", "overwritten"}});
  t.push_back({"dynamics --out = --states", {{"S.csv", kStates}},
               {"dynamics", "--model", m, "--states", "S.csv", "--out", "S.csv"}, true, {"--out S.csv", "--states"}});
  t.push_back({"identify --out = --log", {{"S.csv", kStates}},
               {"identify", "--model", m, "--log", "S.csv", "--out", "S.csv"}, true, {"--out S.csv", "--log"}});
  t.push_back({"optimize --out = --problem", {{"P.json", mt1With([](json&) {})}},
               {"optimize", "--problem", "P.json", "--out", "P.json"}, true, {"--out", "--problem"}});
  t.push_back({"optimize --summary = --out", {{"P.json", mt1With([](json&) {})}},
               {"optimize", "--problem", "P.json", "--out", "T.csv", "--summary", "T.csv"}, true, {"--summary", "--out"}});
  t.push_back({"a UTF-8 BOM is read", {{"S.csv", std::string("\xEF\xBB\xBF") + kStates}},
               {"dynamics", "--model", m, "--states", "S.csv", "--out", "D.csv"}, false, {}, 30.0});
  std::string cr_only = kStates;
  std::replace(cr_only.begin(), cr_only.end(), '\n', '\r');
  t.push_back({"CR-only line endings are read", {{"S.csv", cr_only}},
               {"dynamics", "--model", m, "--states", "S.csv", "--out", "D.csv"}, false, {}, 30.0});
  t.push_back({"a NUL byte", {{"S.csv", std::string("q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n0,0\0", 34) + "0,0,0,0,0,0,0\n"}},
               {"dynamics", "--model", m, "--states", "S.csv", "--out", "D.csv"}, true, {"S.csv:2", "NUL"}});
  t.push_back({"a directory as the model", {{"dir/", ""}}, sim("dir", rest), true, {"dir", "is a directory"}});
  t.push_back({"a 2-million-digit cell", {{"S.csv", "q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n" + std::string(2'000'000, '1') +
                                                       ",0,0,0,0,0,0,0,0\n"}},
               {"dynamics", "--model", m, "--states", "S.csv", "--out", "D.csv"}, true,
               {"S.csv:2", "q1", "2000000 characters"}});
  std::string duplicate = readFile(m);
  duplicate.replace(duplicate.find("\"density\": 2700.0"), 17, "\"density\": -5, \"density\": 2700.0");
  t.push_back({"a duplicate key", {{"M.json", duplicate}}, sim("M.json", rest), true,
               {"M.json: links[0].density (link 1)", "duplicate key"}});

}

// The rest of the issue's list, re-walked against HEAD.
void addRewalkedRows(std::vector<Reproducer>& t) {
  const std::string m = defaultModel();
  auto model = [&](const std::string& name, const std::string& pointer, double value, std::vector<std::string> words) {
    t.push_back({name, {{"M.json", modelWith(pointer, value)}}, sim("M.json", rest), true, std::move(words), 1.0});
  };
  const std::vector<std::string> dyn{"dynamics", "--model", "M.json", "--states", "S.csv", "--out", "D.csv"};
  t.push_back({"dynamics on a model with gravity 1e30", {{"M.json", modelWith("/gravity", 1e30)}, {"S.csv", kStates}},
               dyn, true, {"M.json: gravity", "1000.0 m/s^2", "1e+30"}});
  t.push_back({"dynamics on a model with friction 1e7", {{"M.json", modelWith("/friction", 1e7)}, {"S.csv", kStates}},
               dyn, true, {"M.json: friction", "10000.0 N m s/rad"}});
  model("gravity 1e10 (15 s for 0.5 s of motion)", "/gravity", 1e10, {"M.json: gravity", "1000.0 m/s^2"});
  json no_gravity = exampleModel(), no_friction = exampleModel();
  no_gravity.erase("gravity");
  no_friction.erase("friction");
  t.push_back({"a model without gravity", {{"M.json", no_gravity.dump()}}, sim("M.json", rest), true,
               {"M.json: gravity: missing"}});
  t.push_back({"a model without friction", {{"M.json", no_friction.dump()}, {"S.csv", kStates}}, dyn, true,
               {"M.json: friction: missing"}});
  json big_axis = exampleModel();
  big_axis["links"][1]["axis"] = {1e200, 0, 0};
  t.push_back({"axis [1e200,0,0] is normalized", {{"M.json", big_axis.dump()}}, sim("M.json", rest), false, {}, 30.0});
  // Stiff models within the limits (dynamics/simulate.hpp, max_steps): one that cannot finish
  // stops as soon as its pace says so, one that can (~1.7e5 steps) still simulates.
  json milligram = exampleModel(), light = exampleModel();
  milligram["friction"] = 1e4;
  milligram["links"][2]["size"] = {0.01, 0.01, 0.01};
  milligram["links"][2]["density"] = 1.0;
  milligram["links"][2]["b"] = {0.0, 0.005, 0.0};
  light["friction"] = 1e3;
  light["links"][2]["size"] = {0.02, 0.1, 0.02};
  light["links"][2]["b"] = {0.0, 0.05, 0.0};
  t.push_back({"a 1 mg link under friction 1e4 (cannot finish)", {{"M.json", milligram.dump()}}, sim("M.json", rest),
               true, {"step size has collapsed", "max_steps = 2000000", "too stiff"}});
  t.push_back({"a light link under friction 1e3 (stiff, finishes)", {{"M.json", light.dump()}}, sim("M.json", rest),
               false, {}, 30.0});
  const std::string header = "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n";
  t.push_back({"plot, a time step of 1e300 s", {{"T.csv", header + "0,0,0,0,0,0,0,0,0,0\n1e300,0,0,0,0,0,0,0,0,0\n"}},
               {"plot", "--traj", "T.csv", "--out", "pics"}, true, {"T.csv", "1e+300 s", "at most 1e+05 s"}});
  t.push_back({"plot at t = 1e9 s",
               {{"T.csv", header + "1e9,0,0.5,0,0,0,0,0,0,0\n1000000000.05,0.1,0.5,0,2,0,0,1,0,0\n"
                                   "1000000000.1,0.2,0.5,0,2,0,0,1,0,0\n"}},
               {"plot", "--traj", "T.csv", "--out", "pics"}, false, {}, 30.0});
  const std::string mt1 = mt1With([](json&) {});
  const std::string guess = header + "0,0,0,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0,0,0\n";
  t.push_back({"optimize --out = --guess", {{"P.json", mt1}, {"G.csv", guess}},
               {"optimize", "--problem", "P.json", "--out", "G.csv", "--guess", "G.csv"}, true, {"--out G.csv", "--guess"}});
  t.push_back({"optimize --out = the problem's initial_guess",
               {{"P.json", mt1With([](json& j) { j["initial_guess"] = {{"file", "G.csv"}}; })}, {"G.csv", guess}},
               {"optimize", "--problem", "P.json", "--out", "./G.csv"}, true, {"--out", "initial_guess"}});
  t.push_back({"optimize --out = the problem's model",
               {{"P.json", mt1With([](json& j) { j["model"] = "M.json"; })}, {"M.json", exampleModel().dump()}},
               {"optimize", "--problem", "P.json", "--out", "M.json"}, true, {"--out M.json", "the problem's model"}});
  t.push_back({"optimize --summary = --out's duals", {{"P.json", mt1}},
               {"optimize", "--problem", "P.json", "--out", "T.csv", "--summary", "T.duals.json"}, true,
               {"--summary", "duals"}});
  t.push_back({"--ipopt bogus=1", {{"P.json", mt1}},
               {"optimize", "--problem", "P.json", "--out", "T.csv", "--ipopt", "bogus=1"}, true,
               {"Ipopt option bogus", "no such option"}});
  // Accepted by name and type, refused by Ipopt once the solve starts: Ipopt's own words, nothing
  // written (no "last iterate", no summary).
  t.push_back({"an Ipopt option refused at the start", {{"P.json", mt1}},
               {"optimize", "--problem", "P.json", "--out", "T.csv", "--summary", "S.json", "--ipopt",
                "linear_solver=ma57"},
               true, {"Ipopt refused an option", "MA57 not available", "nothing written"}});  // Debian builds no HSL
}

// The time limits are the issue's, for the release build. Under the sanitizers (preset asan sets
// ARMOPT_TEST_TIME_SCALE) the same work runs several times slower, and what that run checks is
// memory and undefined behaviour, not the budget.
double reproducerTimeScale() {
  const char* v = std::getenv("ARMOPT_TEST_TIME_SCALE");
  const double scale = v ? std::atof(v) : 1.0;
  return scale >= 1.0 ? scale : 1.0;
}

std::vector<Reproducer> reproducers() {
  std::vector<Reproducer> t;
  addMagnitudeRows(t);
  addProblemRows(t);
  addFixedRows(t);
  addRewalkedRows(t);
  return t;
}

class CliReproducers : public CliTest {
 protected:
  std::map<std::string, std::string> contents() const {
    std::map<std::string, std::string> c;
    for (const auto& e : fs::directory_iterator(work()))
      c[e.path().filename().string()] = e.is_directory() ? "(directory)" : readFile(e.path());
    return c;
  }
};

TEST_F(CliReproducers, EveryCaseOfIssue10) {
  for (const Reproducer& c : reproducers()) {
    SCOPED_TRACE(c.name);
    std::vector<fs::path> old;  // the previous case's files (collected first: no removal while iterating)
    for (const auto& entry : fs::directory_iterator(work())) old.push_back(entry.path());
    for (const auto& p : old) fs::remove_all(p);
    for (const auto& [name, text] : c.files) {
      if (name.back() == '/') fs::create_directory(path(name));
      else writeFile(path(name), text);
    }
    const auto before = contents();
    std::string command;
    for (const auto& a : c.arguments) command += (command.empty() ? "" : " ") + shellQuote(a);
    const auto start = std::chrono::steady_clock::now();
    const RunResult r = run(command);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("  %-40s exit %3d  %.3f s\n", c.name.c_str(), r.code, seconds);
    EXPECT_LT(seconds, c.max_seconds * reproducerTimeScale()) << r.command;
    EXPECT_LT(r.code, 128) << "killed by a signal: " << r.command;
    if (!c.refused) {
      expectSuccess(r);
      const auto after = contents();
      for (const auto& [name, text] : before) EXPECT_EQ(after.at(name), text) << name << " changed";
      EXPECT_EQ(after.size(), before.size() + 1) << "one output expected";
      continue;
    }
    EXPECT_NE(r.code, 0) << r.command;
    EXPECT_EQ(lines(r.err).size(), 1u) << r.command << "\nstderr: " << r.err.substr(0, 500);
    EXPECT_LT(r.err.size(), 400u) << "a message, not an echo of the input";
    for (const auto& w : c.words) EXPECT_NE(r.err.find(w), std::string::npos) << "missing '" << w << "' in: " << r.err;
    EXPECT_EQ(contents(), before) << r.command << ": a file was written or an input changed";
  }
}

}  // namespace
