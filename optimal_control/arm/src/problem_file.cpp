#include "armopt/arm_optimal_control/problem_file.hpp"

#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "armopt/core/io.hpp"
#include "armopt/core/json.hpp"
#include "armopt/core/json_reader.hpp"
#include "armopt/dynamics/limits.hpp"

namespace armopt::arm_optimal_control {
namespace {

using json = nlohmann::json;
using core::JsonReader;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// transcription.intervals at most: mesh refinement's own cap (OptimizeOptions::max_intervals).
// The shipped problems use 50-100; 100000 asked Ipopt for minutes per iteration batch.
constexpr int kMaxIntervals = 4000;

std::string indexKey(std::string_view key, int i) { return JsonReader::element(key, static_cast<std::size_t>(i)); }

// [[lo, hi], ...] per joint into (lower, upper); null joint = unbounded, null side = open.
void parseBox(const JsonReader& r, const json& j, const std::string& key, int n, Eigen::Ref<Eigen::VectorXd> lower,
              Eigen::Ref<Eigen::VectorXd> upper) {
  r.array(j, key, static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const std::string k = indexKey(key, i);
    const json& e = j[static_cast<std::size_t>(i)];
    if (e.is_null()) {
      lower(i) = -kInf;
      upper(i) = kInf;
      continue;
    }
    if (!e.is_array() || e.size() != 2) r.fail(k, "expected [lo, hi] (numbers or null), got " + JsonReader::describe(e));
    lower(i) = e[0].is_null() ? -kInf : r.number(e[0], k + "[0]");
    upper(i) = e[1].is_null() ? kInf : r.number(e[1], k + "[1]");
    if (!(lower(i) <= upper(i))) r.fail(k, "lower bound exceeds the upper bound");
  }
}

// One positive upper limit per joint, null = none (+inf).
Eigen::VectorXd parseLimits(const JsonReader& r, const json& j, const std::string& key, int n) {
  r.array(j, key, static_cast<std::size_t>(n));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    const json& e = j[static_cast<std::size_t>(i)];
    v(i) = e.is_null() ? kInf : r.positive(e, indexKey(key, i));
  }
  return v;
}

std::string resolve(const std::string& base_dir, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute() || base_dir.empty()) return p.lexically_normal().string();
  return (std::filesystem::path(base_dir) / p).lexically_normal().string();
}

// A file name (relative to the problem file) or a model object inline.
void parseModel(const JsonReader& r, const json& jm, const std::string& base_dir, ArmProblem& ap) {
  if (jm.is_string()) {
    const std::string path = resolve(base_dir, jm.get<std::string>());
    ap.model_source = path;
    try {
      ap.model = dynamics::loadModel(path);
    } catch (const std::exception& e) {
      r.fail("model", e.what());  // "problem.json: model: arm.json: links[1].density (link 2): ..."
    }
  } else if (jm.is_object()) {
    ap.model_source = "inline";
    // Named "problem.json: model" already: the model's message is not wrapped again.
    ap.model = dynamics::modelFromJson(jm, r.source() + ": model");
  } else {
    r.fail("model", "expected a file name or a model object, got " + JsonReader::describe(jm));
  }
}

void parseBoundaryConditions(const JsonReader& r, const json& j, int n, optimal_control::Problem& pr) {
  const int nx = 2 * n;
  pr.initial_state = r.vector(r.required(j, "", "initial_state"), "initial_state", static_cast<std::size_t>(nx));
  pr.final_state = Eigen::VectorXd::Constant(nx, kNaN);
  if (j.contains("final_state")) {
    r.array(j["final_state"], "final_state", static_cast<std::size_t>(nx));
    for (int i = 0; i < nx; ++i) {
      const json& e = j["final_state"][static_cast<std::size_t>(i)];
      if (!e.is_null()) pr.final_state(i) = r.number(e, indexKey("final_state", i));
    }
  }
  // Free (NaN) final entries are not values: only the given ones are checked.
  const Eigen::VectorXd given_final = pr.final_state.unaryExpr([](double v) { return std::isnan(v) ? 0.0 : v; });
  for (const auto& [key, x] : {std::pair<const char*, const Eigen::VectorXd*>{"initial_state", &pr.initial_state},
                              std::pair<const char*, const Eigen::VectorXd*>{"final_state", &given_final}})
    if (const std::string what = dynamics::stateMagnitudeProblem(*x, n); !what.empty()) r.fail(key, what);
}

void parseDuration(const JsonReader& r, const json& jd, optimal_control::Problem& pr) {
  if (jd.is_object()) {
    r.knownKeys(jd, "duration", {"min", "max"});
    if (!jd.contains("min") || !jd.contains("max")) r.fail("duration", "a free final time needs both min and max");
    optimal_control::FreeTime ft;
    ft.min = r.positive(jd["min"], "duration.min");  // > 0: at min = 0 the defect scaling 1/h would blow up
    ft.max = r.positive(jd["max"], "duration.max");
    if (!(ft.min < ft.max)) r.fail("duration", "min must be below max");
    pr.free_time = ft;
    pr.duration = 0.5 * (ft.min + ft.max);
  } else if (jd.is_number()) {
    pr.duration = r.positive(jd, "duration");
  } else {
    r.fail("duration", "expected a number or {\"min\": .., \"max\": ..}, got " + JsonReader::describe(jd));
  }
}

// Bounds default to none; the boundary conditions must lie inside the state bounds.
void parseBounds(const JsonReader& r, const json& j, int n, ArmProblem& ap) {
  const int nx = 2 * n;
  optimal_control::Problem& pr = ap.problem;
  pr.x_lower = Eigen::VectorXd::Constant(nx, -kInf);
  pr.x_upper = Eigen::VectorXd::Constant(nx, kInf);
  pr.u_lower = Eigen::VectorXd::Constant(n, -kInf);
  pr.u_upper = Eigen::VectorXd::Constant(n, kInf);
  ap.joint_force_limit = Eigen::VectorXd::Constant(n, kInf);
  ap.joint_torque_limit = Eigen::VectorXd::Constant(n, kInf);
  if (j.contains("bounds")) {
    const json& jb = j["bounds"];
    r.knownKeys(jb, "bounds", {"u", "q", "qd", "joint_force", "joint_torque"});
    if (jb.contains("u")) parseBox(r, jb["u"], "bounds.u", n, pr.u_lower, pr.u_upper);
    if (jb.contains("q")) parseBox(r, jb["q"], "bounds.q", n, pr.x_lower.head(n), pr.x_upper.head(n));
    if (jb.contains("qd")) parseBox(r, jb["qd"], "bounds.qd", n, pr.x_lower.tail(n), pr.x_upper.tail(n));
    if (jb.contains("joint_force")) ap.joint_force_limit = parseLimits(r, jb["joint_force"], "bounds.joint_force", n);
    if (jb.contains("joint_torque"))
      ap.joint_torque_limit = parseLimits(r, jb["joint_torque"], "bounds.joint_torque", n);
  }
  for (int i = 0; i < nx; ++i) {
    const std::string which = indexKey(i < n ? "bounds.q" : "bounds.qd", i < n ? i : i - n);
    if (pr.initial_state(i) < pr.x_lower(i) || pr.initial_state(i) > pr.x_upper(i))
      r.fail(indexKey("initial_state", i), "lies outside " + which);
    const double xf = pr.final_state(i);
    if (!std::isnan(xf) && (xf < pr.x_lower(i) || xf > pr.x_upper(i)))
      r.fail(indexKey("final_state", i), "lies outside " + which);
  }
}

void parseCost(const JsonReader& r, const json& j, optimal_control::Problem& pr) {
  if (!j.contains("cost")) {
    pr.cost = {1.0, 0.0, 0.0};
    return;
  }
  const json& jc = j["cost"];
  r.knownKeys(jc, "cost", {"effort", "time", "peak"});
  pr.cost.effort = jc.contains("effort") ? r.nonNegative(jc["effort"], "cost.effort") : 0.0;
  pr.cost.time = jc.contains("time") ? r.nonNegative(jc["time"], "cost.time") : 0.0;
  pr.cost.peak = jc.contains("peak") ? r.nonNegative(jc["peak"], "cost.peak") : 0.0;
}

void parseTranscription(const JsonReader& r, const json& jt, TranscriptionSettings& t) {
  r.knownKeys(jt, "transcription", {"method", "intervals", "tolerance"});
  if (jt.contains("method")) {
    const std::string method = r.string(jt["method"], "transcription.method");
    try {
      t.method = optimal_control::Transcription::methodFromName(method);
    } catch (const std::invalid_argument&) {
      r.fail("transcription.method",
             "expected \"trapezoidal\" or \"hermite-simpson\", got " + JsonReader::describe(jt["method"]));
    }
  }
  if (jt.contains("intervals")) t.intervals = r.positiveInteger(jt["intervals"], "transcription.intervals", kMaxIntervals);
  if (jt.contains("tolerance")) t.tolerance = r.positive(jt["tolerance"], "transcription.tolerance");
}

void parseSolver(const JsonReader& r, const json& js, SolverSettings& s) {
  r.knownKeys(js, "solver", {"name", "algorithm", "tol", "max_iter", "hessian"});
  if (js.contains("name")) {
    const std::string name = r.string(js["name"], "solver.name");
    try {
      s.name = solverFromName(name);
    } catch (const std::invalid_argument&) {
      r.fail("solver.name", "expected \"ipopt\" or \"nlopt\", got " + JsonReader::describe(js["name"]));
    }
  }
  if (js.contains("algorithm")) {
    if (s.name != Solver::Nlopt) r.fail("solver.algorithm", "applies to solver \"nlopt\" only");
    s.algorithm = r.string(js["algorithm"], "solver.algorithm");
    if (s.algorithm != "LD_SLSQP" && s.algorithm != "AUGLAG")
      r.fail("solver.algorithm", "expected \"LD_SLSQP\" or \"AUGLAG\", got " + JsonReader::describe(js["algorithm"]));
  }
  if (js.contains("tol")) s.tol = r.positive(js["tol"], "solver.tol");
  if (js.contains("max_iter")) s.max_iter = r.positiveInteger(js["max_iter"], "solver.max_iter");
  if (js.contains("hessian")) {
    if (s.name != Solver::Ipopt) r.fail("solver.hessian", "applies to solver \"ipopt\" only");
    const std::string hessian = r.string(js["hessian"], "solver.hessian");
    try {
      s.hessian = optimal_control::hessianModeFromName(hessian);
    } catch (const std::invalid_argument&) {
      r.fail("solver.hessian", "expected \"exact\" or \"limited-memory\", got " + JsonReader::describe(js["hessian"]));
    }
  }
}

void parseInitialGuess(const JsonReader& r, const json& jg, const std::string& base_dir, InitialGuessSettings& g) {
  if (jg.is_string()) {
    if (jg.get<std::string>() != "linear")
      r.fail("initial_guess", "expected \"linear\" or {\"file\": \"traj.csv\"}, got " + JsonReader::describe(jg));
  } else if (jg.is_object()) {
    r.knownKeys(jg, "initial_guess", {"file"});
    if (!jg.contains("file")) r.fail("initial_guess", "expected {\"file\": \"traj.csv\"}");
    const std::string f = r.string(jg["file"], "initial_guess.file");
    if (f.empty()) r.fail("initial_guess.file", "is empty");
    g.file = resolve(base_dir, f);
  } else {
    r.fail("initial_guess", "expected \"linear\" or {\"file\": \"traj.csv\"}, got " + JsonReader::describe(jg));
  }
}

// Writing (problemToJson): the reader's keys and conventions, the other way round.

[[noreturn]] void refuse(const std::string& key, const std::string& what) {
  throw std::invalid_argument("problemToJson: " + key + ": " + what);
}

// A value the format holds as a number.
json finite(double v, const std::string& key) {
  if (!std::isfinite(v)) refuse(key, "is " + core::formatNumber(v) + "; a problem file holds a finite number here");
  return core::jsonNumber(v);
}

// One side of a bound: its infinity (`open`) is null.
json side(double v, double open, const std::string& key) { return v == open ? json(nullptr) : finite(v, key); }

json writeBox(const Eigen::Ref<const Eigen::VectorXd>& lower, const Eigen::Ref<const Eigen::VectorXd>& upper,
              const std::string& key) {
  json a = json::array();
  for (Eigen::Index i = 0; i < lower.size(); ++i) {
    const std::string k = indexKey(key, static_cast<int>(i));
    if (lower(i) == -kInf && upper(i) == kInf)
      a.push_back(nullptr);
    else
      a.push_back(json::array({side(lower(i), -kInf, k + "[0]"), side(upper(i), kInf, k + "[1]")}));
  }
  return a;
}

json writeLimits(const Eigen::VectorXd& v, const std::string& key) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(side(v(i), kInf, indexKey(key, static_cast<int>(i))));
  return a;
}

void requireSize(const Eigen::VectorXd& v, Eigen::Index size, const std::string& key) {
  if (v.size() != size)
    refuse(key, std::to_string(v.size()) + " entries; the model's joints need " + std::to_string(size));
}

// A stored path (resolved when read: absolute, or relative to the current directory) relative to
// base_dir, so that resolve(base_dir, result) names the same file. Where no relative path exists
// (one absolute, the other not; a base_dir climbing above the path) the absolute path.
std::string writePath(const std::string& path, const std::string& base_dir) {
  namespace fs = std::filesystem;
  if (base_dir.empty()) return path;
  const fs::path p = fs::path(path).lexically_normal(), base = fs::path(base_dir).lexically_normal();
  if (p.is_absolute() != base.is_absolute()) return fs::absolute(p).lexically_normal().string();
  const fs::path rel = p.lexically_relative(base);
  return rel.empty() ? fs::absolute(p).lexically_normal().string() : rel.string();
}

json writeDuration(const optimal_control::Problem& pr) {
  if (!pr.free_time) return finite(pr.duration, "duration");
  if (!std::isnan(pr.free_time->guess))
    refuse("duration", "a free final time's guess (" + core::formatNumber(pr.free_time->guess) +
                           " s) has no key in a problem file; leave it NaN (the midpoint of [min, max])");
  return {{"min", finite(pr.free_time->min, "duration.min")}, {"max", finite(pr.free_time->max, "duration.max")}};
}

json writeBounds(const ArmProblem& ap, int n) {
  const optimal_control::Problem& pr = ap.problem;
  json jb = json::object();
  if (pr.u_lower.size() || pr.u_upper.size()) {
    requireSize(pr.u_lower, n, "bounds.u (lower)");
    requireSize(pr.u_upper, n, "bounds.u (upper)");
    jb["u"] = writeBox(pr.u_lower, pr.u_upper, "bounds.u");
  }
  if (pr.x_lower.size() || pr.x_upper.size()) {
    requireSize(pr.x_lower, 2 * n, "bounds.q, bounds.qd (lower)");
    requireSize(pr.x_upper, 2 * n, "bounds.q, bounds.qd (upper)");
    jb["q"] = writeBox(pr.x_lower.head(n), pr.x_upper.head(n), "bounds.q");
    jb["qd"] = writeBox(pr.x_lower.tail(n), pr.x_upper.tail(n), "bounds.qd");
  }
  if (ap.joint_force_limit.size()) {
    requireSize(ap.joint_force_limit, n, "bounds.joint_force");
    jb["joint_force"] = writeLimits(ap.joint_force_limit, "bounds.joint_force");
  }
  if (ap.joint_torque_limit.size()) {
    requireSize(ap.joint_torque_limit, n, "bounds.joint_torque");
    jb["joint_torque"] = writeLimits(ap.joint_torque_limit, "bounds.joint_torque");
  }
  return jb;
}

// The settings of the other solver (nlopt's algorithm for ipopt, ipopt's hessian for nlopt) are not
// written: the reader refuses them there, and neither solver reads them.
json writeSolver(const SolverSettings& s) {
  json js = {{"name", std::string(solverName(s.name))}};
  if (s.name == Solver::Nlopt) js["algorithm"] = s.algorithm;
  if (s.tol) js["tol"] = finite(*s.tol, "solver.tol");
  if (s.max_iter) js["max_iter"] = *s.max_iter;
  if (s.name == Solver::Ipopt) {
    if (s.hessian == optimal_control::HessianMode::GaussNewton)
      refuse("solver.hessian", "gauss-newton (an MPC setting) has no problem-file spelling; use exact or limited-memory");
    js["hessian"] = std::string(optimal_control::hessianModeName(s.hessian));
  }
  return js;
}

}  // namespace

json problemToJson(const ArmProblem& ap, const ProblemJsonOptions& options) {
  const int n = ap.joints();
  const optimal_control::Problem& pr = ap.problem;
  json j;
  const bool inline_model = options.inline_model || ap.model_source.empty() || ap.model_source == "inline";
  j["model"] = inline_model ? dynamics::modelToJson(ap.model) : json(writePath(ap.model_source, options.base_dir));
  requireSize(pr.initial_state, 2 * n, "initial_state");
  json x0 = json::array(), xf = json::array();
  for (int i = 0; i < 2 * n; ++i) x0.push_back(finite(pr.initial_state(i), indexKey("initial_state", i)));
  j["initial_state"] = x0;
  if (pr.final_state.size()) requireSize(pr.final_state, 2 * n, "final_state");
  for (int i = 0; i < 2 * n; ++i) {
    const double v = pr.final_state.size() ? pr.final_state(i) : kNaN;
    xf.push_back(std::isnan(v) ? json(nullptr) : finite(v, indexKey("final_state", i)));
  }
  j["final_state"] = xf;
  j["duration"] = writeDuration(pr);
  j["bounds"] = writeBounds(ap, n);
  j["cost"] = {{"effort", finite(pr.cost.effort, "cost.effort")},
               {"time", finite(pr.cost.time, "cost.time")},
               {"peak", finite(pr.cost.peak, "cost.peak")}};
  json jt = {{"method", std::string(optimal_control::Transcription::methodName(ap.transcription.method))},
             {"intervals", ap.transcription.intervals}};
  if (ap.transcription.tolerance) jt["tolerance"] = finite(*ap.transcription.tolerance, "transcription.tolerance");
  j["transcription"] = jt;
  j["solver"] = writeSolver(ap.solver);
  j["initial_guess"] = ap.initial_guess.linear() ? json("linear")
                                                 : json{{"file", writePath(ap.initial_guess.file, options.base_dir)}};
  return j;
}

void saveProblem(const ArmProblem& problem, const std::string& path) {
  ProblemJsonOptions o;
  o.base_dir = std::filesystem::path(path).parent_path().string();
  core::writeFileAtomically(path, problemToJson(problem, o).dump(2) + "\n");
}

bool ArmProblem::hasLoadLimits() const {
  for (Eigen::Index i = 0; i < joint_force_limit.size(); ++i)
    if (std::isfinite(joint_force_limit(i))) return true;
  for (Eigen::Index i = 0; i < joint_torque_limit.size(); ++i)
    if (std::isfinite(joint_torque_limit(i))) return true;
  return false;
}

ArmProblem problemFromJson(const json& j, const std::string& source, const std::string& base_dir) {
  const JsonReader r(source);
  r.knownKeys(j, "", {"model", "initial_state", "final_state", "duration", "bounds", "cost", "transcription", "solver",
                      "initial_guess"});
  for (const char* name : {"model", "initial_state", "duration"}) r.required(j, "", name);
  ArmProblem ap;
  ap.source = source;
  parseModel(r, j["model"], base_dir, ap);
  const int n = ap.model.nq();
  parseBoundaryConditions(r, j, n, ap.problem);
  parseDuration(r, j["duration"], ap.problem);
  parseBounds(r, j, n, ap);
  parseCost(r, j, ap.problem);
  if (j.contains("transcription")) parseTranscription(r, j["transcription"], ap.transcription);
  if (j.contains("solver")) parseSolver(r, j["solver"], ap.solver);
  if (j.contains("initial_guess")) parseInitialGuess(r, j["initial_guess"], base_dir, ap.initial_guess);
  return ap;
}

ArmProblem loadProblem(const std::string& path) {
  return problemFromJson(core::readJsonFile(path), path, std::filesystem::path(path).parent_path().string());
}

std::string_view solverName(Solver solver) { return solver == Solver::Ipopt ? "ipopt" : "nlopt"; }

Solver solverFromName(std::string_view name) {
  if (name == "ipopt") return Solver::Ipopt;
  if (name == "nlopt") return Solver::Nlopt;
  throw std::invalid_argument("unknown solver \"" + std::string(name) + "\": expected \"ipopt\" or \"nlopt\"");
}

}  // namespace armopt::arm_optimal_control
