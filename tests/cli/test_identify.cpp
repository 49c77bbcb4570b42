// `armopt identify` end to end: `armopt simulate` records a log of a "true" arm (densities x1.1,
// x0.9, x1.1 and k = 0.35 instead of the model's 2700 and 0.2) under torques written by the test,
// `armopt identify` recovers it from the nominal model, and the fit JSON carries every field of
// docs/formats.md; subsets, per-joint friction, logs without velocities, given noise levels, the robust
// loss, a log that does not excite a parameter, and bad input refused with one line and no file.
#include "cli_helpers.hpp"

#include "armopt/dynamics/model.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace {

using namespace armopt::cli_test;
namespace ad = armopt::dynamics;
using nlohmann::json;

const std::string kIdentifyX0 = "0.1,-1.2,0.4,0,0.3,-0.2";
const std::vector<double> kTruth{2970.0, 2430.0, 2970.0, 0.35};

class CliIdentify : public CliTest {
 protected:
  // The truth as a model file, and sum-of-sines torques at 100 Hz (scale per joint).
  void writeTruth(const std::string& name, bool planar = false) const {
    ad::Model m = ad::loadModel(defaultModel());
    m.links[0].density *= 1.1;
    m.links[1].density *= 0.9;
    m.links[2].density *= 1.1;
    m.friction = {0.35};
    if (planar) {  // links 2 and 3 swing in the plane through joint 1's axis: no torque about it
      m.links[1].a.x() = 0.0;
      m.links[2].a.x() = 0.0;
    }
    ad::saveModel(m, path(name));
  }
  void writeInputs(const std::string& name, double duration, double u1_scale = 1.0) const {
    std::string csv = "t,u1,u2,u3\n";
    const int rows = static_cast<int>(std::lround(duration * 100.0)) + 1;
    for (int k = 0; k < rows; ++k) {
      const double s = k / 100.0;
      const double u1 = u1_scale * (6 * std::sin(1.3 * s) + 4 * std::sin(3.7 * s + 0.4) + 2 * std::sin(7.9 * s + 1.0));
      const double u2 = 8 * std::sin(1.9 * s + 0.3) + 5 * std::sin(4.3 * s + 1.1) + 3 * std::sin(9.1 * s);
      const double u3 = 3 * std::sin(2.3 * s + 0.7) + 2 * std::sin(5.3 * s + 0.2) + std::sin(11.3 * s);
      csv += armopt::core::formatNumber(s) + "," + armopt::core::formatNumber(u1) + "," + armopt::core::formatNumber(u2) + "," +
             armopt::core::formatNumber(u3) + "\n";
    }
    writeFile(path(name), csv);
  }
  // armopt simulate: the log an experiment would record.
  void simulateLog(const std::string& out, double duration, const std::string& noise_q, const std::string& noise_qd,
                   const std::string& model = "true.json", const std::string& x0 = kIdentifyX0) const {
    const auto r = run(args({"simulate", "--model", model, "--x0", x0, "--inputs", "U.csv", "--duration",
                             std::to_string(duration), "--rate", "100", "--rtol", "1e-12", "--noise-q", noise_q,
                             "--noise-qd", noise_qd, "--seed", "7", "--out", out}));
    expectSuccess(r);
  }
  static json readJson(const std::string& file) { return json::parse(readFile(file)); }
};

TEST_F(CliIdentify, RoundTripRecoversTheTruthWithItsStandardErrors) {
  writeTruth("true.json");
  writeInputs("U.csv", 10.0);
  simulateLog("L.csv", 10.0, "0.001", "0.01");
  const auto r = run(args({"identify", "--model", defaultModel(), "--log", "L.csv", "--out", "fit.json"}));
  expectSuccess(r);
  // The table names every parameter, its estimate, std and the model's value; then the file.
  for (const char* part : {"density1", "density2", "density3", "friction", "estimate", "std", "model", "wrote fit.json"})
    EXPECT_NE(r.out.find(part), std::string::npos) << part << "\n" << r.out;
  const json fit = readJson(path("fit.json"));
  // the documented fields.
  for (const char* key : {"densities", "friction", "initial_state", "parameters", "correlation", "warnings",
                          "rms_residual", "iterations", "converged", "solve_seconds"})
    EXPECT_TRUE(fit.contains(key)) << key;
  EXPECT_EQ(fit["parameters"], json({"density1", "density2", "density3", "friction"}));
  ASSERT_EQ(fit["densities"].size(), 3u);
  ASSERT_EQ(fit["friction"].size(), 1u);
  std::vector<double> value, std;
  for (const auto& e : fit["densities"]) value.push_back(e["value"]), std.push_back(e["std"]);
  value.push_back(fit["friction"][0]["value"]);
  std.push_back(fit["friction"][0]["std"]);
  for (int j = 0; j < 4; ++j) {
    EXPECT_GT(std[j], 0.0);
    EXPECT_LT(std[j], 1e-3 * kTruth[j]);  // well determined: ~0.005 % on this log
    EXPECT_LT(std::abs(value[j] - kTruth[j]), 4.0 * std[j]) << j;
  }
  ASSERT_EQ(fit["initial_state"].size(), 6u);
  const Eigen::VectorXd x0 = armopt::core::parseNumberList(kIdentifyX0, "x0");
  for (int i = 0; i < 6; ++i) EXPECT_LT(std::abs(fit["initial_state"][i].get<double>() - x0[i]), 1e-2);
  const Eigen::MatrixXd C = jsonMatrix(fit["correlation"]);
  ASSERT_EQ(C.rows(), 4);
  ASSERT_EQ(C.cols(), 4);
  for (int a = 0; a < 4; ++a) {
    EXPECT_DOUBLE_EQ(C(a, a), 1.0);
    for (int b = 0; b < 4; ++b) EXPECT_NEAR(C(a, b), C(b, a), 1e-12);
  }
  EXPECT_TRUE(fit["warnings"].empty()) << fit["warnings"];
  EXPECT_NEAR(fit["rms_residual"].get<double>(), 1e-3, 1e-4);
  EXPECT_GT(fit["iterations"].get<int>(), 0);
  EXPECT_TRUE(fit["converged"].get<bool>());
  EXPECT_GT(fit["solve_seconds"].get<double>(), 0.0);
  EXPECT_NEAR(fit["sigma_qd"].get<double>(), 1e-2, 1e-3);
}

TEST_F(CliIdentify, SubsetAndPerJointFrictionOnStdout) {
  writeTruth("true.json");
  writeInputs("U.csv", 5.0);
  simulateLog("L.csv", 5.0, "0", "0");
  const auto before = files();
  const auto r = run(args({"identify", "--model", defaultModel(), "--log", "L.csv", "--fit",
                           "density1,density3,friction:per-joint", "--json"}));
  expectSuccess(r);
  EXPECT_EQ(files(), before) << "no --out: no file";
  const json fit = json::parse(r.out);
  EXPECT_EQ(fit["parameters"], json({"density1", "density3", "friction1", "friction2", "friction3"}));
  // density2 is not fitted: the model's value, std null. The truth's density2 is 2430, so the fit
  // (which keeps 2700) cannot match the log exactly: only the fields are checked here.
  EXPECT_TRUE(fit["densities"][1]["std"].is_null());
  EXPECT_DOUBLE_EQ(fit["densities"][1]["value"].get<double>(), 2700.0);
  EXPECT_TRUE(fit["densities"][0]["std"].is_number());
  ASSERT_EQ(fit["friction"].size(), 3u);
  for (const auto& e : fit["friction"]) EXPECT_TRUE(e["std"].is_number());
  EXPECT_EQ(fit["correlation"].size(), 5u);
}

TEST_F(CliIdentify, LogWithoutVelocitiesAndGivenNoiseLevel) {
  writeTruth("true.json");
  writeInputs("U.csv", 5.0);
  simulateLog("full.csv", 5.0, "0.001", "0");
  // Drop the velocity columns (and shuffle the rest): columns are found by name.
  const armopt::core::Table full = armopt::core::readCsv(path("full.csv"));
  std::vector<std::string> names{"u3", "q2", "t", "u1", "q1", "q3", "u2"};
  Eigen::MatrixXd values(full.rows(), static_cast<Eigen::Index>(names.size()));
  for (std::size_t c = 0; c < names.size(); ++c) values.col(static_cast<Eigen::Index>(c)) = full.column(names[c]);
  armopt::core::writeCsv(path("L.csv"), names, values);
  const auto r = run(args({"identify", "--model", defaultModel(), "--log", "L.csv", "--sigma-q", "0.001", "--out",
                           "fit.json", "--json"}));
  expectSuccess(r);
  const json fit = readJson(path("fit.json"));
  EXPECT_EQ(json::parse(r.out)["parameters"], fit["parameters"]);
  EXPECT_FALSE(fit["noise_estimated"]["q"].get<bool>());
  EXPECT_DOUBLE_EQ(fit["sigma_q"].get<double>(), 0.001);
  EXPECT_TRUE(fit["sigma_qd"].is_null());
  for (int j = 0; j < 3; ++j)
    EXPECT_LT(std::abs(fit["densities"][j]["value"].get<double>() - kTruth[j]),
              4.0 * fit["densities"][j]["std"].get<double>());
  // --sigma-qd for a log without velocities is a mistake.
  const auto before = files();
  const auto bad = run(args({"identify", "--model", defaultModel(), "--log", "L.csv", "--sigma-qd", "0.01", "--out",
                             "other.json"}));
  expectFailure(bad, "armopt identify: ", {"--sigma-qd", "no velocity columns"}, before);
}

TEST_F(CliIdentify, RobustLoss) {
  writeTruth("true.json");
  writeInputs("U.csv", 5.0);
  simulateLog("L.csv", 5.0, "0.001", "0.01");
  const auto r = run(args({"identify", "--model", defaultModel(), "--log", "L.csv", "--loss", "huber", "--json"}));
  expectSuccess(r);
  const json fit = json::parse(r.out);
  EXPECT_EQ(fit["loss"], "huber");
  EXPECT_TRUE(fit["converged"].get<bool>());
}

// u1 = 0 and links 2, 3 swinging in the plane of joint 1's axis: joint 1 never turns and density1
// leaves no trace in the log. The fit says so by name instead of giving a confident number.
TEST_F(CliIdentify, NamesWhatTheLogDoesNotExcite) {
  writeTruth("true.json", /*planar=*/true);
  ad::Model nominal = ad::loadModel(defaultModel());
  nominal.links[1].a.x() = 0.0;
  nominal.links[2].a.x() = 0.0;
  ad::saveModel(nominal, path("nominal.json"));
  writeInputs("U.csv", 6.0, /*u1_scale=*/0.0);
  // Noisy velocities too: exact ones would add the (true) warning that they look noise-free.
  simulateLog("L.csv", 6.0, "0.001", "0.01", "true.json", "0,-1.2,0.4,0,0.3,-0.2");
  const auto r = run(args({"identify", "--model", "nominal.json", "--log", "L.csv", "--out", "fit.json"}));
  expectSuccess(r);
  EXPECT_NE(r.out.find("warning: density1 is not excited"), std::string::npos) << r.out;
  const json fit = readJson(path("fit.json"));
  EXPECT_TRUE(fit["densities"][0]["std"].is_null());
  EXPECT_TRUE(fit["densities"][1]["std"].is_number());
  ASSERT_EQ(fit["warnings"].size(), 1u) << fit["warnings"];
  EXPECT_NE(fit["warnings"][0].get<std::string>().find("density1"), std::string::npos);
  EXPECT_TRUE(fit["correlation"][0][1].is_null());
}

TEST_F(CliIdentify, RefusesBadInputWithOneLineAndNoFile) {
  writeFile(path("L.csv"),
            "t,q1,q2,q3,u1,u2,u3\n"
            "0,0,0,0,0,0,0\n"
            "0.01,0,0,0,0,0,0\n"
            "0.02,0,0,0,0,0,0\n"
            "0.03,0,zero,0,0,0,0\n");
  writeFile(path("T.csv"),
            "t,q1,q2,q3,u1,u2,u3\n"
            "0,0,0,0,0,0,0\n"
            "0.01,0,0,0,0,0,0\n"
            "0.01,0,0,0,0,0,0\n");
  writeFile(path("M.csv"), "t,q1,q2,u1,u2,u3\n0,0,0,0,0,0\n0.01,0,0,0,0,0\n");
  const auto before = files();
  const std::string model = defaultModel();
  auto identify = [&](std::initializer_list<std::string> extra) {
    std::string a = args({"identify", "--model", model});
    for (const auto& e : extra) {
      a += ' ';
      a += shellQuote(e);
    }
    a += ' ';
    a += args({"--out", "fit.json"});
    return run(a);
  };
  expectFailure(identify({"--log", "L.csv"}), "armopt identify: ", {"L.csv:5", "q2", "not a number"}, before);
  expectFailure(identify({"--log", "T.csv"}), "armopt identify: ", {"T.csv:4", "'t' does not increase"}, before);
  expectFailure(identify({"--log", "M.csv"}), "armopt identify: ", {"missing column 'q3'"}, before);
  expectFailure(identify({"--log", "none.csv"}), "armopt identify: ", {"none.csv"}, before);
  expectFailure(identify({"--log", "L.csv", "--fit", "mass2"}), "armopt identify: ", {"mass2", "density1"}, before);
  expectFailure(identify({"--log", "L.csv", "--loss", "cauchy"}), "armopt identify: ", {"--loss", "cauchy"}, before);
  expectFailure(identify({"--log", "L.csv", "--sigma-q", "-1"}), "armopt identify: ", {"--sigma-q"}, before);
  const auto missing = run(args({"identify", "--model", model}));
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("--log"), std::string::npos) << missing.err;
}

}  // namespace
