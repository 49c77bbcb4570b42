// File input and output shared by every module: CSV tables found by column name, numbers written
// with 17 significant digits (so a round trip is exact), and whole-or-nothing file writes.
#pragma once

#include <Eigen/Core>

#include <iosfwd>
#include <string>
#include <vector>

namespace armopt::dynamics {

// A CSV table: a header row of names, then rows of numbers. Columns are found by name, in any
// order; columns nobody asks for are ignored.
struct Table {
  std::string source = "table";    // file name, used in error messages
  std::vector<std::string> names;  // column names in file order
  Eigen::MatrixXd values;          // rows x columns
  std::vector<int> lines;          // file line (1-based) of each data row, for error messages

  int rows() const { return static_cast<int>(values.rows()); }
  bool has(const std::string& name) const { return index(name) >= 0; }
  int index(const std::string& name) const;  // -1 when absent
  // The named column; throws std::invalid_argument naming the file and the column when absent.
  Eigen::VectorXd column(const std::string& name) const;
  // Columns prefix1..prefixN as a rows x n matrix (e.g. "q", 3 -> q1, q2, q3).
  Eigen::MatrixXd columns(const std::string& prefix, int n) const;
  // The file line (1-based) of data row r (0-based).
  int lineOf(int row) const { return row < static_cast<int>(lines.size()) ? lines[row] : row + 2; }
};

// Reads a CSV file. Refuses, with the file name and the line number, a ragged row, an empty field,
// a field that is not a number, NaN or Inf, a duplicated column name, or a file without rows.
Table readCsv(const std::string& path);
Table parseCsv(std::istream& in, const std::string& source);

// Throws, naming the line, when the column does not strictly increase.
void requireIncreasing(const Table& table, const std::string& name);

// "%.17g": the shortest form that always reads back to the same double.
std::string formatNumber(double value);
std::string toCsv(const std::vector<std::string>& names, const Eigen::MatrixXd& values);
// Writes the CSV whole, or not at all (temporary file, then rename).
void writeCsv(const std::string& path, const std::vector<std::string>& names,
              const Eigen::MatrixXd& values);

// Writes `content` to a temporary file beside `path`, then renames it over `path`, so a reader
// never sees a half-written file and a failure leaves no file behind.
void writeFileAtomically(const std::string& path, const std::string& content);

// Parses "1,2.5,-3" into a vector; `what` names the option in error messages.
Eigen::VectorXd parseNumberList(const std::string& text, const std::string& what);

}  // namespace armopt::dynamics
