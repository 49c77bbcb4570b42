// File input and output shared by every module: CSV tables found by column name, numbers written
// with 17 significant digits (so a round trip is exact), and whole-or-nothing file writes.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace armopt::core {

// A CSV table: a header row of names, then rows of numbers. Columns are found by name, in any
// order; columns nobody asks for are ignored.
struct Table {
  std::string source = "table";    // file name, used in error messages
  std::vector<std::string> names;  // column names in file order (after CsvOptions::columns)
  std::vector<std::string> units;  // the header's [unit] per column ("" when none); values are in SI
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

// How a table is read.
struct CsvOptions {
  // armopt's column name -> the file's (e.g. {"t", "time"}, {"u1", "tau1"}): a lab's names.
  std::map<std::string, std::string> columns;
  // Limits, so that a runaway file is refused in a second instead of filling the memory: 10
  // million rows (about 3 hours at 1 kHz) and 2 GiB.
  std::size_t max_rows = 10'000'000;
  std::size_t max_bytes = std::size_t{2} << 30;
};

// Reads a CSV file: the header is the first line that is not a comment (lines starting with #
// are skipped anywhere); a header cell is NAME or NAME [UNIT]. Units other than armopt's are
// converted for the columns armopt reads — t: s, ms; q: rad, deg; qd: rad/s, deg/s; qdd: rad/s^2,
// deg/s^2; u and r: N m (also N·m, Nm); f: N — and any other unit on such a column is refused;
// other columns are ignored whatever their unit. Lines may end in \n, \r\n or \r; a UTF-8 BOM
// is dropped. Refuses, with the file name and the line number, a ragged row, an empty field, a
// field that is not a number, NaN or Inf, a duplicated column name, a NUL byte, a directory, or a
// file without rows. Cells echoed in messages are cut to 40 characters.
Table readCsv(const std::string& path, const CsvOptions& options = {});
Table parseCsv(std::istream& in, const std::string& source, const CsvOptions& options = {});

// "t=time,u1=tau1" -> {{"t", "time"}, {"u1", "tau1"}} (the --columns option of every command
// that reads a table).
std::map<std::string, std::string> parseColumnMap(const std::string& text);

// Throws, naming the line, when the column does not strictly increase.
void requireIncreasing(const Table& table, const std::string& name);

// "%.17g": 17 significant digits, which always read back to the same double (not always the
// shortest such form; round trips are what the files need).
std::string formatNumber(double value);
// A number for people to read in messages and reports: `digits` significant digits ("%.*g").
// Files and --json carry every digit (formatNumber).
std::string shortNumber(double value, int digits = 6);
// The same with a fixed number of decimals ("%.*f"), for quantities read to a fixed resolution.
std::string fixedNumber(double value, int decimals);
std::string toCsv(const std::vector<std::string>& names, const Eigen::MatrixXd& values);
// Writes the CSV whole, or not at all (temporary file, then rename).
void writeCsv(const std::string& path, const std::vector<std::string>& names,
              const Eigen::MatrixXd& values);
void writeCsv(const std::string& path, const Table& table);  // its names and values

// Writes `content` to a temporary file beside `path`, then renames it over `path`, so a reader
// never sees a half-written file and a failure leaves no file behind.
void writeFileAtomically(const std::string& path, const std::string& content);

// Parses "1,2.5,-3" into a vector; `what` names the option in error messages.
Eigen::VectorXd parseNumberList(const std::string& text, const std::string& what);

}  // namespace armopt::core
