// CSV tables (docs/formats.md, "Tables"): columns by name, refusals with the line number, exact round
// trips; whole-or-nothing file writes; comma-separated number lists.
#include "armopt/core/io.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

using namespace armopt::core;
namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("armopt_io_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

Table parseTable(const std::string& text, const std::string& source = "tab.csv") {
  std::istringstream in(text);
  return parseCsv(in, source);
}

// Expects std::invalid_argument whose message has every string in `has`.
void expectRefused(const std::function<void()>& f, const std::vector<std::string>& has, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << what << ": accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const auto& s : has) EXPECT_NE(msg.find(s), std::string::npos) << what << ": '" << s << "' not in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": wrong exception type: " << e.what();
  }
}

void expectRefusedAt(const std::string& text, int line, const std::vector<std::string>& more, const std::string& what) {
  std::vector<std::string> has = {"tab.csv:" + std::to_string(line) + ":"};
  has.insert(has.end(), more.begin(), more.end());
  expectRefused([&] { parseTable(text); }, has, what);
}

TEST(Io, ColumnsAreFoundByNameInAnyOrder) {
  const Table t = parseTable("u1, q2 ,junk,t,q1\n1,2,3,0,5\n\n6,7,8,0.5,10\r\n");
  EXPECT_EQ(t.rows(), 2);
  EXPECT_EQ(t.names, (std::vector<std::string>{"u1", "q2", "junk", "t", "q1"}));  // trimmed
  EXPECT_EQ(t.column("t"), Eigen::Vector2d(0, 0.5));
  EXPECT_EQ(t.column("q2"), Eigen::Vector2d(2, 7));
  const Eigen::MatrixXd q = t.columns("q", 2);
  EXPECT_EQ(q.col(0), Eigen::Vector2d(5, 10));
  EXPECT_EQ(q.col(1), Eigen::Vector2d(2, 7));
  EXPECT_TRUE(t.has("junk"));  // present, and nobody has to ask for it
  EXPECT_FALSE(t.has("q3"));
  EXPECT_EQ(t.index("t"), 3);
  EXPECT_EQ(t.index("nope"), -1);
  // Line numbers of the rows (1-based, counting the skipped blank line).
  EXPECT_EQ(t.lineOf(0), 2);
  EXPECT_EQ(t.lineOf(1), 4);
  // The same table with its columns in another order reads the same.
  const Table u = parseTable("q1,t,q2,u1\n5,0,2,1\n10,0.5,7,6\n");
  EXPECT_EQ(u.columns("q", 2), q);
  EXPECT_EQ(u.column("u1"), t.column("u1"));
  // Number forms: signs, exponents, leading '+'.
  const Table v = parseTable("a,b,c,d\n+1.5,-2e-3,1E+2,.25\n");
  EXPECT_EQ(v.values.row(0), Eigen::RowVector4d(1.5, -2e-3, 100, 0.25));
}

TEST(Io, MissingColumnIsNamed) {
  const Table t = parseTable("t,q1\n0,1\n");
  expectRefused([&] { t.column("qd1"); }, {"tab.csv", "qd1", "missing"}, "missing column");
  expectRefused([&] { t.columns("q", 2); }, {"q2"}, "missing q2");
}

TEST(Io, BadTablesAreRefusedWithTheLineNumber) {
  expectRefusedAt("t,q1,u1\n0,1,2\n1,2\n", 3, {"2 fields", "3"}, "short row");
  expectRefusedAt("t,q1,u1\n0,1,2\n1,2,3,4\n", 3, {"4 fields"}, "long row");
  expectRefusedAt("t,q1,u1\n0,1,2,\n", 2, {"fields"}, "trailing comma");
  expectRefusedAt("t,q1,u1\n0,1,2\n\n\n1,2\n", 5, {}, "ragged after blank lines");
  expectRefusedAt("t,q1\n0,abc\n", 2, {"q1", "abc", "not a number"}, "word");
  expectRefusedAt("t,q1\n0,1\n1,1.5x\n", 3, {"q1", "1.5x"}, "trailing junk");
  expectRefusedAt("t,q1\n0,0x10\n", 2, {"0x10"}, "hex");
  expectRefusedAt("t,q1\n0,+-1\n", 2, {"+-1"}, "two signs");
  expectRefusedAt("t,q1\n0,--1\n", 2, {"--1"}, "two minus signs");
  expectRefusedAt("t,q1\n0,+\n", 2, {"q1"}, "sign alone");
  expectRefusedAt("t,q1\n0,1 2\n", 2, {"1 2"}, "two numbers in a field");
  expectRefusedAt("t,q1\n0,1e999\n", 2, {"1e999"}, "overflow");
  expectRefusedAt("t,q1,u1\n0,,2\n", 2, {"q1"}, "empty field");
  expectRefusedAt("t,q1,u1\n0, ,2\n", 2, {"q1"}, "blank field");
  expectRefusedAt("t,q1\n0,1\n1,nan\n", 3, {"q1", "nan"}, "nan");
  expectRefusedAt("t,q1\n0,NaN\n", 2, {"NaN"}, "NaN");
  expectRefusedAt("t,q1\n0,-nan\n", 2, {"nan"}, "-nan");
  expectRefusedAt("t,q1\n0,inf\n", 2, {"inf"}, "inf");
  expectRefusedAt("t,q1\n0,-Infinity\n", 2, {"Infinity"}, "-Infinity");
  expectRefusedAt("t,q1\n0,+inf\n", 2, {"inf"}, "+inf");
  expectRefusedAt("t,q1,t\n0,1,2\n", 1, {"'t'", "twice"}, "duplicate column");
  expectRefusedAt("\n\nt,q1,q1\n0,1,2\n", 3, {"q1", "twice"}, "duplicate after blank lines");
  expectRefusedAt("t,,q1\n0,1,2\n", 1, {"empty column name"}, "empty name");
  expectRefused([] { parseTable("t,q1\n"); }, {"tab.csv", "no data rows", "line 1"}, "header only");
  expectRefused([] { parseTable("t,q1\n\n\n"); }, {"tab.csv", "no data rows"}, "header and blank lines");
  expectRefused([] { parseTable(""); }, {"tab.csv", "empty"}, "empty input");
  expectRefused([] { parseTable("\n \n"); }, {"tab.csv", "empty"}, "blank input");
}

TEST(Io, TimesMustIncrease) {
  EXPECT_NO_THROW(requireIncreasing(parseTable("t,q1\n0,1\n0.1,2\n0.3,3\n"), "t"));
  // Equal times: refused at the second of them, naming the line and the column.
  expectRefused([] { requireIncreasing(parseTable("t,q1\n0,1\n0.1,2\n0.1,3\n"), "t"); }, {"tab.csv:4:", "'t'", "increase"},
                "repeated time");
  // Decreasing, after blank lines: the line is the file's, not the row's index.
  expectRefused([] { requireIncreasing(parseTable("t,q1\n0,1\n\n0.5,2\n\n0.2,3\n"), "t"); }, {"tab.csv:6:"}, "decreasing");
  expectRefused([] { requireIncreasing(parseTable("q1\n0\n"), "t"); }, {"t", "missing"}, "no time column");
  // A single row increases trivially.
  EXPECT_NO_THROW(requireIncreasing(parseTable("t\n5\n"), "t"));
}

// Finite doubles of every kind: random bit patterns (all exponents, subnormals included), signed
// zeros, the extremes, and awkward decimals.
std::vector<double> awkwardDoubles(std::mt19937_64& rng, int random_count) {
  std::vector<double> v = {0.0,
                           -0.0,
                           0.1,
                           1.0 / 3.0,
                           -2.0 / 3.0,
                           1e23,
                           5e-324,
                           std::numeric_limits<double>::denorm_min(),
                           std::numeric_limits<double>::min(),
                           std::numeric_limits<double>::max(),
                           -std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::epsilon(),
                           1.0 + std::numeric_limits<double>::epsilon(),
                           9007199254740993.0,
                           123456789012345678.0};
  while (static_cast<int>(v.size()) < random_count) {
    const double x = std::bit_cast<double>(rng());
    if (std::isfinite(x)) v.push_back(x);
  }
  // And ordinary magnitudes, where the arm's numbers live.
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  for (int k = 0; k < random_count; ++k) v.push_back(u(rng));
  return v;
}

TEST(Io, FormatNumberReadsBackExactly) {
  std::mt19937_64 rng(1);
  for (double x : awkwardDoubles(rng, 2000)) {
    const std::string s = formatNumber(x);
    const double y = std::strtod(s.c_str(), nullptr);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(y), std::bit_cast<std::uint64_t>(x)) << s;
  }
  EXPECT_EQ(formatNumber(0.1), "0.10000000000000001");  // 17 significant digits
  EXPECT_EQ(formatNumber(2.0), "2");
}

TEST(Io, WriteReadRoundTripIsExact) {
  TempDir dir;
  std::mt19937_64 rng(2);
  const std::vector<double> xs = awkwardDoubles(rng, 1500);
  const int cols = 5;
  const int rows = static_cast<int>(xs.size()) / cols;
  Eigen::MatrixXd values(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) values(r, c) = xs[r * cols + c];
  const std::vector<std::string> names = {"t", "q1", "qd1", "u1", "f1_x"};
  const std::string path = dir.file("round.csv");
  writeCsv(path, names, values);
  const Table t = readCsv(path);
  EXPECT_EQ(t.names, names);
  ASSERT_EQ(t.rows(), rows);
  ASSERT_EQ(t.values.cols(), cols);
  int mismatches = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (std::bit_cast<std::uint64_t>(t.values(r, c)) != std::bit_cast<std::uint64_t>(values(r, c))) {
        if (++mismatches < 10) ADD_FAILURE() << "row " << r << " col " << c << ": " << formatNumber(values(r, c));
      }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(t.source, path);
  // toCsv refuses names that do not match the columns.
  EXPECT_THROW(toCsv({"a"}, values), std::invalid_argument);
}

TEST(Io, ReadCsvMissingFileNamesIt) {
  TempDir dir;
  const std::string path = dir.file("nope.csv");
  try {
    readCsv(path);
    ADD_FAILURE() << "accepted a missing file";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("nope.csv"), std::string::npos) << e.what();
  }
}

// A lab's file: comment lines, units in the header, its own column names, other line endings.
TEST(Io, LabFilesCommentsUnitsAndColumnNames) {
  const Table a = parseTable("# logged by rig 3\n# t in ms\ntime [ms],q1 [deg],qd1 [deg/s],tau1 [N m],temp [C]\n"
                        "0,180,90,1.5,20\n# a pause\n10,90,-90,2,21\n");
  CsvOptions o;
  o.columns = parseColumnMap("t=time,u1=tau1");
  std::istringstream in("# logged by rig 3\ntime [ms],q1 [deg],qd1 [deg/s],tau1 [N m],temp [C]\n0,180,90,1.5,20\n10,90,-90,2,21\n");
  const Table b = parseCsv(in, "lab.csv", o);
  EXPECT_EQ(b.rows(), 2);
  EXPECT_EQ(b.lineOf(1), 4);  // the file's own line numbers, comments counted
  EXPECT_DOUBLE_EQ(b.column("t")[1], 0.01);                       // ms -> s
  EXPECT_DOUBLE_EQ(b.column("q1")[0], std::numbers::pi);          // deg -> rad
  EXPECT_DOUBLE_EQ(b.column("qd1")[1], -std::numbers::pi / 2.0);  // deg/s -> rad/s
  EXPECT_DOUBLE_EQ(b.column("u1")[1], 2.0);
  EXPECT_DOUBLE_EQ(b.column("temp")[1], 21.0);  // not armopt's: its unit is left alone
  EXPECT_EQ(a.rows(), 2);
  EXPECT_EQ(a.lineOf(1), 6);
  // BOM, CRLF and CR-only line endings read the same.
  for (const std::string text : {"\xEF\xBB\xBFt,q1\n0,1\n1,2\n", "t,q1\r\n0,1\r\n1,2\r\n", "t,q1\r0,1\r1,2\r"}) {
    const Table t = parseTable(text);
    EXPECT_EQ(t.names, (std::vector<std::string>{"t", "q1"}));
    EXPECT_EQ(t.rows(), 2);
    EXPECT_EQ(t.column("q1")[1], 2.0);
  }
  EXPECT_EQ(parseColumnMap("t=time, u1 = tau1").at("u1"), "tau1");
}

TEST(Io, LabFilesRefusalsNameWhatIsWrong) {
  expectRefused([] { parseTable("t [h],q1\n0,1\n"); }, {"tab.csv", "'t'", "[h]", "s, ms"}, "unknown time unit");
  expectRefused([] { parseTable("t,q1 [grad]\n0,1\n"); }, {"'q1'", "[grad]", "rad, deg"}, "unknown angle unit");
  expectRefused([] { parseTable("t,q1 [rad\n0,1\n"); }, {"tab.csv:1", "NAME [UNIT]"}, "unclosed bracket");
  expectRefused([] { parseTable(std::string("t,q1\n0,1\n1,\0\n", 13)); }, {"tab.csv:3", "NUL"}, "NUL byte");
  expectRefused([] { parseTable("t,q1\n0," + std::string(100000, '9') + "x\n"); }, {"tab.csv:2", "100001 characters"},
                "a huge cell is cut in the message");
  expectRefused(
      [] {
        CsvOptions o;
        o.columns = parseColumnMap("t=time");
        std::istringstream in("t,q1\n0,1\n");
        parseCsv(in, "tab.csv", o);
      },
      {"'time'", "--columns"}, "a mapped column that is not there");
  expectRefused([] { parseColumnMap("t:time"); }, {"--columns", "NAME=FILE_NAME"}, "bad --columns");
  TempDir dir;
  expectRefused([&] { readCsv(dir.file("")); }, {"is a directory"}, "a directory");
  try {
    const std::string huge = "t,q1\n0," + std::string(100000, '9') + "x\n";
    parseTable(huge);
  } catch (const std::invalid_argument& e) {
    EXPECT_LT(std::string(e.what()).size(), 200u);  // one short line, whatever the cell
  }
}

TEST(Io, WriteFileAtomicallyIsWholeOrNothing) {
  TempDir dir;
  // Into a directory that does not exist: an error, and no file (nor a temporary) anywhere.
  const fs::path missing_dir = dir.path() / "no_such_dir";
  const std::string target = (missing_dir / "out.csv").string();
  EXPECT_THROW(writeFileAtomically(target, "t\n1\n"), std::exception);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_FALSE(fs::exists(missing_dir));
  EXPECT_THROW(writeCsv(target, {"t"}, Eigen::MatrixXd::Ones(1, 1)), std::exception);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(fs::is_empty(dir.path())) << "a temporary was left behind";
  // A successful write replaces an existing file whole and leaves only the file.
  const std::string path = dir.file("data.csv");
  writeFileAtomically(path, std::string(100000, 'x'));
  writeFileAtomically(path, "short\n");
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "short\n");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "data.csv");
  }
  EXPECT_EQ(entries, 1);
  // Over a path that is a directory: refused, the directory untouched, no temporary left.
  fs::create_directories(dir.path() / "adir");
  EXPECT_THROW(writeFileAtomically(dir.file("adir"), "x"), std::exception);
  EXPECT_TRUE(fs::is_directory(dir.path() / "adir"));
  entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 2);
}

TEST(Io, ParseNumberList) {
  EXPECT_EQ(parseNumberList("1,2.5,-3", "--x0"), Eigen::Vector3d(1, 2.5, -3));
  EXPECT_EQ(parseNumberList(" 0 , -1.5707963267948966 ,1e-3", "--x0"), Eigen::Vector3d(0, -1.5707963267948966, 1e-3));
  EXPECT_EQ(parseNumberList("42", "--x0"), Eigen::VectorXd::Constant(1, 42.0));
  EXPECT_EQ(parseNumberList("+1,-0", "--x0"), Eigen::Vector2d(1, 0));
  for (const std::string bad : {"", "1,,2", "1,2,", ",1", "a", "1;2", "nan", "1,inf", "1e999", "+-1", "1 2", "0x1"})
    expectRefused([&] { parseNumberList(bad, "--x0"); }, {"--x0"}, "'" + bad + "'");
  // The offending field is named.
  expectRefused([] { parseNumberList("1,two,3", "--bounds-u"); }, {"--bounds-u", "two"}, "word");
}

}  // namespace
