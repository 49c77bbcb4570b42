// The recorded motion of an arm's joints, one row per sample: times, angles, velocities and
// torques. It is the common part of a simulated run (dynamics::SimulationLog), a log to identify
// from (identification::Log), a closed-loop run (control::ClosedLoopLog) and the trajectory file
// of `armopt optimize`; each of those is a JointLog plus its own columns, and all of them write
// and read these columns here (docs/formats.md, "Tables").
#pragma once

#include "armopt/core/io.hpp"

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <vector>

namespace armopt::core {

// "q", 2 -> "q2"; "q", 2, "_ref" -> "q2_ref": the one spelling of a joint's column.
std::string columnName(std::string_view prefix, int index, std::string_view suffix = {});
// Appends prefix1suffix .. prefix<n>suffix.
void appendColumnNames(std::vector<std::string>& names, std::string_view prefix, int n, std::string_view suffix = {});
// Appends the columns of `block` (rows x n) to the table as prefix1suffix .. prefix<n>suffix; the
// table's rows and the block's must agree (std::invalid_argument otherwise).
void appendColumns(Table& table, std::string_view prefix, const Eigen::MatrixXd& block, std::string_view suffix = {});
// Appends one column named `name`.
void appendColumn(Table& table, std::string name, const Eigen::VectorXd& column);

struct JointLog {
  Eigen::VectorXd t;   // sample times (s), strictly increasing
  Eigen::MatrixXd q;   // samples x n (rad)
  Eigen::MatrixXd qd;  // samples x n (rad/s), or samples x 0 when velocities were not recorded
  Eigen::MatrixXd u;   // samples x n (N m)

  // Whether a table must hold qd1..qdn (a trajectory, a simulation) or may leave them all out (a
  // lab's log that recorded angles only).
  enum class Velocities { Required, Optional };

  int samples() const { return static_cast<int>(t.size()); }
  int joints() const { return static_cast<int>(q.cols()); }
  bool hasVelocities() const { return qd.cols() > 0; }
  // t, q1..qn, qd1..qdn (when recorded), u1..un.
  std::vector<std::string> columnNames() const;
  // The values in that column order, samples x columns. Throws std::invalid_argument when the
  // blocks' sizes disagree (a log filled by hand).
  Eigen::MatrixXd matrix() const;
  Table toTable(std::string source = "log") const;

  // The columns t, q1..qn, [qd1..qdn], u1..un of a table (found by name; others are ignored), as
  // readCsv left them (units converted, --columns mapped). `what` names the kind of table in
  // messages ("log", "trajectory"). Throws std::invalid_argument, naming the table's source and,
  // where it applies, the line: a missing column, some but not all qd columns (or none when they
  // are required), a column of joint n+1 (q, qd or u: the table of a longer arm), fewer than two
  // rows, times that do not increase strictly, or a value that is not finite (a table built in
  // memory has not been through readCsv).
  static JointLog fromTable(const Table& table, int joints, Velocities velocities, std::string_view what = "log");
};

}  // namespace armopt::core
