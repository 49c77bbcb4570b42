// `armopt dynamics` end to end: the reference tables (the worked values in tests/data), columns found by
// name, stdout vs --out, a model of the test's own with a closed-form answer, and every kind of bad
// input refused with one stderr line and no output file. Also `armopt --help`.
#include "cli_helpers.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace ad = armopt::dynamics;

class CliDynamics : public CliTest {};

// Every column of `expected`, found by name in `actual`, to tol * max(1, |expected|).
void expectTablesNear(const armopt::core::Table& actual, const armopt::core::Table& expected, double tol) {
  ASSERT_EQ(actual.names, expected.names);
  ASSERT_EQ(actual.rows(), expected.rows());
  for (const auto& name : expected.names)
    expectNear(actual.column(name), expected.column(name), tol, name);
}

std::string referenceStates() { return sourcePath("tests/data/states.csv"); }

TEST_F(CliDynamics, ReproducesTheReferenceArm) {
  const auto r = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates()}));
  expectSuccess(r);
  const armopt::core::Table expected = armopt::core::readCsv(sourcePath("tests/data/expected_arm3.csv"));
  expectTablesNear(parseTable(r.out), expected, 1e-12);
}

TEST_F(CliDynamics, ReproducesTheReferenceArmWithPins) {
  const auto r = run(args({"dynamics", "--model", sourcePath("tests/data/arm3_pins.json"), "--states", referenceStates()}));
  expectSuccess(r);
  const armopt::core::Table expected = armopt::core::readCsv(sourcePath("tests/data/expected_arm3_pins.csv"));
  expectTablesNear(parseTable(r.out), expected, 1e-12);
}

TEST_F(CliDynamics, OutputColumnsAreInTheDocumentedOrder) {
  const auto r = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates()}));
  expectSuccess(r);
  const armopt::core::Table t = parseTable(r.out);
  // docs/formats.md: qdd1..qddn, then fi_x, fi_y, fi_z, ri_1, ri_2 for i = 1..n.
  std::vector<std::string> expected{"qdd1", "qdd2", "qdd3"};
  for (int i = 1; i <= 3; ++i) {
    const std::string k = std::to_string(i);
    for (const char* s : {"f_x", "f_y", "f_z", "r_1", "r_2"}) {
      std::string name(s);
      name.insert(1, k);  // "f_x" -> "f1_x"
      expected.push_back(name);
    }
  }
  EXPECT_EQ(t.names, expected);
  EXPECT_EQ(t.rows(), armopt::core::readCsv(referenceStates()).rows());
}

// Columns are found by name, in any order; unknown columns (and t) are ignored: a shuffled copy
// of states.csv with an extra column gives byte for byte the same output.
TEST_F(CliDynamics, FindsColumnsByNameInAnyOrder) {
  const armopt::core::Table states = armopt::core::readCsv(referenceStates());
  const std::vector<std::string> order{"u2", "note", "qd3", "q1", "t", "u3", "qd1", "q3", "u1", "qd2", "q2"};
  std::string csv;
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k) csv += ',';
    csv += order[k];
  }
  csv += "\n";
  for (int r = 0; r < states.rows(); ++r) {
    for (std::size_t k = 0; k < order.size(); ++k) {
      double v = 0.0;
      if (order[k] == "note") v = 1e300 * (r % 2 ? -1 : 1);
      else if (order[k] == "t") v = 0.1 * r;
      else v = states.values(r, states.index(order[k]));
      if (k) csv += ',';
      csv += armopt::core::formatNumber(v);
    }
    csv += "\n";
  }
  writeFile(path("shuffled.csv"), csv);

  const auto plain = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates()}));
  const auto shuffled = run(args({"dynamics", "--model", defaultModel(), "--states", "shuffled.csv"}));
  expectSuccess(plain);
  expectSuccess(shuffled);
  EXPECT_EQ(shuffled.out, plain.out);
  expectTablesNear(parseTable(shuffled.out), armopt::core::readCsv(sourcePath("tests/data/expected_arm3.csv")), 1e-12);
}

TEST_F(CliDynamics, StdoutAndOutFileAreIdentical) {
  const auto to_stdout = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates()}));
  const auto to_file = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates(), "--out", "O.csv"}));
  expectSuccess(to_stdout);
  expectSuccess(to_file);
  EXPECT_EQ(to_file.out, "");
  EXPECT_EQ(readFile(path("O.csv")), to_stdout.out);
  EXPECT_EQ(files(), (std::set<std::string>{"O.csv"}));  // no temporary file left beside it

  // --json with --out: a summary naming the file; without --out: the table itself.
  const auto json_file =
      run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates(), "--out", "P.csv", "--json"}));
  expectSuccess(json_file);
  const auto j = nlohmann::json::parse(json_file.out);
  EXPECT_EQ(j.at("out"), "P.csv");
  EXPECT_EQ(j.at("rows"), 5);
  EXPECT_EQ(readFile(path("P.csv")), to_stdout.out);

  const auto json_out = run(args({"dynamics", "--model", defaultModel(), "--states", referenceStates(), "--json"}));
  expectSuccess(json_out);
  const auto k = nlohmann::json::parse(json_out.out);
  const armopt::core::Table table = parseTable(to_stdout.out);
  EXPECT_EQ(k.at("columns").get<std::vector<std::string>>(), table.names);
  EXPECT_EQ(jsonMatrix(k.at("values")), table.values);  // 17 digits both ways: exact
}

// A model of the test's own with a closed-form answer: one rod swinging about x through the
// origin, CoM at distance l along y. qdd = (u - k qd - m g l cos q) / (J_xx + m l^2); the joint
// force is f = m a_CoM + m g z0; the constraint torque about a pin at the joint is zero (x is a
// principal axis about the joint). Moving the pin along the axis by s changes only r:
// r = (s f_z, -s f_y) (what no table of the default arm can say about another model).
TEST_F(CliDynamics, PendulumOfItsOwnMatchesTheClosedForm) {
  const double rho = 1000.0, dx = 0.04, L = 0.6, dz = 0.05, k = 0.3, g = 9.81, s = 0.25;
  const double l = L / 2, m = rho * dx * L * dz, Jxx = m / 12 * (L * L + dz * dz);
  auto model = [&](bool pin) {
    std::string j = R"({"name": "pendulum", "gravity": 9.81, "friction": 0.3, "links": [{"density": 1000.0,
      "size": [0.04, 0.6, 0.05], "axis": [1, 0, 0], "a": [0, 0, 0], "b": [0, 0.3, 0])";
    if (pin) j += R"(, "pin": [0.25, 0, 0])";
    return j + "}]}";
  };
  writeFile(path("pendulum.json"), model(false));
  writeFile(path("pendulum_pin.json"), model(true));
  const std::vector<std::array<double, 3>> states{{0.0, 0.0, 0.0}, {-std::numbers::pi / 2, 0.0, 0.0},
                                                  {0.7, -2.0, 1.5}, {2.5, 3.0, -0.4}};
  std::string csv = "u1,q1,qd1\n";
  for (const auto& x : states) csv += armopt::core::formatNumber(x[2]) + "," + armopt::core::formatNumber(x[0]) + "," + armopt::core::formatNumber(x[1]) + "\n";
  writeFile(path("states.csv"), csv);

  const auto at_joint = run(args({"dynamics", "--model", "pendulum.json", "--states", "states.csv"}));
  const auto at_pin = run(args({"dynamics", "--model", "pendulum_pin.json", "--states", "states.csv"}));
  expectSuccess(at_joint);
  expectSuccess(at_pin);
  const armopt::core::Table a = parseTable(at_joint.out), b = parseTable(at_pin.out);
  ASSERT_EQ(a.names, (std::vector<std::string>{"qdd1", "f1_x", "f1_y", "f1_z", "r1_1", "r1_2"}));
  for (std::size_t r = 0; r < states.size(); ++r) {
    const double q = states[r][0], qd = states[r][1], u = states[r][2];
    const double qdd = (u - k * qd - m * g * l * std::cos(q)) / (Jxx + m * l * l);
    const double fy = m * (-l * std::sin(q) * qdd - l * std::cos(q) * qd * qd);
    const double fz = m * (l * std::cos(q) * qdd - l * std::sin(q) * qd * qd) + m * g;
    const double tol = 1e-12;
    EXPECT_NEAR(a.column("qdd1")[r], qdd, tol * std::max(1.0, std::abs(qdd))) << "row " << r;
    EXPECT_NEAR(a.column("f1_x")[r], 0.0, tol) << "row " << r;
    EXPECT_NEAR(a.column("f1_y")[r], fy, tol * std::max(1.0, std::abs(fy))) << "row " << r;
    EXPECT_NEAR(a.column("f1_z")[r], fz, tol * std::max(1.0, std::abs(fz))) << "row " << r;
    EXPECT_NEAR(a.column("r1_1")[r], 0.0, tol) << "row " << r;
    EXPECT_NEAR(a.column("r1_2")[r], 0.0, tol) << "row " << r;
    // The pin moves the reported torque, not the motion or the force.
    for (const char* c : {"qdd1", "f1_x", "f1_y", "f1_z"})
      EXPECT_NEAR(b.column(c)[r], a.column(c)[r], tol * std::max(1.0, std::abs(a.column(c)[r]))) << c << " row " << r;
    EXPECT_NEAR(b.column("r1_1")[r], s * fz, tol * std::max(1.0, std::abs(s * fz))) << "row " << r;
    EXPECT_NEAR(b.column("r1_2")[r], -s * fy, tol * std::max(1.0, std::abs(s * fy))) << "row " << r;
  }
}

// ---- failures: one line on stderr naming what is wrong, non-zero exit, no output file ----

class CliDynamicsFailure : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    writeFile(path("states.csv"), readFile(referenceStates()));
  }
  // Runs dynamics on `states` (a file in the work directory) with --out, expecting failure.
  void expectRefused(const std::string& model, const std::string& states, std::initializer_list<std::string> parts) {
    const auto before = files();
    const auto r = run(args({"dynamics", "--model", model, "--states", states, "--out", "O.csv"}));
    expectFailure(r, "armopt dynamics: ", parts, before);
  }
  void expectStatesRefused(const std::string& csv, std::initializer_list<std::string> parts) {
    writeFile(path("bad.csv"), csv);
    expectRefused(defaultModel(), "bad.csv", parts);
  }
};

const char* kHeader = "q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n";

TEST_F(CliDynamicsFailure, MissingModelFile) { expectRefused("nope.json", "states.csv", {"nope.json"}); }

TEST_F(CliDynamicsFailure, MalformedModelJson) {
  writeFile(path("broken.json"), R"({"name": "arm", "links": [ {"density": 2700.0, )");
  expectRefused("broken.json", "states.csv", {"broken.json", "JSON"});
}

TEST_F(CliDynamicsFailure, ModelWithUnknownKey) {
  std::string text = readFile(defaultModel());
  text.replace(text.find("\"density\""), 9, "\"densty\"");
  writeFile(path("typo.json"), text);
  expectRefused("typo.json", "states.csv", {"typo.json", "densty", "link 1"});
}

TEST_F(CliDynamicsFailure, ModelWithBadValue) {
  std::string text = readFile(defaultModel());
  text.replace(text.find("2700.0"), 6, "-2700.0");
  writeFile(path("negative.json"), text);
  expectRefused("negative.json", "states.csv", {"negative.json", "density"});
}

TEST_F(CliDynamicsFailure, RaggedCsv) {
  expectStatesRefused(std::string(kHeader) + "0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0\n", {"bad.csv:3", "8 fields"});
}

TEST_F(CliDynamicsFailure, NonNumber) {
  expectStatesRefused(std::string(kHeader) + "0,0,0,0,zero,0,0,0,0\n", {"bad.csv:2", "qd2", "zero"});
}

TEST_F(CliDynamicsFailure, NaNAndInf) {
  expectStatesRefused(std::string(kHeader) + "0,0,0,0,0,0,0,0,0\n0,0,nan,0,0,0,0,0,0\n", {"bad.csv:3", "q3", "finite"});
  expectStatesRefused(std::string(kHeader) + "0,0,0,0,0,0,0,0,inf\n", {"bad.csv:2", "u3", "finite"});
}

TEST_F(CliDynamicsFailure, MissingColumn) {
  expectStatesRefused("q1,q2,q3,qd1,qd2,qd3,u1,u2\n0,0,0,0,0,0,0,0\n", {"bad.csv", "'u3'"});
}

TEST_F(CliDynamicsFailure, TableForAnotherArm) {
  expectStatesRefused("q1,q2,q3,q4,qd1,qd2,qd3,u1,u2,u3\n0,0,0,0,0,0,0,0,0,0\n", {"bad.csv", "q4", "3 joints"});
}

TEST_F(CliDynamicsFailure, NoRows) { expectStatesRefused(kHeader, {"bad.csv", "no data rows"}); }

TEST_F(CliDynamicsFailure, MissingStatesFile) { expectRefused(defaultModel(), "absent.csv", {"absent.csv"}); }

TEST_F(CliDynamicsFailure, OutputDirectoryMissing) {
  const auto before = files();
  const auto r = run(args({"dynamics", "--model", defaultModel(), "--states", "states.csv", "--out", "no/such/O.csv"}));
  expectFailure(r, "armopt dynamics: ", {"--out", "no/such/O.csv", "does not exist"}, before);
}

TEST_F(CliDynamicsFailure, AnExistingOutputIsLeftAloneOnFailure) {
  writeFile(path("O.csv"), "old\n");
  writeFile(path("bad.csv"), std::string(kHeader) + "0,0,0,0,0,0,0,0\n");
  const auto before = files();
  const auto r = run(args({"dynamics", "--model", defaultModel(), "--states", "bad.csv", "--out", "O.csv"}));
  expectFailure(r, "armopt dynamics: ", {"bad.csv:2"}, before);
  EXPECT_EQ(readFile(path("O.csv")), "old\n");
}

TEST_F(CliDynamicsFailure, CommandLineErrors) {
  const auto before = files();
  expectFailure(run(args({"dynamics", "--states", "states.csv"})), "armopt dynamics: ", {"--model", "required"}, before);
  expectFailure(run(args({"dynamics", "--model", defaultModel()})), "armopt dynamics: ", {"--states", "required"}, before);
  expectFailure(run(args({"dynamics", "--model", defaultModel(), "--states", "states.csv", "--bogus"})),
                "armopt dynamics: ", {"--bogus"}, before);
  expectFailure(run(args({"dynamics", "--model"})), "armopt dynamics: ", {"--model"}, before);
  expectFailure(run(args({"no-such-command"})), "armopt: ", {"no-such-command"}, before);
  expectFailure(run(""), "armopt: ", {"subcommand"}, before);
}

// ---- help ----

TEST_F(CliDynamics, TopLevelHelpListsTheCommands) {
  for (const std::string flag : {"--help", "-h"}) {
    const auto r = run(args({flag}));
    expectSuccess(r);
    for (const char* c : {"dynamics", "simulate", "linearize", "--version"})
      EXPECT_NE(r.out.find(c), std::string::npos) << "armopt " << flag << " does not mention " << c << ":\n" << r.out;
  }
  const auto v = run(args({"--version"}));
  expectSuccess(v);
  EXPECT_NE(v.out.find("armopt"), std::string::npos);
}

TEST_F(CliDynamics, HelpMentionsEveryOption) {
  const auto r = run(args({"dynamics", "--help"}));
  expectSuccess(r);
  for (const char* o : {"--model", "--states", "--out", "--json", "qdd1", "fi_x", "ri_1"})
    EXPECT_NE(r.out.find(o), std::string::npos) << "armopt dynamics --help does not mention " << o << ":\n" << r.out;
}

}  // namespace
