// Problem files of `armopt optimize` (docs/formats.md, "Problem file"): the examples load with the values
// they say, defaults and relative paths behave as documented, and every bad key or value is refused
// with a message naming the key.
#include <bit>
#include <cmath>
#include <cstdint>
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
using armopt::arm_optimal_control::problemToJson;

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

// Round trips (problemToJson): every field equal bit for bit (-0.0 is not 0.0; NaN is NaN).
bool sameBits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

void expectSameBits(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::MatrixXd>& b,
                    const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    EXPECT_TRUE(sameBits(a.data()[i], b.data()[i])) << what << "[" << i << "]: " << a.data()[i] << " vs " << b.data()[i];
}

void expectSameModel(const armopt::dynamics::Model& a, const armopt::dynamics::Model& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_TRUE(sameBits(a.gravity, b.gravity));
  ASSERT_EQ(a.friction.size(), b.friction.size());
  for (std::size_t k = 0; k < a.friction.size(); ++k) EXPECT_TRUE(sameBits(a.friction[k], b.friction[k])) << k;
  ASSERT_EQ(a.links.size(), b.links.size());
  for (std::size_t i = 0; i < a.links.size(); ++i) {
    const auto &la = a.links[i], &lb = b.links[i];
    const std::string l = "links[" + std::to_string(i) + "].";
    EXPECT_TRUE(sameBits(la.density, lb.density)) << l << "density";
    expectSameBits(la.size, lb.size, l + "size");
    expectSameBits(la.axis, lb.axis, l + "axis");
    expectSameBits(la.a, lb.a, l + "a");
    expectSameBits(la.b, lb.b, l + "b");
    expectSameBits(la.pin, lb.pin, l + "pin");
    EXPECT_EQ(la.pin_given, lb.pin_given) << l;
  }
}

// Every field of ArmProblem (model_source too unless told).
void expectSameProblem(const ArmProblem& a, const ArmProblem& b, bool same_model_source = true) {
  EXPECT_EQ(a.source, b.source);
  if (same_model_source) {
    EXPECT_EQ(a.model_source, b.model_source);
  }
  expectSameModel(a.model, b.model);
  const auto &pa = a.problem, &pb = b.problem;
  expectSameBits(pa.initial_state, pb.initial_state, "initial_state");
  expectSameBits(pa.final_state, pb.final_state, "final_state");
  EXPECT_TRUE(sameBits(pa.duration, pb.duration));
  ASSERT_EQ(pa.free_time.has_value(), pb.free_time.has_value());
  if (pa.free_time) {
    EXPECT_TRUE(sameBits(pa.free_time->min, pb.free_time->min));
    EXPECT_TRUE(sameBits(pa.free_time->max, pb.free_time->max));
    EXPECT_TRUE(sameBits(pa.free_time->guess, pb.free_time->guess));
  }
  expectSameBits(pa.x_lower, pb.x_lower, "x_lower");
  expectSameBits(pa.x_upper, pb.x_upper, "x_upper");
  expectSameBits(pa.u_lower, pb.u_lower, "u_lower");
  expectSameBits(pa.u_upper, pb.u_upper, "u_upper");
  EXPECT_TRUE(sameBits(pa.cost.effort, pb.cost.effort));
  EXPECT_TRUE(sameBits(pa.cost.time, pb.cost.time));
  EXPECT_TRUE(sameBits(pa.cost.peak, pb.cost.peak));
  expectSameBits(a.joint_force_limit, b.joint_force_limit, "joint_force_limit");
  expectSameBits(a.joint_torque_limit, b.joint_torque_limit, "joint_torque_limit");
  EXPECT_EQ(a.transcription.method, b.transcription.method);
  EXPECT_EQ(a.transcription.intervals, b.transcription.intervals);
  ASSERT_EQ(a.transcription.tolerance.has_value(), b.transcription.tolerance.has_value());
  if (a.transcription.tolerance) {
    EXPECT_TRUE(sameBits(*a.transcription.tolerance, *b.transcription.tolerance));
  }
  EXPECT_EQ(a.solver.name, b.solver.name);
  EXPECT_EQ(a.solver.algorithm, b.solver.algorithm);
  ASSERT_EQ(a.solver.tol.has_value(), b.solver.tol.has_value());
  if (a.solver.tol) {
    EXPECT_TRUE(sameBits(*a.solver.tol, *b.solver.tol));
  }
  EXPECT_EQ(a.solver.max_iter, b.solver.max_iter);
  EXPECT_EQ(a.solver.hessian, b.solver.hessian);
  EXPECT_EQ(a.initial_guess.file, b.initial_guess.file);
}

TEST(ProblemFile, ShippedProblemsRoundTripThroughTheWriter) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "armopt_problem_writer_test";
  std::filesystem::create_directories(dir / "sub");
  for (const char* name : {"swing_up", "min_torque", "swing_up_peak", "swing_up_min_time", "swing_up_load_limit"}) {
    SCOPED_TRACE(name);
    const ArmProblem p = loadProblem(kProblems + "/" + name + ".json");
    // By path, relative to the directory it is read against: the file's own spelling.
    const json j = problemToJson(p, {kProblems});
    EXPECT_EQ(j["model"], "../models/arm3.json");
    expectSameProblem(problemFromJson(j, p.source, kProblems), p);
    // Read against the directory the problem holds its paths for (none: as stored).
    expectSameProblem(problemFromJson(problemToJson(p), p.source, ""), p);
    // Inline: the same model, no file named.
    const json k = problemToJson(p, {"", true});
    ASSERT_TRUE(k["model"].is_object());
    const ArmProblem q = problemFromJson(k, p.source, "/elsewhere");
    EXPECT_EQ(q.model_source, "inline");
    expectSameProblem(q, p, false);
    // saveProblem into another directory: the model path is rewritten relative to it.
    const std::string out = (dir / "sub" / (std::string(name) + ".json")).string();
    armopt::arm_optimal_control::saveProblem(p, out);
    ArmProblem r = loadProblem(out);
    EXPECT_EQ(r.source, out);
    r.source = p.source;
    expectSameProblem(r, p);
  }
  std::filesystem::remove_all(dir);
}

// Every optional key given, the model inline with a pin and per-joint friction, and numbers whose
// shortest decimal form is long or unusual (0.1 + 0.2, 1/3, a subnormal, the largest double, -0.0).
json unusualProblem() {
  json j = valid();
  j["model"]["friction"] = {0.1 + 0.2, 1.0 / 3.0, 0.0};
  j["model"]["links"][1]["pin"] = {0.2, 0.0, 0.5};
  j["model"]["links"][2]["density"] = std::nextafter(2700.0, 3000.0);
  j["initial_state"] = {-0.0, -1.5707963267948966, 1e-300, 0.1, -2.0 / 3.0, 5e-324};
  j["final_state"] = {1.5707963267948966, nullptr, std::nextafter(0.5, 1.0), nullptr, 0.0, nullptr};
  j["duration"] = {{"min", 0.30000000000000004}, {"max", 6.02214076e23}};
  j["bounds"] = {{"u", {{-20.000000000000004, 20}, nullptr, {nullptr, 8}}},
                 {"q", {{-10, nullptr}, nullptr, {-1.7976931348623157e308, 1.7976931348623157e308}}},
                 {"qd", {{-6, 6}, {-6.5, 6.25}, nullptr}},
                 {"joint_force", {nullptr, 5e-324, 1e300}},
                 {"joint_torque", {7.123456789012345, nullptr, nullptr}}};
  j["cost"] = {{"effort", 1e-300}, {"time", 1.0 / 3.0}, {"peak", 0.0}};
  j["transcription"] = {{"method", "trapezoidal"}, {"intervals", 4000}, {"tolerance", 2.2250738585072014e-308}};
  j["solver"] = {{"name", "nlopt"}, {"algorithm", "AUGLAG"}, {"tol", 1e-13}, {"max_iter", 1000000000}};
  j["initial_guess"] = {{"file", "../guesses/g.csv"}};
  return j;
}

TEST(ProblemFile, AnUnusualProblemRoundTripsBitForBit) {
  json ipopt = unusualProblem();
  ipopt["solver"] = {{"name", "ipopt"}, {"hessian", "limited-memory"}, {"tol", 0.1}};
  ipopt["transcription"] = {{"method", "hermite-simpson"}, {"intervals", 1}};
  ipopt["duration"] = 1e-3;
  for (const json& given : {unusualProblem(), ipopt}) {
    const ArmProblem p = parse(given);
    const json j = problemToJson(p, {"/some/dir"});
    const ArmProblem q = parse(j);
    expectSameProblem(q, p);
    EXPECT_EQ(problemToJson(q, {"/some/dir"}), j);  // the written form is a fixed point
    EXPECT_EQ(j["model"], given["model"]);          // inline stays inline, numbers as given
    EXPECT_EQ(j["initial_state"], given["initial_state"]);
    EXPECT_EQ(j["final_state"], given["final_state"]);
    EXPECT_EQ(j["bounds"]["u"], given["bounds"]["u"]);
    EXPECT_EQ(j["bounds"]["q"], given["bounds"]["q"]);
    EXPECT_EQ(j["bounds"]["joint_force"], given["bounds"]["joint_force"]);
    EXPECT_EQ(j["initial_guess"], given["initial_guess"]);
    // From the text, as a file carries it.
    expectSameProblem(problemFromJson(json::parse(j.dump(2)), "P.json", "/some/dir"), p);
  }
  const ArmProblem p = parse(unusualProblem());
  EXPECT_TRUE(std::signbit(p.problem.initial_state(0)));
  EXPECT_EQ(p.problem.initial_state(5), 5e-324);
  EXPECT_EQ(p.initial_guess.file, "/some/guesses/g.csv");
}

TEST(ProblemFile, TheWriterRefusesWhatTheFormatCannotSay) {
  const auto refused = [](const ArmProblem& p, const std::string& key) {
    try {
      problemToJson(p);
      ADD_FAILURE() << "wrote a problem the format cannot state (" << key << ")";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("problemToJson: " + key + ":"), std::string::npos) << e.what();
    }
  };
  json free = valid();
  free["duration"] = {{"min", 1.0}, {"max", 4.0}};
  ArmProblem p = parse(free);
  p.problem.free_time->guess = 2.0;
  refused(p, "duration");
  p = parse(valid());
  p.solver.hessian = armopt::optimal_control::HessianMode::GaussNewton;
  refused(p, "solver.hessian");
  p = parse(valid());
  p.problem.u_lower(1) = std::numeric_limits<double>::quiet_NaN();
  refused(p, "bounds.u[1][0]");
  p = parse(valid());
  p.problem.u_upper(2) = -std::numeric_limits<double>::infinity();
  refused(p, "bounds.u[2][1]");
  p = parse(valid());
  p.problem.final_state(3) = std::numeric_limits<double>::infinity();
  refused(p, "final_state[3]");
  p = parse(valid());
  p.joint_torque_limit.resize(2);
  refused(p, "bounds.joint_torque");
}

}  // namespace
