#include "armopt/dynamics/io.hpp"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace armopt::dynamics {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream ss(line);
  while (std::getline(ss, field, ',')) out.push_back(trim(field));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

// Strict number parse: the whole field must be a finite number.
bool parseDouble(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* begin = s.data();
  // from_chars takes no '+'; skip one, but only in front of a digit or '.' ("+-1" is no number).
  if (*begin == '+') {
    ++begin;
    if (begin == s.data() + s.size() || !(std::isdigit(static_cast<unsigned char>(*begin)) || *begin == '.'))
      return false;
  }
  const auto res = std::from_chars(begin, s.data() + s.size(), v);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

}  // namespace

int Table::index(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return static_cast<int>(k);
  return -1;
}

Eigen::VectorXd Table::column(const std::string& name) const {
  const int k = index(name);
  if (k < 0) throw std::invalid_argument(source + ": missing column '" + name + "'");
  return values.col(k);
}

Eigen::MatrixXd Table::columns(const std::string& prefix, int n) const {
  Eigen::MatrixXd out(values.rows(), n);
  for (int i = 0; i < n; ++i) out.col(i) = column(prefix + std::to_string(i + 1));
  return out;
}

Table parseCsv(std::istream& in, const std::string& source) {
  Table t;
  t.source = source;
  std::string line;
  int lineno = 0;
  // Header: the first non-empty line.
  while (std::getline(in, line)) {
    ++lineno;
    if (!trim(line).empty()) break;
  }
  if (trim(line).empty()) throw std::invalid_argument(source + ": empty file (no header row)");
  t.names = splitFields(line);
  std::set<std::string> seen;
  for (const auto& n : t.names) {
    if (n.empty()) throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": empty column name in the header");
    if (!seen.insert(n).second)
      throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": column '" + n + "' appears twice");
  }
  const int headerLine = lineno;
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    const auto fields = splitFields(line);
    if (fields.size() != t.names.size())
      throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": " + std::to_string(fields.size()) +
                                  " fields, but the header has " + std::to_string(t.names.size()));
    std::vector<double> row(fields.size());
    for (std::size_t k = 0; k < fields.size(); ++k) {
      if (!parseDouble(fields[k], row[k]))
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": column '" + t.names[k] +
                                    "': '" + fields[k] + "' is not a number");
      if (!std::isfinite(row[k]))
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": column '" + t.names[k] +
                                    "': " + fields[k] + " is not finite");
    }
    rows.push_back(std::move(row));
    t.lines.push_back(lineno);
  }
  if (rows.empty()) throw std::invalid_argument(source + ": no data rows after the header (line " + std::to_string(headerLine) + ")");
  t.values.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(t.names.size()));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t k = 0; k < rows[r].size(); ++k) t.values(r, k) = rows[r][k];
  return t;
}

Table readCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open file");
  return parseCsv(in, path);
}

void requireIncreasing(const Table& table, const std::string& name) {
  const Eigen::VectorXd c = table.column(name);
  for (Eigen::Index r = 1; r < c.size(); ++r)
    if (!(c[r] > c[r - 1]))
      throw std::invalid_argument(table.source + ":" + std::to_string(table.lineOf(static_cast<int>(r))) +
                                  ": '" + name + "' does not increase (" + formatNumber(c[r]) +
                                  " after " + formatNumber(c[r - 1]) + ")");
}

std::string formatNumber(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

std::string toCsv(const std::vector<std::string>& names, const Eigen::MatrixXd& values) {
  if (static_cast<Eigen::Index>(names.size()) != values.cols())
    throw std::invalid_argument("toCsv: " + std::to_string(names.size()) + " names for " +
                                std::to_string(values.cols()) + " columns");
  std::string out;
  for (std::size_t k = 0; k < names.size(); ++k) out += (k ? "," : "") + names[k];
  out += '\n';
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    for (Eigen::Index k = 0; k < values.cols(); ++k) {
      if (k) out += ',';
      out += formatNumber(values(r, k));
    }
    out += '\n';
  }
  return out;
}

void writeCsv(const std::string& path, const std::vector<std::string>& names, const Eigen::MatrixXd& values) {
  writeFileAtomically(path, toCsv(names, values));
}

void writeFileAtomically(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::string tmp_name(1, '.');
  tmp_name += target.filename().string();
  tmp_name += ".tmp";
  tmp_name += std::to_string(::getpid());
  const fs::path tmp = target.parent_path() / tmp_name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (directory missing or not writable?)");
    out << content;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot rename the temporary file into place");
  }
}

Eigen::VectorXd parseNumberList(const std::string& text, const std::string& what) {
  std::vector<double> v;
  for (const auto& f : splitFields(text)) {
    double x;
    if (!parseDouble(f, x) || !std::isfinite(x))
      throw std::invalid_argument(what + ": '" + f + "' is not a finite number (expected comma-separated numbers)");
    v.push_back(x);
  }
  if (v.empty()) throw std::invalid_argument(what + ": expected comma-separated numbers");
  return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace armopt::dynamics
