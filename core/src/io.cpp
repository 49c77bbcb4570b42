#include "armopt/core/io.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace armopt::core {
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

namespace {

// A cell as it may be echoed in a message: at most 40 characters, printable.
std::string shown(const std::string& cell) {
  std::string out;
  for (char c : cell.substr(0, 40)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (cell.size() > 40) out += "... (" + std::to_string(cell.size()) + " characters)";
  return out;
}

// The factor to armopt's SI unit of a column's physical kind (known by its name), or refuses.
double unitFactor(const std::string& source, const std::string& name, const std::string& unit) {
  if (unit.empty()) return 1.0;
  const double deg = std::numbers::pi / 180.0;
  auto digits = [&](std::size_t from) {
    return name.size() > from && std::all_of(name.begin() + static_cast<std::ptrdiff_t>(from), name.end(),
                                             [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  };
  struct Kind {
    const char* what;
    std::vector<std::pair<std::string, double>> units;
  };
  Kind kind{nullptr, {}};
  if (name == "t") kind = {"time", {{"s", 1.0}, {"ms", 1e-3}}};
  else if (name.rfind("qdd", 0) == 0 && digits(3))
    kind = {"angular acceleration", {{"rad/s^2", 1.0}, {"rad/s2", 1.0}, {"rad/s²", 1.0}, {"deg/s^2", deg}, {"deg/s2", deg}, {"deg/s²", deg}}};
  else if (name.rfind("qd", 0) == 0 && digits(2)) kind = {"angular velocity", {{"rad/s", 1.0}, {"deg/s", deg}}};
  else if (name.rfind("q", 0) == 0 && digits(1)) kind = {"angle", {{"rad", 1.0}, {"deg", deg}}};
  else if ((name.rfind("u", 0) == 0 && digits(1)) || (name.size() > 2 && name[0] == 'r' && name.find('_') != std::string::npos))
    kind = {"torque", {{"N m", 1.0}, {"N·m", 1.0}, {"Nm", 1.0}, {"N*m", 1.0}, {"N.m", 1.0}}};
  else if (name.size() > 2 && name[0] == 'f' && name.find('_') != std::string::npos) kind = {"force", {{"N", 1.0}}};
  else return 1.0;  // a column armopt does not read: its unit is its own business
  for (const auto& [u, f] : kind.units)
    if (u == unit) return f;
  std::string accepted;
  for (const auto& [u, f] : kind.units) accepted += (accepted.empty() ? "" : ", ") + u;
  throw std::invalid_argument(source + ": column '" + name + "' has the unit [" + shown(unit) + "], which armopt does not read as " +
                              kind.what + " (accepted: " + accepted + ")");
}

// The file's lines, split at \n, \r\n or a lone \r; a UTF-8 byte-order mark is dropped.
std::vector<std::string> splitLines(const std::string& text, const std::string& source) {
  std::vector<std::string> lines;
  std::size_t start = text.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  std::string line;
  for (std::size_t i = start; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\0')
      throw std::invalid_argument(source + ":" + std::to_string(lines.size() + 1) + ": a NUL byte: not a text file");
    if (c == '\n' || c == '\r') {
      lines.push_back(std::move(line));
      line.clear();
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    } else {
      line += c;
    }
  }
  if (!line.empty()) lines.push_back(std::move(line));
  return lines;
}

bool skipped(const std::string& line) {
  const std::string t = trim(line);
  return t.empty() || t[0] == '#';
}

}  // namespace

Table parseCsv(std::istream& in, const std::string& source, const CsvOptions& options) {
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() > options.max_bytes)
    throw std::invalid_argument(source + ": " + std::to_string(text.size()) + " bytes, over the limit of " +
                                std::to_string(options.max_bytes));
  const std::vector<std::string> lines = splitLines(text, source);
  Table t;
  t.source = source;
  std::size_t at = 0;
  while (at < lines.size() && skipped(lines[at])) ++at;  // the header: the first line that is no comment
  if (at == lines.size()) throw std::invalid_argument(source + ": empty file (no header row)");
  const int header_line = static_cast<int>(at) + 1;
  const std::string where = source + ":" + std::to_string(header_line) + ": ";
  std::vector<double> factor;
  for (std::string cell : splitFields(lines[at])) {
    std::string unit;
    // "t [s]": a unit in brackets after the name.
    if (const auto open = cell.find('['); open != std::string::npos) {
      const auto close = cell.find(']', open);
      if (close == std::string::npos || trim(cell.substr(close + 1)) != "")
        throw std::invalid_argument(where + "header cell '" + shown(cell) + "': expected NAME or NAME [UNIT]");
      unit = trim(cell.substr(open + 1, close - open - 1));
      cell = trim(cell.substr(0, open));
    }
    if (cell.empty()) throw std::invalid_argument(where + "empty column name in the header");
    t.names.push_back(cell);
    t.units.push_back(unit);
  }
  // --columns: armopt's name = the file's name.
  for (const auto& [ours, theirs] : options.columns) {
    const auto it = std::find(t.names.begin(), t.names.end(), theirs);
    if (it == t.names.end())
      throw std::invalid_argument(where + "no column '" + shown(theirs) + "' (named for '" + ours + "' by --columns)");
    *it = ours;
  }
  std::set<std::string> seen;
  for (std::size_t k = 0; k < t.names.size(); ++k) {
    if (!seen.insert(t.names[k]).second)
      throw std::invalid_argument(where + "column '" + shown(t.names[k]) + "' appears twice");
    factor.push_back(unitFactor(source, t.names[k], t.units[k]));
  }
  std::vector<double> values;
  for (std::size_t i = at + 1; i < lines.size(); ++i) {
    if (skipped(lines[i])) continue;
    const int lineno = static_cast<int>(i) + 1;
    const auto fields = splitFields(lines[i]);
    if (fields.size() != t.names.size())
      throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": " + std::to_string(fields.size()) +
                                  " fields, but the header has " + std::to_string(t.names.size()));
    if (t.lines.size() >= options.max_rows)
      throw std::invalid_argument(source + ": more than " + std::to_string(options.max_rows) + " rows (the limit)");
    for (std::size_t k = 0; k < fields.size(); ++k) {
      double v = 0.0;
      if (!parseDouble(fields[k], v))
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": column '" + t.names[k] + "': '" +
                                    shown(fields[k]) + "' is not a number");
      if (!std::isfinite(v))
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": column '" + t.names[k] + "': " +
                                    shown(fields[k]) + " is not finite");
      values.push_back(v * factor[k]);
    }
    t.lines.push_back(lineno);
  }
  if (t.lines.empty())
    throw std::invalid_argument(source + ": no data rows after the header (line " + std::to_string(header_line) + ")");
  const auto rows = static_cast<Eigen::Index>(t.lines.size()), cols = static_cast<Eigen::Index>(t.names.size());
  t.values = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values.data(), rows, cols);
  return t;
}

Table readCsv(const std::string& path, const CsvOptions& options) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw std::invalid_argument(path + ": is a directory, not a CSV file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open file");
  return parseCsv(in, path, options);
}

std::map<std::string, std::string> parseColumnMap(const std::string& text) {
  std::map<std::string, std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    const std::string ours = trim(item.substr(0, eq)), theirs = eq == std::string::npos ? "" : trim(item.substr(eq + 1));
    if (eq == std::string::npos || ours.empty() || theirs.empty())
      throw std::invalid_argument("--columns: expected NAME=FILE_NAME pairs such as t=time,u1=tau1, got '" + shown(item) + "'");
    if (!out.emplace(ours, theirs).second) throw std::invalid_argument("--columns: '" + ours + "' is mapped twice");
  }
  return out;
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

std::string shortNumber(double value, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, value);
  return buf;
}

std::string fixedNumber(double value, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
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

void writeCsv(const std::string& path, const Table& table) { writeCsv(path, table.names, table.values); }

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

}  // namespace armopt::core
