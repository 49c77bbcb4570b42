#include "armopt/app/problem_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace armopt::app {
namespace {

using json = nlohmann::json;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Error messages name the file and the key path ("bounds.u[2]").
class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(source_ + ": " + key + ": " + what);
  }

  void known_keys(const json& obj, const std::string& where, const std::set<std::string>& keys) const {
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!keys.count(it.key())) {
        std::string list;
        for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
        fail(where.empty() ? it.key() : where + "." + it.key(), "unknown key (expected one of: " + list + ")");
      }
  }

  const json& object(const json& j, const std::string& key) const {
    if (!j.is_object()) fail(key, "expected an object, got " + describe(j));
    return j;
  }

  double number(const json& j, const std::string& key) const {
    if (!j.is_number()) fail(key, "expected a number, got " + describe(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(key, "must be finite");
    return v;
  }

  double positive(const json& j, const std::string& key) const {
    const double v = number(j, key);
    if (!(v > 0.0)) fail(key, "must be positive, got " + std::to_string(v));
    return v;
  }

  double nonnegative(const json& j, const std::string& key) const {
    const double v = number(j, key);
    if (!(v >= 0.0)) fail(key, "must be >= 0, got " + std::to_string(v));
    return v;
  }

  int positive_integer(const json& j, const std::string& key) const {
    if (!j.is_number_integer() && !(j.is_number() && std::floor(j.get<double>()) == j.get<double>()))
      fail(key, "expected a positive integer, got " + describe(j));
    const double v = j.get<double>();
    if (!(v >= 1.0) || v > 1e9) fail(key, "expected a positive integer, got " + j.dump());
    return static_cast<int>(v);
  }

  std::string string(const json& j, const std::string& key) const {
    if (!j.is_string()) fail(key, "expected a string, got " + describe(j));
    return j.get<std::string>();
  }

  const json& array(const json& j, const std::string& key, std::size_t size) const {
    if (!j.is_array()) fail(key, "expected a list of " + std::to_string(size) + " entries, got " + describe(j));
    if (j.size() != size)
      fail(key, "expected " + std::to_string(size) + " entries, got " + std::to_string(j.size()));
    return j;
  }

  static std::string describe(const json& j) {
    if (j.is_null()) return "null";
    if (j.is_boolean()) return "a boolean";
    if (j.is_string()) return "the string " + j.dump();
    if (j.is_array()) return "a list";
    if (j.is_object()) return "an object";
    return j.dump();
  }

 private:
  std::string source_;
};

std::string index_key(const std::string& key, std::size_t i) { return key + "[" + std::to_string(i) + "]"; }

// [[lo, hi], ...] per joint into (lower, upper); null joint = unbounded, null side = open.
void parse_box(const Parser& P, const json& j, const std::string& key, int n, Eigen::Ref<Eigen::VectorXd> lower,
               Eigen::Ref<Eigen::VectorXd> upper) {
  P.array(j, key, static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const std::string k = index_key(key, static_cast<std::size_t>(i));
    const json& e = j[static_cast<std::size_t>(i)];
    if (e.is_null()) {
      lower(i) = -kInf;
      upper(i) = kInf;
      continue;
    }
    if (!e.is_array() || e.size() != 2) P.fail(k, "expected [lo, hi] (numbers or null), got " + Parser::describe(e));
    lower(i) = e[0].is_null() ? -kInf : P.number(e[0], k + "[0]");
    upper(i) = e[1].is_null() ? kInf : P.number(e[1], k + "[1]");
    if (!(lower(i) <= upper(i))) P.fail(k, "lower bound exceeds the upper bound");
  }
}

// One positive upper limit per joint, null = none (+inf).
Eigen::VectorXd parse_limits(const Parser& P, const json& j, const std::string& key, int n) {
  P.array(j, key, static_cast<std::size_t>(n));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    const json& e = j[static_cast<std::size_t>(i)];
    v(i) = e.is_null() ? kInf : P.positive(e, index_key(key, static_cast<std::size_t>(i)));
  }
  return v;
}

std::string resolve(const std::string& base_dir, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute() || base_dir.empty()) return p.lexically_normal().string();
  return (std::filesystem::path(base_dir) / p).lexically_normal().string();
}

}  // namespace

bool ArmProblem::has_load_limits() const {
  for (Eigen::Index i = 0; i < joint_force_limit.size(); ++i)
    if (std::isfinite(joint_force_limit(i))) return true;
  for (Eigen::Index i = 0; i < joint_torque_limit.size(); ++i)
    if (std::isfinite(joint_torque_limit(i))) return true;
  return false;
}

ArmProblem problemFromJson(const json& j, const std::string& source, const std::string& base_dir) {
  const Parser P(source);
  if (!j.is_object()) throw std::invalid_argument(source + ": a problem file is a JSON object");
  P.known_keys(j, "", {"model", "initial_state", "final_state", "duration", "bounds", "cost", "transcription",
                       "solver", "initial_guess"});
  for (const char* required : {"model", "initial_state", "duration"})
    if (!j.contains(required)) P.fail(required, "missing (required)");

  ArmProblem ap;
  ap.source = source;

  // ---- model ----
  const json& jm = j["model"];
  if (jm.is_string()) {
    const std::string path = resolve(base_dir, jm.get<std::string>());
    ap.model_source = path;
    try {
      ap.model = dynamics::loadModel(path);
    } catch (const std::exception& e) {
      P.fail("model", e.what());
    }
  } else if (jm.is_object()) {
    ap.model_source = "inline";
    try {
      ap.model = dynamics::modelFromJson(jm, source + ": model");
    } catch (const std::exception& e) {
      P.fail("model", e.what());
    }
  } else {
    P.fail("model", "expected a file name or a model object, got " + Parser::describe(jm));
  }
  const int n = ap.model.nq(), nx = 2 * n;
  optimal_control::Problem& pr = ap.problem;

  // ---- boundary conditions ----
  P.array(j["initial_state"], "initial_state", static_cast<std::size_t>(nx));
  pr.initial_state.resize(nx);
  for (int i = 0; i < nx; ++i)
    pr.initial_state(i) = P.number(j["initial_state"][static_cast<std::size_t>(i)],
                                   index_key("initial_state", static_cast<std::size_t>(i)));
  pr.final_state = Eigen::VectorXd::Constant(nx, kNaN);
  if (j.contains("final_state")) {
    P.array(j["final_state"], "final_state", static_cast<std::size_t>(nx));
    for (int i = 0; i < nx; ++i) {
      const json& e = j["final_state"][static_cast<std::size_t>(i)];
      if (!e.is_null()) pr.final_state(i) = P.number(e, index_key("final_state", static_cast<std::size_t>(i)));
    }
  }

  // ---- duration ----
  const json& jd = j["duration"];
  if (jd.is_object()) {
    P.known_keys(jd, "duration", {"min", "max"});
    if (!jd.contains("min") || !jd.contains("max")) P.fail("duration", "a free final time needs both min and max");
    optimal_control::FreeTime ft;
    ft.min = P.nonnegative(jd["min"], "duration.min");
    ft.max = P.positive(jd["max"], "duration.max");
    if (!(ft.min < ft.max)) P.fail("duration", "min must be below max");
    pr.free_time = ft;
    pr.duration = 0.5 * (ft.min + ft.max);
  } else if (jd.is_number()) {
    pr.duration = P.positive(jd, "duration");
  } else {
    P.fail("duration", "expected a number or {\"min\": .., \"max\": ..}, got " + Parser::describe(jd));
  }

  // ---- bounds ----
  pr.x_lower = Eigen::VectorXd::Constant(nx, -kInf);
  pr.x_upper = Eigen::VectorXd::Constant(nx, kInf);
  pr.u_lower = Eigen::VectorXd::Constant(n, -kInf);
  pr.u_upper = Eigen::VectorXd::Constant(n, kInf);
  ap.joint_force_limit = Eigen::VectorXd::Constant(n, kInf);
  ap.joint_torque_limit = Eigen::VectorXd::Constant(n, kInf);
  if (j.contains("bounds")) {
    const json& jb = P.object(j["bounds"], "bounds");
    P.known_keys(jb, "bounds", {"u", "q", "qd", "joint_force", "joint_torque"});
    if (jb.contains("u")) parse_box(P, jb["u"], "bounds.u", n, pr.u_lower, pr.u_upper);
    if (jb.contains("q")) parse_box(P, jb["q"], "bounds.q", n, pr.x_lower.head(n), pr.x_upper.head(n));
    if (jb.contains("qd")) parse_box(P, jb["qd"], "bounds.qd", n, pr.x_lower.tail(n), pr.x_upper.tail(n));
    if (jb.contains("joint_force")) ap.joint_force_limit = parse_limits(P, jb["joint_force"], "bounds.joint_force", n);
    if (jb.contains("joint_torque"))
      ap.joint_torque_limit = parse_limits(P, jb["joint_torque"], "bounds.joint_torque", n);
  }
  for (int i = 0; i < nx; ++i) {
    const std::string which = i < n ? "bounds.q" : "bounds.qd";
    const std::size_t joint = static_cast<std::size_t>(i < n ? i : i - n);
    if (pr.initial_state(i) < pr.x_lower(i) || pr.initial_state(i) > pr.x_upper(i))
      P.fail(index_key("initial_state", static_cast<std::size_t>(i)),
             "lies outside " + index_key(which, joint));
    const double xf = pr.final_state(i);
    if (!std::isnan(xf) && (xf < pr.x_lower(i) || xf > pr.x_upper(i)))
      P.fail(index_key("final_state", static_cast<std::size_t>(i)), "lies outside " + index_key(which, joint));
  }

  // ---- cost ----
  if (j.contains("cost")) {
    const json& jc = P.object(j["cost"], "cost");
    P.known_keys(jc, "cost", {"effort", "time", "peak"});
    pr.cost.effort = jc.contains("effort") ? P.nonnegative(jc["effort"], "cost.effort") : 0.0;
    pr.cost.time = jc.contains("time") ? P.nonnegative(jc["time"], "cost.time") : 0.0;
    pr.cost.peak = jc.contains("peak") ? P.nonnegative(jc["peak"], "cost.peak") : 0.0;
  } else {
    pr.cost = {1.0, 0.0, 0.0};
  }

  // ---- transcription ----
  if (j.contains("transcription")) {
    const json& jt = P.object(j["transcription"], "transcription");
    P.known_keys(jt, "transcription", {"method", "intervals", "tolerance"});
    if (jt.contains("method")) {
      ap.transcription.method = P.string(jt["method"], "transcription.method");
      if (ap.transcription.method != "trapezoidal" && ap.transcription.method != "hermite-simpson")
        P.fail("transcription.method",
               "expected \"trapezoidal\" or \"hermite-simpson\", got \"" + ap.transcription.method + "\"");
    }
    if (jt.contains("intervals")) {
      ap.transcription.intervals = P.positive_integer(jt["intervals"], "transcription.intervals");
      if (ap.transcription.intervals > 100000)
        P.fail("transcription.intervals", "at most 100000, got " + std::to_string(ap.transcription.intervals));
    }
    if (jt.contains("tolerance")) ap.transcription.tolerance = P.positive(jt["tolerance"], "transcription.tolerance");
  }

  // ---- solver ----
  if (j.contains("solver")) {
    const json& js = P.object(j["solver"], "solver");
    P.known_keys(js, "solver", {"name", "algorithm", "tol", "max_iter", "hessian"});
    SolverSettings& s = ap.solver;
    if (js.contains("name")) {
      s.name = P.string(js["name"], "solver.name");
      if (s.name != "ipopt" && s.name != "nlopt")
        P.fail("solver.name", "expected \"ipopt\" or \"nlopt\", got \"" + s.name + "\"");
    }
    if (js.contains("algorithm")) {
      if (s.name != "nlopt") P.fail("solver.algorithm", "applies to solver \"nlopt\" only");
      s.algorithm = P.string(js["algorithm"], "solver.algorithm");
      if (s.algorithm != "LD_SLSQP" && s.algorithm != "AUGLAG")
        P.fail("solver.algorithm", "expected \"LD_SLSQP\" or \"AUGLAG\", got \"" + s.algorithm + "\"");
    }
    if (js.contains("tol")) s.tol = P.positive(js["tol"], "solver.tol");
    if (js.contains("max_iter")) s.max_iter = P.positive_integer(js["max_iter"], "solver.max_iter");
    if (js.contains("hessian")) {
      if (s.name != "ipopt") P.fail("solver.hessian", "applies to solver \"ipopt\" only");
      s.hessian = P.string(js["hessian"], "solver.hessian");
      if (s.hessian != "exact" && s.hessian != "limited-memory")
        P.fail("solver.hessian", "expected \"exact\" or \"limited-memory\", got \"" + s.hessian + "\"");
    }
  }

  // ---- initial guess ----
  if (j.contains("initial_guess")) {
    const json& jg = j["initial_guess"];
    if (jg.is_string()) {
      if (jg.get<std::string>() != "linear")
        P.fail("initial_guess", "expected \"linear\" or {\"file\": \"traj.csv\"}, got " + jg.dump());
    } else if (jg.is_object()) {
      P.known_keys(jg, "initial_guess", {"file"});
      if (!jg.contains("file")) P.fail("initial_guess", "expected {\"file\": \"traj.csv\"}");
      const std::string f = P.string(jg["file"], "initial_guess.file");
      if (f.empty()) P.fail("initial_guess.file", "is empty");
      ap.initial_guess.file = resolve(base_dir, f);
    } else {
      P.fail("initial_guess", "expected \"linear\" or {\"file\": \"traj.csv\"}, got " + Parser::describe(jg));
    }
  }
  return ap;
}

ArmProblem loadProblem(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open problem file " + path);
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(path + ": not valid JSON: " + e.what());
  }
  return problemFromJson(j, path, std::filesystem::path(path).parent_path().string());
}

}  // namespace armopt::app
