// `armopt track` end to end on SU-1 (examples/problems/swing_up.json, optimized once per test
// process by `armopt optimize`): bad input refused with one line and no file; the log is honest
// (each row re-integrated by an independent fixed-step RK4 gives the next); the summary's numbers
// follow from the log; the Monte Carlo result does not depend on --threads; gains and fit files;
// MPC in the iteration budget (reproducible) with its re-solve statistics.
#include "cli_helpers.hpp"

#include "armopt/dynamics/simulate.hpp"

#include <cmath>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace dyn = armopt::dynamics;

const std::string kProblem = sourcePath("examples/problems/swing_up.json");

class CliTrack : public CliTest {
 protected:
  // SU-1's optimum, solved once per process into a directory of its own (the tests' work
  // directories differ), removed when the process exits.
  static const std::string& su1Trajectory() {
    struct SharedDir {
      std::string path = (fs::temp_directory_path() / "armopt_cli_track_XXXXXX").string();
      SharedDir() {
        if (!::mkdtemp(path.data())) throw std::runtime_error("mkdtemp failed");
      }
      ~SharedDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
      }
    };
    static const SharedDir dir;
    static const std::string traj = [] {
      const std::string t = dir.path + "/su1.csv";
      const std::string cmd = shellQuote(ARMOPT_EXE) + " optimize --problem " + shellQuote(kProblem) + " --out " +
                              shellQuote(t) + " >/dev/null 2>&1";
      if (std::system(cmd.c_str()) != 0) throw std::runtime_error("armopt optimize of SU-1 failed");
      return t;
    }();
    return traj;
  }

  RunResult track(std::initializer_list<std::string> extra, const std::string& out = "log.csv",
                  const std::string& summary = "s.json") const {
    return run(args({"track", "--problem", kProblem, "--traj", su1Trajectory(), "--out", out, "--summary", summary}) +
               " " + args(extra));
  }

  nlohmann::json summary(const std::string& name = "s.json") const {
    return nlohmann::json::parse(readFile(work() / name));
  }

  // The planning model with the densities and the friction scaled, as a plant file.
  std::string plantFile(double density_factor, double friction_factor) const {
    nlohmann::json m = nlohmann::json::parse(readFile(sourcePath("examples/models/arm3.json")));
    for (auto& link : m["links"]) link["density"] = link["density"].get<double>() * density_factor;
    m["friction"] = m["friction"].get<double>() * friction_factor;
    writeFile(work() / "plant.json", m.dump());
    return path("plant.json");
  }
};

TEST_F(CliTrack, BadInputIsRefusedWithOneLineAndNoFile) {
  const std::string traj = su1Trajectory();
  const auto before = files();
  const std::string p = "armopt track: ";
  expectFailure(track({"--controller", "lqg"}), p, {"lqg", "tvlqr, lqr, open-loop, pd or mpc"}, before);
  expectFailure(track({"--sense", "z"}), p, {"--sense", "\"z\""}, before);
  expectFailure(track({"--sense", "q", "--controller", "open-loop"}), p, {"--sense q", "open loop"}, before);
  expectFailure(track({"--sense", "q", "--noise-qd", "0.01"}), p, {"--noise-qd", "--sense q"}, before);
  expectFailure(track({"--kalman-sigma-u", "1"}), p, {"--kalman-sigma-u", "--sense q"}, before);
  expectFailure(track({"--sense", "q", "--kalman-sigma-q", "0"}), p, {"--kalman-sigma-q", "positive"}, before);
  expectFailure(track({"--q", "1,2"}), p, {"--q"}, before);
  expectFailure(track({"--r", "0"}), p, {"--r"}, before);
  expectFailure(track({"--kp", "10"}), p, {"--kp", "--controller pd"}, before);
  expectFailure(track({"--controller", "pd", "--gains-out", "g.csv"}), p, {"--gains-out", "tvlqr"}, before);
  expectFailure(track({"--gains-out", "g.txt"}), p, {"--gains-out", ".csv", ".json"}, before);
  expectFailure(track({"--spread", "density=0.05"}), p, {"--monte-carlo"}, before);
  expectFailure(track({"--monte-carlo", "3", "--spread", "mass=0.1"}), p, {"mass=0.1", "density=S"}, before);
  expectFailure(track({"--monte-carlo", "3", "--spread", "density=0.1", "--from-fit", "f.json"}), p,
                {"alternatives"}, before);
  expectFailure(track({"--monte-carlo", "3", "--from-fit", "missing.json"}), p, {"missing.json"}, before);
  expectFailure(track({"--rate", "0"}), p, {"--rate"}, before);
  expectFailure(track({"--delay", "-1"}), p, {"--delay"}, before);
  expectFailure(track({"--horizon", "1"}), p, {"--horizon", "--controller mpc"}, before);
  expectFailure(track({"--controller", "mpc", "--mpc-rate", "30"}), p, {"--mpc-rate", "divide"}, before);
  expectFailure(track({"--controller", "mpc", "--horizon", "0.33"}), p, {"--horizon", "whole number"}, before);
  expectFailure(track({"--controller", "mpc", "--mpc-budget", "cpu"}), p, {"--mpc-budget", "cpu"}, before);
  expectFailure(track({"--controller", "mpc", "--monte-carlo", "2", "--threads", "2"}), p,
                {"--threads", "serially", "not thread-safe"}, before);
  expectFailure(track({}, "nodir/log.csv"), p, {"nodir"}, before);
  expectFailure(track({}, traj), p, {"--out", "--traj"}, before);
  expectFailure(track({}, "same.csv", "same.csv"), p, {"--out", "--summary"}, before);
  expectFailure(run(args({"track", "--problem", kProblem, "--traj", "none.csv", "--out", "l.csv", "--summary",
                          "s.json"})),
                p, {"none.csv"}, before);
  // A 2-link plant for a 3-link problem.
  writeFile(work() / "two.json", R"({"name": "two", "gravity": 9.81, "friction": 0.1, "links": [
    {"density": 1000, "size": [0.05, 0.05, 0.5], "axis": [1, 0, 0], "a": [0, 0, 0], "b": [0, 0, 0.25]},
    {"density": 1000, "size": [0.05, 0.05, 0.5], "axis": [1, 0, 0], "a": [0, 0, 0.25], "b": [0, 0, 0.25]}]})");
  const auto with_two = files();
  expectFailure(track({"--plant", path("two.json")}), p, {"--plant", "joints"}, with_two);
}

TEST_F(CliTrack, TheLogIsHonest) {
  const std::string plant = plantFile(1.1, 1.4);
  const auto r = track({"--plant", plant, "--noise-q", "1e-3", "--noise-qd", "1e-2", "--delay", "1", "--seed", "5"});
  expectSuccess(r);
  const armopt::core::Table log = armopt::core::readCsv(path("log.csv"));
  ASSERT_EQ(log.rows(), 401);
  const dyn::Model model = dyn::loadModel(plant);
  dyn::SimulateOptions rk4;
  rk4.integrator = dyn::IntegratorKind::RungeKutta4;
  rk4.rk4_step = 1e-4;  // 100 steps per 10 ms period: local error ~1e-16, far below DOPRI5's 1e-10
  double worst = 0.0;
  const auto state = [&log](int k) {
    Eigen::VectorXd x(6);
    for (int i = 1; i <= 3; ++i) x(i - 1) = log.values(k, log.index(indexed("q", i)));
    for (int i = 1; i <= 3; ++i) x(2 + i) = log.values(k, log.index(indexed("qd", i)));
    return x;
  };
  for (int k = 0; k + 1 < log.rows(); k += 4) {  // every 4th row keeps the test at ~1 s
    Eigen::RowVectorXd u(3);
    for (int i = 1; i <= 3; ++i) u(i - 1) = log.values(k, log.index(indexed("u", i)));
    const double h = log.values(k + 1, 0) - log.values(k, 0);
    const dyn::SimulationLog one =
        dyn::simulate(model, state(k), dyn::Input::zeroOrderHold(Eigen::VectorXd::Zero(1), u), h, 1.0 / h, rk4);
    ASSERT_EQ(one.samples(), 2);
    Eigen::VectorXd next(6);
    next << one.q.row(1).transpose(), one.qd.row(1).transpose();
    worst = std::max(worst, (next - state(k + 1)).cwiseAbs().maxCoeff());
  }
  std::printf("track log re-integrated by RK4: worst next-row difference %.2e\n", worst);
  EXPECT_LT(worst, 1e-8);  // DOPRI5 at rtol 1e-10 per period; the CSV's 17 digits are exact
}

TEST_F(CliTrack, TheSummaryFollowsFromTheLog) {
  const auto r = track({"--plant", plantFile(0.9, 0.7), "--noise-q", "1e-3", "--noise-qd", "1e-2"});
  expectSuccess(r);
  const armopt::core::Table log = armopt::core::readCsv(path("log.csv"));
  const nlohmann::json s = summary();
  const int rows = log.rows(), M = rows - 1;
  EXPECT_EQ(s["ticks"].get<int>(), rows);
  EXPECT_DOUBLE_EQ(s["duration"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(s["hold"].get<double>(), 1.0);
  const auto angleError = [&log](int k) {
    double e = 0.0;
    for (int i = 1; i <= 3; ++i)
      e = std::max(e, std::abs(log.values(k, log.index(indexed("q", i))) -
                               log.values(k, log.index(indexed("q", i) + "_ref"))));
    return e;
  };
  double max_tracking = 0.0, effort = 0.0;
  int saturated = 0, end_row = -1;
  const double bound[3] = {20, 20, 8};
  for (int k = 0; k < rows; ++k) {
    const double t = log.values(k, 0);
    if (t <= 3.0 + 1e-9) max_tracking = std::max(max_tracking, angleError(k));
    if (std::abs(t - 3.0) < 1e-9) end_row = k;
    bool clamped = false;
    for (int i = 1; i <= 3; ++i) {
      const double u = log.values(k, log.index(indexed("u", i)));
      clamped = clamped || std::abs(u) == bound[i - 1];
      if (k < M) effort += u * u * (log.values(k + 1, 0) - log.values(k, 0));
    }
    if (clamped) ++saturated;
  }
  ASSERT_GE(end_row, 0);
  EXPECT_DOUBLE_EQ(s["max_tracking_error"].get<double>(), max_tracking);
  EXPECT_DOUBLE_EQ(s["trajectory_end_error"].get<double>(), angleError(end_row));
  EXPECT_DOUBLE_EQ(s["final_error"].get<double>(), angleError(M));
  double qd_end = 0.0;
  for (int i = 1; i <= 3; ++i) qd_end = std::max(qd_end, std::abs(log.values(M, log.index(indexed("qd", i)))));
  EXPECT_DOUBLE_EQ(s["final_error_qd"].get<double>(), qd_end);
  EXPECT_NEAR(s["effort"].get<double>(), effort, 1e-9 * effort);  // held torques: the sum is the integral
  EXPECT_DOUBLE_EQ(s["saturated_fraction"].get<double>(), static_cast<double>(saturated) / M);
  EXPECT_EQ(s["success"].get<bool>(), s["final_error"].get<double>() <= 0.02);
  EXPECT_DOUBLE_EQ(s["plant"]["density1"].get<double>(), 2700.0 * 0.9);
  // The report says the same.
  EXPECT_NE(r.out.find("final error"), std::string::npos);
}

// --sense q: the controller sees the measured angles and the filter's velocities; the log's
// qd_meas is that estimate (the angles' noise alone would not explain it), close to the truth.
TEST_F(CliTrack, AnglesOnlySensingRunsOnTheKalmanEstimate) {
  const auto r = track({"--plant", plantFile(1.12, 1.5), "--sense", "q", "--noise-q", "1e-3", "--delay", "1",
                        "--seed", "4"});
  expectSuccess(r);
  EXPECT_NE(r.out.find("Kalman filter"), std::string::npos) << r.out;
  const nlohmann::json s = summary();
  EXPECT_EQ(s["sense"], "q");
  EXPECT_DOUBLE_EQ(s["kalman"]["sigma_q"].get<double>(), 1e-3);
  EXPECT_DOUBLE_EQ(s["kalman"]["sigma_u"].get<double>(), 2.0);
  EXPECT_LT(s["kalman"]["hold_spectral_radius"].get<double>(), 1.0);
  EXPECT_LE(s["final_error"].get<double>(), 0.05);
  EXPECT_LE(s["max_tracking_error"].get<double>(), 0.5);
  const armopt::core::Table log = armopt::core::readCsv(path("log.csv"));
  double q_noise = 0.0, qd_error = 0.0;
  for (int k = 1; k < log.rows(); ++k)
    for (int i = 1; i <= 3; ++i) {
      q_noise = std::max(q_noise, std::abs(log.values(k, log.index(indexed("q", i) + "_meas")) -
                                           log.values(k, log.index(indexed("q", i)))));
      qd_error = std::max(qd_error, std::abs(log.values(k, log.index(indexed("qd", i) + "_meas")) -
                                             log.values(k, log.index(indexed("qd", i)))));
    }
  EXPECT_GT(q_noise, 1e-3);  // the angles are measured with their noise (401 x 3 draws reach 1 sigma)
  EXPECT_LT(q_noise, 6e-3);
  EXPECT_GT(qd_error, 0.0);  // an estimate, not the true velocity
  EXPECT_LT(qd_error, 1.0);  // and a useful one (rad/s) on a swing that reaches several rad/s
  std::printf("--sense q on the heavy corner: final %.3e, max tracking %.3e, worst velocity estimate error %.3f rad/s\n",
              s["final_error"].get<double>(), s["max_tracking_error"].get<double>(), qd_error);
  // The same run with the whole state measured is a different run.
  expectSuccess(track({"--plant", plantFile(1.12, 1.5), "--noise-q", "1e-3", "--delay", "1", "--seed", "4"}, "x.csv",
                      "x.json"));
  EXPECT_EQ(summary("x.json")["sense"], "x");
  EXPECT_FALSE(summary("x.json").contains("kalman"));
}

TEST_F(CliTrack, MonteCarloDoesNotDependOnThreads) {
  const std::initializer_list<std::string> common{"--monte-carlo", "6", "--spread", "density=0.05,friction=0.2",
                                                  "--noise-q", "1e-3", "--noise-qd", "1e-2", "--seed", "3"};
  std::vector<std::string> one(common), two(common);
  const auto go = [this](std::vector<std::string> a, const char* threads, const char* out, const char* sum) {
    std::string s = args({"track", "--problem", kProblem, "--traj", su1Trajectory(), "--out", out, "--summary", sum,
                          "--threads", threads});
    for (const std::string& x : a) s += " " + shellQuote(x);
    return run(s);
  };
  expectSuccess(go(one, "1", "log1.csv", "s1.json"));
  expectSuccess(go(two, "2", "log2.csv", "s2.json"));
  const nlohmann::json a = summary("s1.json"), b = summary("s2.json");
  EXPECT_EQ(a["monte_carlo"]["threads"].get<int>(), 1);
  EXPECT_EQ(b["monte_carlo"]["threads"].get<int>(), 2);
  for (const char* key : {"success_rate", "final_error_quantiles", "worst_plant"}) EXPECT_EQ(a[key], b[key]) << key;
  EXPECT_EQ(readFile(work() / "log1.csv"), readFile(work() / "log2.csv"));
  EXPECT_EQ(a["worst_plant"]["parameters"].size(), 4u);
  EXPECT_EQ(a["monte_carlo"]["plants"].get<int>(), 6);
  EXPECT_LE(a["final_error_quantiles"]["p50"].get<double>(), a["final_error_quantiles"]["p95"].get<double>());
  EXPECT_EQ(a["final_error_quantiles"]["max"], a["worst_plant"]["final_error"]);
}

TEST_F(CliTrack, FromFitCentresTheBatchOnTheEstimates) {
  writeFile(work() / "fit.json", R"({
    "densities": [{"value": 2750.0, "std": 30.0}, {"value": 2650.0, "std": 40.0}, {"value": 2700.0, "std": null}],
    "friction": [{"value": 0.25, "std": 0.02}],
    "parameters": ["density1", "density2", "friction"],
    "correlation": [[1.0, 0.5, -0.2], [0.5, 1.0, 0.1], [-0.2, 0.1, 1.0]]})");
  const auto r = track({"--monte-carlo", "4", "--from-fit", path("fit.json"), "--json"});
  expectSuccess(r);
  const nlohmann::json s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s, summary());
  EXPECT_EQ(s["monte_carlo"]["source"], "fit");
  EXPECT_DOUBLE_EQ(s["plant"]["density1"].get<double>(), 2750.0);
  EXPECT_DOUBLE_EQ(s["plant"]["friction"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(s["worst_plant"]["parameters"]["density3"].get<double>(), 2700.0);  // no std: held
  EXPECT_NE(s["monte_carlo"]["notes"][0].get<std::string>().find("density3"), std::string::npos);
}

TEST_F(CliTrack, GainsAndTheOtherControllers) {
  expectSuccess(track({"--gains-out", "g.csv"}));
  expectSuccess(track({"--gains-out", "g.json"}, "log2.csv", "s2.json"));
  const armopt::core::Table g = armopt::core::readCsv(path("g.csv"));
  const nlohmann::json j = nlohmann::json::parse(readFile(work() / "g.json"));
  ASSERT_EQ(g.rows(), 301);
  EXPECT_EQ(j["K"].size(), 300u);
  EXPECT_DOUBLE_EQ(g.values(0, g.index("K2_5")), j["K"][0][1][4].get<double>());
  EXPECT_EQ(readFile(work() / "log.csv"), readFile(work() / "log2.csv"));  // the gains change nothing
  for (const char* c : {"lqr", "pd", "open-loop"}) {
    const auto r = track({"--controller", c, "--plant", plantFile(1.1, 1.0)});
    expectSuccess(r);
    EXPECT_EQ(summary()["controller"].get<std::string>(), c);
  }
  // Open loop on a heavier plant misses (exit 0 whatever the success).
  EXPECT_FALSE(summary()["success"].get<bool>());
  const auto pd = track({"--controller", "pd", "--kp", "80", "--kd", "8,8,4"});
  expectSuccess(pd);
}

TEST_F(CliTrack, MpcReportsItsResolves) {
  // The iteration budget: the same run on every machine. 20 Hz re-solves of a 1 s horizon (the
  // defaults) on a plant 10 % heavier.
  const auto r = track({"--controller", "mpc", "--mpc-budget", "iterations", "--plant", plantFile(1.1, 1.0), "--json"});
  expectSuccess(r);
  const nlohmann::json s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s, summary());
  EXPECT_EQ(s["controller"], "mpc");
  EXPECT_TRUE(s["success"].get<bool>());
  EXPECT_LE(s["max_tracking_error"].get<double>(), 0.5);
  const nlohmann::json& m = s["mpc"];
  EXPECT_DOUBLE_EQ(m["rate"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(m["horizon"].get<double>(), 1.0);
  EXPECT_EQ(m["intervals"].get<int>(), 20);
  EXPECT_EQ(m["budget"], "iterations");
  EXPECT_EQ(m["ticks"].get<int>(), 81);  // 3 s + 1 s at 20 Hz, both ends
  EXPECT_EQ(m["accepted"].get<int>() + m["overruns"].get<int>() + m["failures"].get<int>(), 81);
  for (const char* q : {"median", "p95", "max"}) EXPECT_GT(m["solve_seconds"][q].get<double>(), 0.0) << q;
  EXPECT_LE(m["iterations"]["max"].get<int>(), m["max_iterations"].get<int>());
  EXPECT_EQ(m["real_time"].get<bool>(), m["solve_seconds"]["p95"].get<double>() <= m["period"].get<double>());
  // The log has one row per 100 Hz tick, as for every controller; the text report has the MPC lines.
  EXPECT_EQ(armopt::core::readCsv(path("log.csv")).rows(), 401);
  const auto text = track({"--controller", "mpc", "--mpc-budget", "iterations", "--plant", plantFile(1.1, 1.0)},
                          "log2.csv", "s2.json");
  expectSuccess(text);
  for (const char* w : {"MPC", "re-solves at 20 Hz", "solve time", "overruns"})
    EXPECT_NE(text.out.find(w), std::string::npos) << w;
  EXPECT_EQ(readFile(work() / "log.csv"), readFile(work() / "log2.csv"));  // reproducible
}

}  // namespace
