#include "armopt/core/joint_log.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace armopt::core {

std::string columnName(std::string_view prefix, int index, std::string_view suffix) {
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "literal" + std::to_string(i).
  std::string s(prefix);
  s += std::to_string(index);
  s += suffix;
  return s;
}

void appendColumnNames(std::vector<std::string>& names, std::string_view prefix, int n, std::string_view suffix) {
  for (int i = 1; i <= n; ++i) names.push_back(columnName(prefix, i, suffix));
}

namespace {

void appendValues(Table& table, const Eigen::MatrixXd& block) {
  if (block.rows() != table.values.rows())
    throw std::invalid_argument(table.source + ": " + std::to_string(block.rows()) + " rows to append to a table of " +
                                std::to_string(table.values.rows()));
  const Eigen::Index c = table.values.cols();
  table.values.conservativeResize(Eigen::NoChange, c + block.cols());
  table.values.rightCols(block.cols()) = block;
}

}  // namespace

void appendColumns(Table& table, std::string_view prefix, const Eigen::MatrixXd& block, std::string_view suffix) {
  appendValues(table, block);
  appendColumnNames(table.names, prefix, static_cast<int>(block.cols()), suffix);
  table.units.resize(table.names.size());
}

void appendColumn(Table& table, std::string name, const Eigen::VectorXd& column) {
  appendValues(table, column);
  table.names.push_back(std::move(name));
  table.units.resize(table.names.size());
}

std::vector<std::string> JointLog::columnNames() const {
  const int n = joints();
  std::vector<std::string> names{"t"};
  appendColumnNames(names, "q", n);
  if (hasVelocities()) appendColumnNames(names, "qd", n);
  appendColumnNames(names, "u", n);
  return names;
}

Eigen::MatrixXd JointLog::matrix() const {
  const Eigen::Index k = t.size(), n = q.cols();
  if (q.rows() != k || u.rows() != k || u.cols() != n || (qd.cols() != 0 && (qd.rows() != k || qd.cols() != n)))
    throw std::invalid_argument("JointLog: " + std::to_string(k) + " times but q, qd, u of " + std::to_string(q.rows()) +
                                "x" + std::to_string(n) + ", " + std::to_string(qd.rows()) + "x" +
                                std::to_string(qd.cols()) + ", " + std::to_string(u.rows()) + "x" +
                                std::to_string(u.cols()));
  Eigen::MatrixXd m(k, 1 + (hasVelocities() ? 3 : 2) * n);
  m.col(0) = t;
  m.middleCols(1, n) = q;
  if (hasVelocities()) m.middleCols(1 + n, n) = qd;
  m.rightCols(n) = u;
  return m;
}

Table JointLog::toTable(std::string source) const {
  Table table;
  table.source = std::move(source);
  table.values = matrix();
  table.names = columnNames();
  table.units.assign(table.names.size(), "");
  return table;
}

JointLog JointLog::fromTable(const Table& table, int joints, Velocities velocities, std::string_view what) {
  const std::string& src = table.source;
  const std::string kind(what);
  if (joints < 1) throw std::invalid_argument(src + ": the arm needs at least one joint");
  const std::string n = std::to_string(joints);
  const std::string need = velocities == Velocities::Required
                               ? "a " + kind + " needs columns t, q1..q" + n + ", qd1..qd" + n + ", u1..u" + n
                               : "a " + kind + " needs columns t, q1..q" + n + ", u1..u" + n + " and optionally qd1..qd" + n;
  const auto require = [&](const std::string& column, const std::string& why) {
    if (!table.has(column)) throw std::invalid_argument(src + ": missing column '" + column + "' (" + why + ")");
  };
  require("t", need);
  for (int i = 1; i <= joints; ++i) require(columnName("q", i), need);
  for (int i = 1; i <= joints; ++i) require(columnName("u", i), need);
  int velocity_columns = 0;
  for (int i = 1; i <= joints; ++i) velocity_columns += table.has(columnName("qd", i)) ? 1 : 0;
  if (velocities == Velocities::Required || velocity_columns != 0)
    for (int i = 1; i <= joints; ++i)
      require(columnName("qd", i), velocities == Velocities::Required
                                       ? need
                                       : "the " + kind + " has some velocity columns; give all of qd1..qd" + n + " or none");
  for (const char* p : {"q", "qd", "u"})
    if (const std::string extra = columnName(p, joints + 1); table.has(extra))
      throw std::invalid_argument(src + ": has column '" + extra + "' but the model has " + n +
                                  " joints: is this a " + kind + " of another arm?");
  if (table.rows() < 2)
    throw std::invalid_argument(src + ": a " + kind + " needs at least two rows, this one has " +
                                std::to_string(table.rows()));
  requireIncreasing(table, "t");

  JointLog log;
  log.t = table.column("t");
  log.q = table.columns("q", joints);
  log.qd = velocity_columns ? table.columns("qd", joints) : Eigen::MatrixXd(table.rows(), 0);
  log.u = table.columns("u", joints);
  for (int r = 0; r < table.rows(); ++r) {
    const bool finite = std::isfinite(log.t[r]) && log.q.row(r).allFinite() && log.u.row(r).allFinite() &&
                        (!log.hasVelocities() || log.qd.row(r).allFinite());
    if (!finite) throw std::invalid_argument(src + ":" + std::to_string(table.lineOf(r)) + ": a value is not finite");
  }
  return log;
}

}  // namespace armopt::core
