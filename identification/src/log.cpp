#include "armopt/identification/log.hpp"

#include <cmath>
#include <stdexcept>

namespace armopt::identification {
namespace {

std::string name(const char* prefix, int index) {
  std::string s(prefix);
  s += std::to_string(index);
  return s;
}

}  // namespace

namespace {
constexpr double kMaxLogSpan = 1e5;  // s
}  // namespace

Log logFromTable(const core::Table& table, int joints) {
  if (joints < 1) throw std::invalid_argument("log: the arm needs at least one joint");
  const std::string& src = table.source;
  const std::string need = "a log needs columns t, q1..q" + std::to_string(joints) + ", u1..u" +
                           std::to_string(joints) + " and optionally qd1..qd" + std::to_string(joints);
  auto require = [&](const std::string& column) {
    if (!table.has(column)) throw std::invalid_argument(src + ": missing column '" + column + "' (" + need + ")");
  };
  require("t");
  for (int i = 1; i <= joints; ++i) require(name("q", i));
  for (int i = 1; i <= joints; ++i) require(name("u", i));
  int velocity_columns = 0;
  for (int i = 1; i <= joints; ++i) velocity_columns += table.has(name("qd", i)) ? 1 : 0;
  if (velocity_columns != 0 && velocity_columns != joints)
    for (int i = 1; i <= joints; ++i)
      if (!table.has(name("qd", i)))
        throw std::invalid_argument(src + ": missing column '" + name("qd", i) +
                                    "' (the log has some velocity columns; give all of qd1..qd" +
                                    std::to_string(joints) + " or none)");
  for (const char* p : {"q", "qd", "u"})
    if (table.has(name(p, joints + 1)))
      throw std::invalid_argument(src + ": has column '" + name(p, joints + 1) + "' but the model has " +
                                  std::to_string(joints) + " joints: is this a log of another arm?");
  if (table.rows() < 2)
    throw std::invalid_argument(src + ": a log needs at least two rows, this one has " + std::to_string(table.rows()));
  core::requireIncreasing(table, "t");

  Log log;
  log.source = src;
  log.t = table.column("t");
  log.q = table.columns("q", joints);
  log.u = table.columns("u", joints);
  log.qd = velocity_columns ? table.columns("qd", joints) : Eigen::MatrixXd(table.rows(), 0);
  log.lines = table.lines;
  // readCsv refuses non-finite fields; a table built in memory may not have gone through it.
  for (int r = 0; r < table.rows(); ++r) {
    const bool finite = std::isfinite(log.t[r]) && log.q.row(r).allFinite() && log.u.row(r).allFinite() &&
                        (!log.hasVelocities() || log.qd.row(r).allFinite());
    if (!finite)
      throw std::invalid_argument(src + ":" + std::to_string(log.lineOf(r)) + ": a value is not finite");
  }
  // docs/formats.md, Limits: the fit integrates the whole span in substeps of at most 2 ms, so a
  // span beyond 1e5 s (28 hours; a lab's 1 kHz log of an hour is 3.6e3 s) is a unit mistake or
  // garbage: times of 1e300 s crashed Ceres' covariance, steps of 1e10 s would never end.
  const int last = table.rows() - 1;
  if (const double span = log.t[last] - log.t[0]; !(span <= kMaxLogSpan))
    throw std::invalid_argument(src + ":" + std::to_string(log.lineOf(last)) + ": the log spans " +
                                core::formatNumber(span) + " s (t from " + core::formatNumber(log.t[0]) + " to " +
                                core::formatNumber(log.t[last]) +
                                "), more than the 1e5 s an identification integrates; check the time unit");
  return log;
}

Log readLog(const std::string& path, int joints, const core::CsvOptions& options) {
  return logFromTable(core::readCsv(path, options), joints);
}

Log logFromSimulation(const dynamics::SimulationLog& simulation, bool with_velocities) {
  Log log;
  log.source = "simulation";
  log.t = simulation.t;
  log.q = simulation.q;
  log.u = simulation.u;
  log.qd = with_velocities ? simulation.qd : Eigen::MatrixXd(simulation.samples(), 0);
  return log;
}

void writeLog(const std::string& path, const Log& log) {
  const int n = log.joints();
  std::vector<std::string> names{"t"};
  for (int i = 1; i <= n; ++i) names.push_back(name("q", i));
  if (log.hasVelocities())
    for (int i = 1; i <= n; ++i) names.push_back(name("qd", i));
  for (int i = 1; i <= n; ++i) names.push_back(name("u", i));
  Eigen::MatrixXd m(log.samples(), static_cast<Eigen::Index>(names.size()));
  m.col(0) = log.t;
  m.middleCols(1, n) = log.q;
  int c = 1 + n;
  if (log.hasVelocities()) {
    m.middleCols(c, n) = log.qd;
    c += n;
  }
  m.middleCols(c, n) = log.u;
  core::writeCsv(path, names, m);
}

}  // namespace armopt::identification
