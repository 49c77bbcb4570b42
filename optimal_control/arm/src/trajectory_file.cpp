#include "armopt/arm_optimal_control/trajectory_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/core/json.hpp"
#include "armopt/core/json_reader.hpp"

namespace armopt::arm_optimal_control {

void writeTrajectory(const std::string& path, const oc::Trajectory& tr, int n) {
  const Eigen::Index K = tr.t.size();
  if (tr.x.rows() != 2 * n || tr.u.rows() != n || tr.x.cols() != K || tr.u.cols() != K)
    throw std::invalid_argument("writeTrajectory: sizes do not match " + std::to_string(n) + " joints");
  core::JointLog log;
  log.t = tr.t;
  log.q = tr.x.topRows(n).transpose();
  log.qd = tr.x.bottomRows(n).transpose();
  log.u = tr.u.transpose();
  core::Table table = log.toTable(path);
  Eigen::VectorXd node = Eigen::VectorXd::Zero(K);
  for (Eigen::Index j = 0; j < K && j < static_cast<Eigen::Index>(tr.node.size()); ++j)
    node(j) = tr.node[static_cast<std::size_t>(j)];
  core::appendColumn(table, "node", node);
  core::writeCsv(path, table);
}

oc::Trajectory readTrajectory(const std::string& path, int n, const core::CsvOptions& options) {
  const core::Table table = core::readCsv(path, options);
  const core::JointLog log = core::JointLog::fromTable(table, n, core::JointLog::Velocities::Required, "trajectory");
  oc::Trajectory tr;
  tr.t = log.t;
  tr.x.resize(2 * n, log.samples());
  tr.x.topRows(n) = log.q.transpose();
  tr.x.bottomRows(n) = log.qd.transpose();
  tr.u = log.u.transpose();
  if (table.has("node")) {
    const Eigen::VectorXd node = table.column("node");
    for (Eigen::Index j = 0; j < node.size(); ++j) {
      if (node(j) != 0.0 && node(j) != 1.0)
        throw std::invalid_argument(path + ":" + std::to_string(table.lineOf(static_cast<int>(j))) +
                                    ": node must be 0 (knot) or 1 (midpoint), got " + core::formatNumber(node(j)));
      tr.node.push_back(static_cast<int>(node(j)));
    }
  }
  return tr;
}

Eigen::VectorXd interpolateJointAngles(const oc::Trajectory& d, double t) {
  const Eigen::Index rows = d.t.size(), n = d.u.rows();
  if (rows < 1 || d.x.rows() != 2 * n) throw std::invalid_argument("interpolateJointAngles: not an arm trajectory");
  const Eigen::Index last = rows - 1;
  if (t <= d.t[0]) return d.x.col(0).head(n);
  if (t >= d.t[last]) return d.x.col(last).head(n);
  // The row interval holding t: the first row time above t, minus one.
  const Eigen::Index r = (std::upper_bound(d.t.data(), d.t.data() + rows, t) - d.t.data()) - 1;
  const double h = d.t[r + 1] - d.t[r];
  const double s = (t - d.t[r]) / h;
  const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
  const double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
  return h00 * d.x.col(r).head(n) + h10 * h * d.x.col(r).tail(n) + h01 * d.x.col(r + 1).head(n) +
         h11 * h * d.x.col(r + 1).tail(n);
}

std::string dualsPathFor(const std::string& trajectory_path) {
  std::filesystem::path p(trajectory_path);
  if (p.extension() == ".csv") p.replace_extension();
  return p.string() + ".duals.json";
}

void writeDuals(const std::string& path, oc::Transcription::Method method, const std::vector<double>& mesh,
                const oc::Result& r) {
  using json = nlohmann::json;
  const Eigen::Index n = r.z.size();
  if (r.lambda.size() != r.constraints || r.z_lower.size() != n || r.z_upper.size() != n)
    throw std::invalid_argument("writeDuals: the result has no multipliers (only Ipopt gives them)");
  json j;
  j["format"] = "armopt duals 1";
  j["method"] = oc::Transcription::methodName(method);
  j["intervals"] = mesh.size();
  j["mesh"] = mesh;
  j["duration"] = r.duration;
  j["variables"] = r.variables;
  j["constraints"] = r.constraints;
  j["success"] = r.success;
  j["status"] = r.status;
  j["barrier"] = core::jsonNumber(r.barrier);
  j["z"] = core::jsonArray(r.z);
  j["lambda"] = core::jsonArray(r.lambda);
  j["z_lower"] = core::jsonArray(r.z_lower);
  j["z_upper"] = core::jsonArray(r.z_upper);
  // nlohmann writes the shortest representation that reads back to the same double.
  core::writeFileAtomically(path, j.dump() + "\n");
}

namespace {

SavedDuals dualsFromJson(const nlohmann::json& j, const std::string& path) {
  using json = nlohmann::json;
  const core::JsonReader r(path);
  r.object(j, "");
  if (r.string(r.required(j, "", "format"), "format") != "armopt duals 1")
    r.fail("format", "expected \"armopt duals 1\", got " + core::JsonReader::describe(j["format"]));
  SavedDuals s;
  s.source = path;
  const std::string method = r.string(r.required(j, "", "method"), "method");
  try {
    s.method = oc::Transcription::methodFromName(method);
  } catch (const std::invalid_argument&) {
    r.fail("method", "expected \"trapezoidal\" or \"hermite-simpson\", got " + core::JsonReader::describe(j["method"]));
  }
  constexpr long long kMaxSize = std::numeric_limits<int>::max();
  s.variables = static_cast<int>(r.integer(r.required(j, "", "variables"), "variables", 0, kMaxSize));
  s.constraints = static_cast<int>(r.integer(r.required(j, "", "constraints"), "constraints", 0, kMaxSize));
  s.success = r.boolean(r.required(j, "", "success"), "success");
  const json& mesh = r.array(r.required(j, "", "mesh"), "mesh");
  if (mesh.empty()) r.fail("mesh", "expected a non-empty list of interval fractions");
  for (std::size_t i = 0; i < mesh.size(); ++i) s.mesh.push_back(r.positive(mesh[i], core::JsonReader::element("mesh", i)));
  const auto size = [](int k) { return static_cast<std::size_t>(k); };
  s.z = r.vector(r.required(j, "", "z"), "z", size(s.variables));
  s.duals.lambda = r.vector(r.required(j, "", "lambda"), "lambda", size(s.constraints));
  s.duals.z_lower = r.vector(r.required(j, "", "z_lower"), "z_lower", size(s.variables));
  s.duals.z_upper = r.vector(r.required(j, "", "z_upper"), "z_upper", size(s.variables));
  // Ipopt's convention: bound multipliers are >= 0.
  for (const char* key : {"z_lower", "z_upper"})
    for (std::size_t i = 0; i < size(s.variables); ++i) r.nonNegative(j[key][i], core::JsonReader::element(key, i));
  const json& mu = r.required(j, "", "barrier");
  if (!mu.is_null() && !mu.is_number()) r.fail("barrier", "expected a number or null, got " + core::JsonReader::describe(mu));
  if (!mu.is_null()) s.duals.barrier = r.number(mu, "barrier");
  return s;
}

}  // namespace

SavedDuals readDuals(const std::string& path) {
  try {
    return dualsFromJson(core::readJsonFile(path), path);
  } catch (const std::invalid_argument& e) {
    // The way out, for a file that only speeds up a solve.
    throw std::invalid_argument(std::string(e.what()) +
                                " (delete it to warm start from the trajectory's primal values only)");
  }
}
}  // namespace armopt::arm_optimal_control
