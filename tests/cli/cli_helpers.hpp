// Helpers of the command-line tests: run the built `armopt` (ARMOPT_EXE) in a fresh temporary
// directory per test, capture stdout, stderr and the exit code, and read the files it writes.
#pragma once

#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#ifndef ARMOPT_EXE
#error "ARMOPT_EXE (the path of the armopt executable) must be defined"
#endif
#ifndef ARMOPT_SOURCE_DIR
#error "ARMOPT_SOURCE_DIR (the repository root) must be defined"
#endif

namespace armopt::cli_test {

namespace fs = std::filesystem;

struct RunResult {
  int code = -1;  // exit status (128 + signal when killed)
  std::string out;
  std::string err;
  std::string command;  // for failure messages
};

// A path from the repository root.
inline std::string sourcePath(const std::string& relative) {
  std::string p(ARMOPT_SOURCE_DIR);
  p += '/';
  p += relative;
  return p;
}
inline std::string defaultModel() { return sourcePath("examples/models/arm3.json"); }

// "q" + 2 -> "q2" (appending avoids GCC 12's false -Wrestrict on const char* + std::string).
inline std::string indexed(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

// Single-quotes an argument for /bin/sh.
inline std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

inline std::string readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void writeFile(const fs::path& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  out << content;
}

// Builds a command line from arguments, each quoted.
inline std::string args(std::initializer_list<std::string> list) {
  std::string s;
  for (const auto& a : list) {
    if (!s.empty()) s += ' ';
    s += shellQuote(a);
  }
  return s;
}

inline armopt::core::Table parseTable(const std::string& csv, const std::string& source = "stdout") {
  std::istringstream in(csv);
  return armopt::core::parseCsv(in, source);
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

inline Eigen::MatrixXd jsonMatrix(const nlohmann::json& rows) {
  const auto r = static_cast<Eigen::Index>(rows.size());
  const auto c = r ? static_cast<Eigen::Index>(rows[0].size()) : 0;
  Eigen::MatrixXd M(r, c);
  for (Eigen::Index i = 0; i < r; ++i) {
    if (static_cast<Eigen::Index>(rows[i].size()) != c) throw std::runtime_error("ragged JSON matrix");
    for (Eigen::Index j = 0; j < c; ++j) M(i, j) = rows[i][j].get<double>();
  }
  return M;
}

// Each test gets a fresh directory `work` (the armopt process runs there) and a sibling `capture`
// for its stdout and stderr, so that `files()` sees exactly what the test and armopt left in `work`.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "armopt_cli_XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    root_ = tmpl;
    work_ = root_ / "work";
    capture_ = root_ / "capture";
    fs::create_directory(work_);
    fs::create_directory(capture_);
  }
  void TearDown() override {
    std::error_code ec;
    if (!HasFailure()) fs::remove_all(root_, ec);
    else std::cerr << "(kept " << root_ << " for inspection)\n";
  }

  const fs::path& work() const { return work_; }
  std::string path(const std::string& name) const { return (work_ / name).string(); }

  // Runs `armopt <arguments>` (arguments already quoted, e.g. by args()) in the work directory.
  RunResult run(const std::string& arguments) const {
    RunResult r;
    const fs::path out = capture_ / "stdout", err = capture_ / "stderr";
    r.command = std::string("armopt ") += arguments;
    std::string cmd = "cd ";
    cmd += shellQuote(work_.string());
    cmd += " && ";
    cmd += shellQuote(ARMOPT_EXE);
    cmd += ' ';
    cmd += arguments;
    cmd += " >";
    cmd += shellQuote(out.string());
    cmd += " 2>";
    cmd += shellQuote(err.string());
    cmd += " </dev/null";
    const int status = std::system(cmd.c_str());
    if (status == -1) throw std::runtime_error("system() failed");
    if (WIFEXITED(status))
      r.code = WEXITSTATUS(status);
    else if (WIFSIGNALED(status))
      r.code = 128 + WTERMSIG(status);
    r.out = readFile(out);
    r.err = readFile(err);
    return r;
  }

  // The names of the files in the work directory (temporary files of atomic writes included).
  std::set<std::string> files() const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(work_)) names.insert(e.path().filename().string());
    return names;
  }

  // A successful run: exit 0, nothing on stderr.
  static void expectSuccess(const RunResult& r) {
    EXPECT_EQ(r.code, 0) << r.command << "\nstderr: " << r.err;
    EXPECT_EQ(r.err, "") << r.command;
  }

  // A failed run: non-zero exit, exactly one line on stderr, starting with `prefix` ("armopt
  // dynamics: ") and containing every one of `parts`; nothing on stdout; and the work directory
  // holding exactly the files it held before (`before`): no output, no temporary file.
  void expectFailure(const RunResult& r, const std::string& prefix, std::initializer_list<std::string> parts,
                     const std::set<std::string>& before) const {
    EXPECT_NE(r.code, 0) << r.command;
    const auto l = lines(r.err);
    EXPECT_EQ(l.size(), 1u) << r.command << "\nstderr: " << r.err;
    EXPECT_FALSE(r.err.empty() || r.err.back() != '\n') << "stderr should end with one newline: " << r.err;
    EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << r.command << "\nstderr: " << r.err;
    for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
    EXPECT_EQ(r.out, "") << r.command;
    EXPECT_EQ(files(), before) << r.command << ": the work directory changed";
  }

 private:
  fs::path root_, work_, capture_;
};

// |a - b| <= tol * max(1, |b|) for every entry, with the entry named on failure.
inline void expectNear(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol, const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      EXPECT_LE(std::abs(a(i, j) - b(i, j)), tol * std::max(1.0, std::abs(b(i, j))))
          << what << "(" << i << ", " << j << "): " << a(i, j) << " vs " << b(i, j);
}

}  // namespace armopt::cli_test
