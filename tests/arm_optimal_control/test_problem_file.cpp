// Problem files of `armopt optimize` (docs/formats.md, "Problem file"): the examples load with the values
// they say, defaults and relative paths behave as documented, and every bad key or value is refused
// with a message naming the key.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armopt/arm_optimal_control/problem_file.hpp"

namespace {

using json = nlohmann::json;
using armopt::arm_optimal_control::ArmProblem;
using armopt::arm_optimal_control::loadProblem;
using armopt::arm_optimal_control::problemFromJson;

std::string source(const std::string& rel) { return std::string(ARMOPT_SOURCE_DIR) + "/" + rel; }
const std::string kProblems = source("examples/problems");

// A valid problem with the model inline (so no file is needed).
json valid() {
  json model = json::parse(R"({
    "name": "arm3", "gravity": 9.81, "friction": 0.2,
    "links": [
      {"density": 2700.0, "size": [0.30, 0.30, 1.00], "axis": [0, 0, 1], "a": [0.0, 0.0, 0.0],   "b": [0.0, 0.0, 0.50]},
      {"density": 2700.0, "size": [0.06, 0.50, 0.06], "axis": [1, 0, 0], "a": [0.20, 0.0, 0.50], "b": [0.0, 0.25, 0.0]},
      {"density": 2700.0, "size": [0.05, 0.40, 0.05], "axis": [1, 0, 0], "a": [0.055, 0.25, 0.0], "b": [0.0, 0.20, 0.0]}
    ]})");
  json j;
  j["model"] = model;
  j["initial_state"] = {0, -1.5707963267948966, 0, 0, 0, 0};
  j["final_state"] = {1.5707963267948966, 1.5707963267948966, 0, 0, 0, 0};
  j["duration"] = 3.0;
  j["bounds"] = {{"u", {{-20, 20}, {-20, 20}, {-8, 8}}}, {"qd", {{-6, 6}, {-6, 6}, {-6, 6}}}};
  j["cost"] = {{"effort", 1.0}};
  j["transcription"] = {{"method", "hermite-simpson"}, {"intervals", 100}};
  j["solver"] = {{"name", "ipopt"}, {"tol", 1e-8}};
  j["initial_guess"] = "linear";
  return j;
}

ArmProblem parse(const json& j) { return problemFromJson(j, "P.json", "/some/dir"); }

TEST(ProblemFile, SwingUpExampleHasTheDocumentedValues) {
  const ArmProblem p = loadProblem(kProblems + "/swing_up.json");
  EXPECT_EQ(p.model_source, source("examples/models/arm3.json"));
  EXPECT_EQ(p.joints(), 3);
  const double pi = std::numbers::pi;
  Eigen::VectorXd x0(6), xT(6);
  x0 << 0, -pi / 2, 0, 0, 0, 0;
  xT << pi / 2, pi / 2, 0, 0, 0, 0;
  EXPECT_EQ(p.problem.initial_state, x0);
  EXPECT_EQ(p.problem.final_state, xT);
  EXPECT_EQ(p.problem.duration, 3.0);
  EXPECT_FALSE(p.problem.free_time);
  EXPECT_EQ(p.problem.u_upper, Eigen::Vector3d(20, 20, 8));
  EXPECT_EQ(p.problem.u_lower, Eigen::Vector3d(-20, -20, -8));
  EXPECT_TRUE(std::isinf(p.problem.x_upper(0)));  // no q bounds
  EXPECT_EQ(p.problem.x_upper.tail(3), Eigen::Vector3d(6, 6, 6));
  EXPECT_EQ(p.problem.cost.effort, 1.0);
  EXPECT_EQ(p.problem.cost.time, 0.0);
  EXPECT_EQ(p.problem.cost.peak, 0.0);
  EXPECT_EQ(p.transcription.method, armopt::optimal_control::Transcription::Method::HermiteSimpson);
  EXPECT_EQ(p.transcription.intervals, 100);
  EXPECT_FALSE(p.transcription.tolerance);
  EXPECT_EQ(p.solver.name, armopt::arm_optimal_control::Solver::Ipopt);
  EXPECT_EQ(*p.solver.tol, 1e-8);
  EXPECT_TRUE(p.initial_guess.linear());
  EXPECT_FALSE(p.hasLoadLimits());
}

TEST(ProblemFile, EveryExampleLoads) {
  for (const char* name : {"swing_up", "min_torque", "swing_up_peak", "swing_up_min_time", "swing_up_load_limit"}) {
    SCOPED_TRACE(name);
    EXPECT_NO_THROW(loadProblem(kProblems + "/" + name + ".json"));
  }
  const ArmProblem mt = loadProblem(kProblems + "/min_torque.json");
  EXPECT_EQ(mt.problem.duration, 2.0);
  EXPECT_EQ(mt.transcription.intervals, 50);
  EXPECT_EQ(mt.problem.u_upper, Eigen::Vector3d(50, 50, 50));
  const ArmProblem mint = loadProblem(kProblems + "/swing_up_min_time.json");
  ASSERT_TRUE(mint.problem.free_time);
  EXPECT_GT(mint.problem.cost.time, 0.0);
  EXPECT_GT(mint.problem.cost.effort, 0.0);
  EXPECT_GT(loadProblem(kProblems + "/swing_up_peak.json").problem.cost.peak, 0.0);
  const ArmProblem load = loadProblem(kProblems + "/swing_up_load_limit.json");
  EXPECT_TRUE(load.hasLoadLimits());
  EXPECT_TRUE(std::isinf(load.joint_torque_limit(0)));
  EXPECT_TRUE(std::isfinite(load.joint_torque_limit(1)));
  EXPECT_TRUE(std::isinf(load.joint_force_limit(1)));
}

TEST(ProblemFile, DefaultsAndExtensions) {
  json j = valid();
  j.erase("final_state");
  j.erase("cost");
  j.erase("transcription");
  j.erase("solver");
  j.erase("initial_guess");
  j["bounds"] = {{"u", {nullptr, {nullptr, 5}, {-1, nullptr}}},
                 {"joint_force", {nullptr, 300, nullptr}},
                 {"joint_torque", {10, nullptr, nullptr}}};
  const ArmProblem p = parse(j);
  EXPECT_TRUE(p.problem.final_state.array().isNaN().all());  // all free
  EXPECT_EQ(p.problem.cost.effort, 1.0);
  EXPECT_EQ(p.transcription.method, armopt::optimal_control::Transcription::Method::HermiteSimpson);
  EXPECT_EQ(p.transcription.intervals, 50);
  EXPECT_EQ(p.solver.name, armopt::arm_optimal_control::Solver::Ipopt);
  EXPECT_FALSE(p.solver.tol);
  EXPECT_EQ(p.solver.hessian, armopt::optimal_control::HessianMode::Exact);
  EXPECT_EQ(p.model_source, "inline");
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(p.problem.u_lower, Eigen::Vector3d(-inf, -inf, -1));
  EXPECT_EQ(p.problem.u_upper, Eigen::Vector3d(inf, 5, inf));
  EXPECT_EQ(p.joint_force_limit, Eigen::Vector3d(inf, 300, inf));
  EXPECT_EQ(p.joint_torque_limit, Eigen::Vector3d(10, inf, inf));

  // cost given: the weights it does not name are zero.
  j["cost"] = {{"time", 2.0}};
  j["duration"] = {{"min", 1.0}, {"max", 4.0}};
  j["final_state"] = {1, nullptr, 0, 0, 0, 0};
  j["initial_guess"] = {{"file", "guess.csv"}};
  j["solver"] = {{"name", "nlopt"}, {"algorithm", "AUGLAG"}, {"max_iter", 500}};
  j["transcription"] = {{"method", "trapezoidal"}, {"intervals", 30}, {"tolerance", 1e-4}};
  const ArmProblem q = parse(j);
  EXPECT_EQ(q.problem.cost.effort, 0.0);
  EXPECT_EQ(q.problem.cost.time, 2.0);
  ASSERT_TRUE(q.problem.free_time);
  EXPECT_EQ(q.problem.free_time->min, 1.0);
  EXPECT_EQ(q.problem.free_time->max, 4.0);
  EXPECT_TRUE(std::isnan(q.problem.final_state(1)));
  EXPECT_EQ(q.problem.final_state(0), 1.0);
  EXPECT_EQ(q.initial_guess.file, "/some/dir/guess.csv");  // relative to the problem file
  EXPECT_EQ(q.solver.algorithm, "AUGLAG");
  EXPECT_EQ(*q.solver.max_iter, 500);
  EXPECT_EQ(q.transcription.method, armopt::optimal_control::Transcription::Method::Trapezoidal);
  EXPECT_EQ(*q.transcription.tolerance, 1e-4);
}

TEST(ProblemFile, ModelPathIsRelativeToTheProblemFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "armopt_problem_file_test";
  std::filesystem::create_directories(dir / "sub");
  json j = valid();
  j["model"] = std::filesystem::relative(source("examples/models/arm3.json"), dir / "sub").string();
  {
    std::ofstream(dir / "sub" / "p.json") << j.dump();
  }
  const ArmProblem p = loadProblem((dir / "sub" / "p.json").string());
  EXPECT_EQ(std::filesystem::path(p.model_source), std::filesystem::path(source("examples/models/arm3.json")).lexically_normal());
  j["model"] = "no_such_model.json";
  {
    std::ofstream(dir / "sub" / "p.json") << j.dump();
  }
  try {
    loadProblem((dir / "sub" / "p.json").string());
    ADD_FAILURE() << "a missing model file was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("model"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

struct BadCase {
  std::string what;                  // the key the message must name
  std::function<void(json&)> edit;  // makes the valid problem bad
};

TEST(ProblemFile, EveryBadKeyIsRefusedNamingIt) {
  const std::vector<BadCase> cases = {
      {"colour", [](json& j) { j["colour"] = "red"; }},
      {"model", [](json& j) { j.erase("model"); }},
      {"model", [](json& j) { j["model"] = 3; }},
      {"model", [](json& j) { j["model"]["links"][0]["density"] = -1; }},
      {"initial_state", [](json& j) { j.erase("initial_state"); }},
      {"initial_state", [](json& j) { j["initial_state"] = {0, 0, 0}; }},
      {"initial_state[2]", [](json& j) { j["initial_state"][2] = "x"; }},
      {"initial_state[1]", [](json& j) { j["initial_state"][1] = nullptr; }},
      {"final_state", [](json& j) { j["final_state"] = 1.0; }},
      {"final_state[4]", [](json& j) { j["final_state"][4] = true; }},
      {"final_state[3]", [](json& j) { j["final_state"][3] = 7.0; }},  // outside bounds.qd[0]
      {"initial_state[5]", [](json& j) { j["initial_state"][5] = -7.0; }},  // outside bounds.qd[2]
      {"duration", [](json& j) { j.erase("duration"); }},
      {"duration", [](json& j) { j["duration"] = -1.0; }},
      {"duration", [](json& j) { j["duration"] = "3"; }},
      {"duration", [](json& j) { j["duration"] = {{"min", 1.0}}; }},
      {"duration", [](json& j) { j["duration"] = {{"min", 3.0}, {"max", 2.0}}; }},
      {"duration.min", [](json& j) { j["duration"] = {{"min", -1.0}, {"max", 2.0}}; }},
      {"duration.guess", [](json& j) { j["duration"] = {{"min", 1.0}, {"max", 2.0}, {"guess", 1.5}}; }},
      {"bounds", [](json& j) { j["bounds"] = {1, 2}; }},
      {"bounds.x", [](json& j) { j["bounds"]["x"] = {{0, 1}}; }},
      {"bounds.u", [](json& j) { j["bounds"]["u"] = {{-1, 1}, {-1, 1}}; }},
      {"bounds.u[1]", [](json& j) { j["bounds"]["u"][1] = {3, -3}; }},
      {"bounds.u[2]", [](json& j) { j["bounds"]["u"][2] = {1, 2, 3}; }},
      {"bounds.q[0][1]", [](json& j) { j["bounds"]["q"] = {{0, "a"}, {-9, 9}, {-9, 9}}; }},
      {"bounds.qd[0]", [](json& j) { j["bounds"]["qd"][0] = 6; }},
      {"bounds.joint_force[1]", [](json& j) { j["bounds"]["joint_force"] = {nullptr, -5, nullptr}; }},
      {"bounds.joint_torque", [](json& j) { j["bounds"]["joint_torque"] = {1, 2}; }},
      {"bounds.joint_torque[0]", [](json& j) { j["bounds"]["joint_torque"] = {"big", nullptr, nullptr}; }},
      {"duration.min", [](json& j) { j["duration"] = {{"min", 0.0}, {"max", 3.0}}; }},
      {"cost", [](json& j) { j["cost"] = 1.0; }},
      {"cost.energy", [](json& j) { j["cost"]["energy"] = 1.0; }},
      {"cost.effort", [](json& j) { j["cost"]["effort"] = -1.0; }},
      {"cost.peak", [](json& j) { j["cost"]["peak"] = "high"; }},
      {"transcription.method", [](json& j) { j["transcription"]["method"] = "euler"; }},
      {"transcription.intervals", [](json& j) { j["transcription"]["intervals"] = 0; }},
      {"transcription.intervals", [](json& j) { j["transcription"]["intervals"] = 2.5; }},
      {"transcription.intervals", [](json& j) { j["transcription"]["intervals"] = 1000000; }},
      {"transcription.intervals", [](json& j) { j["transcription"]["intervals"] = 4001; }},  // docs: 1 .. 4000
      {"initial_state", [](json& j) { j["initial_state"][0] = 1e308; }},                      // |q| <= 1e4 rad
      {"initial_state", [](json& j) { j["initial_state"][3] = std::nextafter(1e3, 2e3); }},   // |qd| <= 1e3 rad/s
      {"final_state", [](json& j) { j["final_state"][1] = std::nextafter(-1e4, -2e4); }},
      {"transcription.tolerance", [](json& j) { j["transcription"]["tolerance"] = 0.0; }},
      {"transcription.order", [](json& j) { j["transcription"]["order"] = 4; }},
      {"solver.name", [](json& j) { j["solver"]["name"] = "snopt"; }},
      {"solver.algorithm", [](json& j) { j["solver"]["algorithm"] = "LD_SLSQP"; }},  // ipopt has none
      {"solver.algorithm", [](json& j) { j["solver"] = {{"name", "nlopt"}, {"algorithm", "GN_ISRES"}}; }},
      {"solver.hessian", [](json& j) { j["solver"]["hessian"] = "bfgs"; }},
      {"solver.hessian", [](json& j) { j["solver"] = {{"name", "nlopt"}, {"hessian", "exact"}}; }},
      {"solver.tol", [](json& j) { j["solver"]["tol"] = -1e-8; }},
      {"solver.max_iter", [](json& j) { j["solver"]["max_iter"] = 0; }},
      {"solver.print_level", [](json& j) { j["solver"]["print_level"] = 5; }},
      {"initial_guess", [](json& j) { j["initial_guess"] = "random"; }},
      {"initial_guess", [](json& j) { j["initial_guess"] = json::object(); }},
      {"initial_guess.path", [](json& j) { j["initial_guess"] = {{"path", "x.csv"}}; }},
      {"initial_guess.file", [](json& j) { j["initial_guess"] = {{"file", 3}}; }},
  };
  EXPECT_NO_THROW(parse(valid()));
  // The limits themselves are accepted (docs/formats.md, Limits).
  json at_limits = valid();
  at_limits.erase("bounds");  // qd = 1e3 is far outside the example's bounds
  at_limits["transcription"]["intervals"] = 4000;
  at_limits["initial_state"][0] = -1e4;
  at_limits["initial_state"][3] = 1e3;
  at_limits["final_state"][1] = 1e4;
  EXPECT_NO_THROW(parse(at_limits));
  for (const BadCase& c : cases) {
    json j = valid();
    c.edit(j);
    try {
      parse(j);
      ADD_FAILURE() << "accepted a bad problem (" << c.what << "): " << j.dump();
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("P.json: " + c.what), std::string::npos) << "expected the key " << c.what << " in: " << msg;
    }
  }
}

TEST(ProblemFile, RefusesAKeyGivenTwice) {
  // nlohmann would keep the last one silently; which one a user meant is a guess.
  const std::filesystem::path f = std::filesystem::temp_directory_path() / "armopt_twice.json";
  std::string text = valid().dump();
  for (const auto& [once, twice, key] :
       {std::tuple{std::string("\"duration\":3.0"), std::string("\"duration\":2.0,\"duration\":3.0"), "duration"},
        std::tuple{std::string("\"effort\":1.0"), std::string("\"effort\":1.0,\"effort\":0.0"), "cost.effort"},
        std::tuple{std::string("\"density\":2700.0"), std::string("\"density\":-5,\"density\":2700.0"),
                   "model.links[0].density"}}) {
    std::string t = text;
    ASSERT_NE(t.find(once), std::string::npos) << once;
    t.replace(t.find(once), once.size(), twice);
    {
      std::ofstream(f) << t;
    }
    try {
      loadProblem(f.string());
      ADD_FAILURE() << "accepted " << key << " twice";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(f.string() + ": " + key + ": duplicate key"), std::string::npos) << msg;
    }
  }
  std::filesystem::remove(f);
}

TEST(ProblemFile, RefusesAFileThatIsNotJson) {
  const std::filesystem::path f = std::filesystem::temp_directory_path() / "armopt_not_json.json";
  {
    std::ofstream(f) << "{ \"model\": ";
  }
  EXPECT_THROW(loadProblem(f.string()), std::invalid_argument);
  std::filesystem::remove(f);
  EXPECT_THROW(loadProblem("/no/such/problem.json"), std::invalid_argument);
}

}  // namespace
