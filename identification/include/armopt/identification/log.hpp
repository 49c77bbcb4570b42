// A log for identification: what was recorded on the arm (docs/formats.md, "Tables").
//
// Columns are found by name: t, q1..qn (rad), u1..un (N m) and, optionally, qd1..qdn (rad/s);
// others are ignored. Torque u at row k acts from t_k until t_(k+1) (zero-order hold); the sample
// times may be uneven. A table that is ragged, has a missing column, a non-number, NaN/Inf, or
// times that do not increase is refused with the file and line number (readCsv does the parsing).
#pragma once

#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/dynamics/simulate.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace armopt::identification {

// The common columns (core::JointLog: t, q, u and, when recorded, qd; u at row k is held on
// [t_k, t_(k+1))), where they came from, and the file line of each row.
struct Log : core::JointLog {
  std::string source = "log";  // file name, for messages
  std::vector<int> lines;      // file line (1-based) of each row, when read from a file

  int lineOf(int row) const { return row < static_cast<int>(lines.size()) ? lines[row] : row + 2; }
  double duration() const { return t.size() ? t[t.size() - 1] - t[0] : 0.0; }
};

// Reads and checks a log for an arm of `joints` joints. Throws std::invalid_argument (a message
// naming the file and, where it applies, the line and the column) when anything is off: the
// parse errors of readCsv, a missing t/q/u column, some but not all qd columns, a column for a
// joint the arm does not have (q<n+1>, qd<n+1>, u<n+1>: a log of another arm), fewer than two
// rows, or times that do not increase strictly.
Log readLog(const std::string& path, int joints, const core::CsvOptions& options = {});
Log logFromTable(const core::Table& table, int joints);

// A simulated run as a log (with or without its velocity columns).
Log logFromSimulation(const dynamics::SimulationLog& simulation, bool with_velocities = true);

// Writes the log as CSV (t, q.., [qd..], u..; 17 significant digits), whole or not at all.
void writeLog(const std::string& path, const Log& log);

}  // namespace armopt::identification
