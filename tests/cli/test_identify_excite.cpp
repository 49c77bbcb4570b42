// `armopt excite` end to end (the excitation design of identification): a small design written as an
// inputs CSV that `armopt simulate --inputs` replays (its u columns are the designed torques), the
// report against the plain sum-of-sines input, and bad options refused with one line and no file.
#include "cli_helpers.hpp"

#include <cmath>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace ad = armopt::dynamics;
using nlohmann::json;

class CliExcite : public CliTest {};

TEST_F(CliExcite, DesignReplaysThroughSimulate) {
  const auto r = run(args({"excite", "--model", defaultModel(), "--duration", "3", "--rate", "50", "--bounds-u",
                           "20,20,8", "--bounds-qd", "6", "--harmonics", "2", "--starts", "2", "--evaluations", "30",
                           "--out", "U.csv", "--baseline-out", "B.csv", "--json"}));
  expectSuccess(r);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["parameters"], json({"density1", "density2", "density3", "friction"}));
  EXPECT_TRUE(j["feasible"].get<bool>());
  EXPECT_LE(j["max_velocity_ratio"].get<double>(), 1.0);
  EXPECT_LE(j["log_det"].get<double>(), j["baseline_log_det"].get<double>());
  ASSERT_EQ(j["predicted_std"].size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_GT(j["predicted_std"][k].get<double>(), 0.0);
  const armopt::core::Table u = armopt::core::readCsv(path("U.csv"));
  EXPECT_EQ(u.names, (std::vector<std::string>{"t", "u1", "u2", "u3"}));
  ASSERT_EQ(u.rows(), 151);
  EXPECT_LE(u.columns("u", 3).col(0).cwiseAbs().maxCoeff(), 20.0 + 1e-12);
  EXPECT_LE(u.columns("u", 3).col(2).cwiseAbs().maxCoeff(), 8.0 + 1e-12);
  EXPECT_TRUE(armopt::core::readCsv(path("B.csv")).has("u3"));
  // Replay: the log records the designed torques at its samples.
  std::string x0;
  for (const auto& v : j["x0"]) {
    if (!x0.empty()) x0 += ',';
    x0 += armopt::core::formatNumber(v.get<double>());
  }
  const auto s = run(args({"simulate", "--model", defaultModel(), "--x0", x0, "--inputs", "U.csv", "--duration", "3",
                           "--rate", "50", "--out", "L.csv"}));
  expectSuccess(s);
  const armopt::core::Table log = armopt::core::readCsv(path("L.csv"));
  EXPECT_EQ(log.columns("u", 3), u.columns("u", 3));
  EXPECT_LE(log.columns("qd", 3).cwiseAbs().maxCoeff(), 6.0 * 1.001);
}

TEST_F(CliExcite, TableOnStdout) {
  const auto r = run(args({"excite", "--model", defaultModel(), "--duration", "2", "--rate", "50", "--bounds-u",
                           "10", "--harmonics", "1", "--starts", "1", "--evaluations", "10", "--out", "U.csv"}));
  expectSuccess(r);
  for (const char* part : {"density1", "friction", "designed", "sum of sines", "wrote U.csv"})
    EXPECT_NE(r.out.find(part), std::string::npos) << part << "\n" << r.out;
}

TEST_F(CliExcite, RefusesBadOptions) {
  const auto before = files();
  const std::string m = defaultModel();
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--bounds-u", "1,2", "--out",
                          "U.csv"})),
                "armopt excite: ", {"--bounds-u", "expected 1, 3"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--bounds-qd", "1,-1,0,1,0,1",
                          "--out", "U.csv"})),
                "armopt excite: ", {"--bounds-qd", "lo < hi"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "0", "--rate", "50", "--out", "U.csv"})),
                "armopt excite: ", {"--duration"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--fit", "mass", "--out",
                          "U.csv"})),
                "armopt excite: ", {"mass"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--x0", "0,0", "--out",
                          "U.csv"})),
                "armopt excite: ", {"--x0", "expected 6"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--criterion", "e", "--out",
                          "U.csv"})),
                "armopt excite: ", {"--criterion", "expected d"}, before);
  expectFailure(run(args({"excite", "--model", m, "--duration", "2", "--rate", "50", "--max-seconds", "-1",
                          "--out", "U.csv"})),
                "armopt excite: ", {"--max-seconds"}, before);
}

}  // namespace
