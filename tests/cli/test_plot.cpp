// `armopt plot` end to end: a small hand-written trajectory becomes trajectory.png, arm.gif and
// filmstrip.png (checked by their magic bytes and, for the PNGs, their size); bad tables, a
// missing column, a model mismatch, a bad output directory and a missing gnuplot are refused with
// one stderr line and nothing written.
#include "cli_helpers.hpp"

#include "armopt/app/plot.hpp"
#include "armopt/core/io.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/dynamics/kinematics.hpp"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <set>
#include <sstream>
#include <string>

namespace {

using namespace armopt::cli_test;
namespace ad = armopt::dynamics;

// A short swing of the default arm by hand: knots at t = 0, 0.1, ..., 0.4 and midpoints between,
// q smooth, qd its derivative. `extra` is appended to every line (for extra columns).
std::string smallTrajectory(bool with_node = true) {
  std::string csv = "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3";
  csv += with_node ? ",node\n" : "\n";
  for (int r = 0; r <= 8; ++r) {
    const double t = 0.05 * r;
    char line[256];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", t, 2 * t * t,
                  -1.5707963267948966 + 3 * t * t, t, 4 * t, 6 * t, 1.0, 5 - 10 * t, 12 - 20 * t, 1.5);
    csv += line;
    csv += with_node ? (r % 2 ? ",1\n" : ",0\n") : "\n";
  }
  return csv;
}

bool startsWith(const std::string& bytes, const std::string& magic) { return bytes.rfind(magic, 0) == 0; }

// Width and height from a PNG's IHDR chunk (big-endian, bytes 16..23).
std::pair<std::uint32_t, std::uint32_t> pngSize(const std::string& png) {
  auto be32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(png.at(at + i));
    return v;
  };
  return {be32(16), be32(20)};
}

const std::string kPngMagic("\x89PNG\r\n\x1a\n", 8);

class CliPlot : public CliTest {};

TEST_F(CliPlot, WritesThePngTheGifAndTheFilmstrip) {
  writeFile(path("traj.csv"), smallTrajectory());
  const auto r = run(args({"plot", "--traj", "traj.csv", "--out", "pics"}));
  expectSuccess(r);
  EXPECT_NE(r.out.find("5 knots, 4 midpoints"), std::string::npos) << r.out;
  const std::string png = readFile(work() / "pics" / "trajectory.png");
  const std::string gif = readFile(work() / "pics" / "arm.gif");
  const std::string strip = readFile(work() / "pics" / "filmstrip.png");
  EXPECT_TRUE(startsWith(png, kPngMagic));
  EXPECT_TRUE(startsWith(gif, "GIF89a") || startsWith(gif, "GIF87a"));
  EXPECT_TRUE(startsWith(strip, kPngMagic));
  EXPECT_EQ(pngSize(png), std::make_pair(1000u, 1000u));
  EXPECT_GT(png.size(), 20000u);  // three panels of curves, not a blank page
  EXPECT_GT(gif.size(), 10000u);
  // Nothing else in the output directory (no partial or temporary files).
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(work() / "pics")) names.insert(e.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"arm.gif", "filmstrip.png", "trajectory.png"}));

  // Into an existing directory, with an explicit model and --json; without a node column.
  writeFile(path("knots.csv"), smallTrajectory(false));
  const auto j = run(args({"plot", "--traj", "knots.csv", "--model", defaultModel(), "--out", "pics", "--json"}));
  expectSuccess(j);
  const auto summary = nlohmann::json::parse(j.out);
  EXPECT_EQ(summary["knots"], 9);
  EXPECT_EQ(summary["midpoints"], 0);
  EXPECT_EQ(summary["frames"], 11);  // 0.4 s every 0.04 s, both ends
  EXPECT_EQ(summary["files"].size(), 3u);
}

// A closed-loop log of `armopt track` (docs/formats.md): the small swing as the plant's motion, a
// reference offset from it by known amounts, so the picture's data shows which is which.
std::string smallTrackingLog(bool with_u2_ff = true) {
  std::string csv = "t";
  for (const char* block : {"q%d", "qd%d", "u%d", "q%d_ref", "qd%d_ref", "u%d_ff", "q%d_meas", "qd%d_meas"})
    for (int j = 1; j <= 3; ++j) {
      char name[16];
      std::snprintf(name, sizeof name, block, j);
      if (with_u2_ff || std::string(name) != "u2_ff") csv += std::string(",") + name;
    }
  csv += "\n";
  for (int r = 0; r <= 8; ++r) {
    const double t = 0.05 * r;
    const double q[3] = {2 * t * t, -1.5707963267948966 + 3 * t * t, t}, qd[3] = {4 * t, 6 * t, 1.0};
    const double u[3] = {5 - 10 * t, 12 - 20 * t, 1.5};
    std::string line = armopt::core::formatNumber(t);
    const auto add = [&line](double v) { line += "," + armopt::core::formatNumber(v); };
    for (double v : q) add(v);
    for (double v : qd) add(v);
    for (double v : u) add(v);
    for (double v : q) add(v + 0.1);   // q_ref
    for (double v : qd) add(v - 0.2);  // qd_ref
    for (int j = 0; j < 3; ++j)
      if (with_u2_ff || j != 1) add(u[j] + 0.3);  // u_ff
    for (double v : q) add(v);
    for (double v : qd) add(v);
    csv += line + "\n";
  }
  return csv;
}

TEST_F(CliPlot, DrawsAClosedLoopLogAgainstItsReference) {
  writeFile(path("log.csv"), smallTrackingLog());
  ::setenv("ARMOPT_PLOT_KEEP", "1", 1);
  const auto r = run(args({"plot", "--traj", "log.csv", "--out", "pics"}));
  ::unsetenv("ARMOPT_PLOT_KEEP");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("closed-loop log, 9 rows"), std::string::npos) << r.out;
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(work() / "pics")) names.insert(e.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"arm.gif", "filmstrip.png", "tracking.png"}));
  const std::string png = readFile(work() / "pics" / "tracking.png");
  EXPECT_TRUE(startsWith(png, kPngMagic));
  EXPECT_EQ(pngSize(png), std::make_pair(1000u, 1000u));
  EXPECT_GT(png.size(), 20000u);
  // The kept gnuplot data: each row holds the log's q, qd, u, then the reference's, offset as written.
  const auto kept = r.err.find("kept ");
  ASSERT_NE(kept, std::string::npos) << r.err;
  const std::string dir = r.err.substr(kept + 5, r.err.find(' ', kept + 5) - kept - 5);
  std::istringstream dat(readFile(fs::path(dir) / "tracking.dat"));
  const std::string script = readFile(fs::path(dir) / "tracking.gp");
  fs::remove_all(dir);
  int rows = 0;
  for (std::string line; std::getline(dat, line); ++rows) {
    std::istringstream in(line);
    std::vector<double> v;
    for (double x; in >> x;) v.push_back(x);
    ASSERT_EQ(v.size(), 19u);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(v[10 + j] - v[1 + j], 0.1, 1e-8);
      EXPECT_NEAR(v[13 + j] - v[4 + j], -0.2, 1e-8);
      EXPECT_NEAR(v[16 + j] - v[7 + j], 0.3, 1e-8);
    }
  }
  EXPECT_EQ(rows, 9);
  EXPECT_NE(script.find("dt 2"), std::string::npos);  // the reference dashed
  EXPECT_NE(script.find("_ff"), std::string::npos);

  // --json says which kind it drew; a log without u2_ff is refused by name, nothing written.
  const auto j = run(args({"plot", "--traj", "log.csv", "--out", "pics2", "--json"}));
  expectSuccess(j);
  EXPECT_EQ(nlohmann::json::parse(j.out)["kind"], "closed-loop log");
  writeFile(path("short.csv"), smallTrackingLog(false));
  const auto before = files();
  expectFailure(run(args({"plot", "--traj", "short.csv", "--out", "pics3"})), "armopt plot: ", {"short.csv", "u2_ff"},
                before);
}

TEST_F(CliPlot, RefusesABadTableAndWritesNothing) {
  writeFile(path("ragged.csv"), "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n0,0,0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0,0\n");
  auto before = files();
  expectFailure(run(args({"plot", "--traj", "ragged.csv", "--out", "pics"})), "armopt plot: ", {"ragged.csv:3"},
                before);

  writeFile(path("noqd2.csv"), "t,q1,q2,q3,qd1,qd3,u1,u2,u3\n0,0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0,0\n");
  before = files();
  expectFailure(run(args({"plot", "--traj", "noqd2.csv", "--out", "pics"})), "armopt plot: ", {"noqd2.csv", "qd2"},
                before);

  writeFile(path("back.csv"), "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3\n0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0\n");
  before = files();
  expectFailure(run(args({"plot", "--traj", "back.csv", "--out", "pics"})), "armopt plot: ", {"back.csv:3", "'t'"},
                before);

  writeFile(path("node.csv"), "t,q1,q2,q3,qd1,qd2,qd3,u1,u2,u3,node\n0,0,0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0,0,2\n");
  before = files();
  expectFailure(run(args({"plot", "--traj", "node.csv", "--out", "pics"})), "armopt plot: ", {"node.csv:3", "node must be 0"},
                before);

  // A 4-joint trajectory with the 3-joint default arm.
  writeFile(path("four.csv"),
            "t,q1,q2,q3,q4,qd1,qd2,qd3,qd4,u1,u2,u3,u4\n0,0,0,0,0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0,0,0,0,0\n");
  before = files();
  expectFailure(run(args({"plot", "--traj", "four.csv", "--out", "pics"})), "armopt plot: ", {"q4", "another arm"},
                before);

  before = files();
  expectFailure(run(args({"plot", "--traj", "missing.csv", "--out", "pics"})), "armopt plot: ", {"missing.csv"},
                before);
}

TEST_F(CliPlot, RefusesABadOutputDirectory) {
  writeFile(path("traj.csv"), smallTrajectory());
  writeFile(path("file"), "x");
  auto before = files();
  expectFailure(run(args({"plot", "--traj", "traj.csv", "--out", "file"})), "armopt plot: ",
                {"file", "not a directory"}, before);
  expectFailure(run(args({"plot", "--traj", "traj.csv", "--out", "no/such/dir"})), "armopt plot: ",
                {"no/such", "does not exist"}, before);
  expectFailure(run(args({"plot", "--traj", "traj.csv"})), "armopt plot: ", {"--out"}, before);
}

TEST_F(CliPlot, AMissingGnuplotNamesThePackage) {
  writeFile(path("traj.csv"), smallTrajectory());
  const auto before = files();
  // The child shell inherits the environment: no gnuplot on PATH, no override.
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  const char* old_override = std::getenv("ARMOPT_GNUPLOT");
  const std::string saved_override = old_override ? old_override : "";
  ::setenv("PATH", "/nonexistent", 1);
  ::unsetenv("ARMOPT_GNUPLOT");
  const auto r = run(args({"plot", "--traj", "traj.csv", "--out", "pics"}));
  ::setenv("PATH", saved.c_str(), 1);
  if (old_override) ::setenv("ARMOPT_GNUPLOT", saved_override.c_str(), 1);
  expectFailure(r, "armopt plot: ", {"gnuplot", "gnuplot-nox"}, before);

  // A gnuplot that fails: its message is passed on, and nothing is written.
  writeFile(path("fake-gnuplot"), "#!/bin/sh\necho 'line 1: unknown or ambiguous terminal type' >&2\nexit 1\n");
  fs::permissions(work() / "fake-gnuplot", fs::perms::owner_all);
  ::setenv("ARMOPT_GNUPLOT", path("fake-gnuplot").c_str(), 1);
  const auto before2 = files();
  const auto f = run(args({"plot", "--traj", "traj.csv", "--out", "pics"}));
  if (old_override)
    ::setenv("ARMOPT_GNUPLOT", saved_override.c_str(), 1);
  else
    ::unsetenv("ARMOPT_GNUPLOT");
  expectFailure(f, "armopt plot: ", {"gnuplot failed", "unknown or ambiguous terminal"}, before2);
}

// The drawing's geometry: the skeleton starts at joint 1 and ends at the far end of the last link;
// every prism corner is inside the box that fixes the axes; the frames' interpolant passes
// through every row and is the Hermite cubic in between.
TEST(PlotGeometry, PoseReachAndInterpolation) {
  const ad::Model model = ad::defaultArm();
  ad::Data data(model);
  Eigen::VectorXd q(3);
  q << 0.0, 0.0, 0.0;  // link 2 and 3 point along +y at z = 1
  const armopt::app::ArmPose pose = armopt::app::armPose(model, data, q);
  ASSERT_EQ(pose.skeleton.size(), 4u);
  EXPECT_NEAR((pose.skeleton[0] - Eigen::Vector3d(0, 0, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((pose.skeleton[1] - Eigen::Vector3d(0.2, 0, 1.0)).norm(), 0, 1e-15);
  EXPECT_NEAR((pose.skeleton[2] - Eigen::Vector3d(0.255, 0.5, 1.0)).norm(), 0, 1e-15);
  EXPECT_NEAR((pose.skeleton[3] - Eigen::Vector3d(0.255, 0.9, 1.0)).norm(), 0, 1e-15);
  const armopt::app::ArmBounds box = armopt::app::armBounds(model);
  // Default arm: joint 2 is 0.2 m off the z axis at z = 1; links 2 and 3 reach 0.909 m beyond it.
  // z: joint 2 at 1 m, then |b2| + |a3| + |b3| + half the diagonal of link 3's prism.
  EXPECT_NEAR(box.hi.z(), 1.0 + 0.25 + std::hypot(0.055, 0.25) + 0.2 + 0.5 * std::sqrt(0.05 * 0.05 * 2 + 0.16), 1e-12);
  EXPECT_NEAR(box.hi.x(), 0.2 + 0.25 + std::hypot(0.055, 0.25) + 0.2 + 0.5 * std::sqrt(0.05 * 0.05 * 2 + 0.16), 1e-12);
  EXPECT_NEAR(box.lo.z(), 0.0, 1e-15);
  auto inside = [&](const Eigen::Vector3d& p) {
    return (p.array() >= box.lo.array() - 1e-12).all() && (p.array() <= box.hi.array() + 1e-12).all();
  };
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (int trial = 0; trial < 200; ++trial) {
    q << angle(rng), angle(rng), angle(rng);
    const auto p = armopt::app::armPose(model, data, q);
    for (const auto& corners : p.boxes)
      for (int k = 0; k < 8; ++k) EXPECT_TRUE(inside(corners.col(k))) << corners.col(k).transpose();
    EXPECT_TRUE(inside(p.skeleton.back()));
  }

  armopt::optimal_control::Trajectory d;
  d.t = Eigen::Vector3d(0.0, 0.5, 1.0);
  d.x.resize(2, 3);
  d.u.resize(1, 3);
  // q = t^3 - t: a cubic, reproduced exactly by Hermite interpolation with its own slope.
  for (int r = 0; r < 3; ++r) {
    const double t = d.t[r];
    d.x(0, r) = t * t * t - t;
    d.x(1, r) = 3 * t * t - 1;
  }
  namespace aoc = armopt::arm_optimal_control;
  for (double t : {0.0, 0.1, 0.37, 0.5, 0.77, 1.0}) EXPECT_NEAR(aoc::interpolateJointAngles(d, t)[0], t * t * t - t, 1e-15);
  EXPECT_EQ(aoc::interpolateJointAngles(d, -1.0)[0], d.x(0, 0));
  EXPECT_EQ(aoc::interpolateJointAngles(d, 2.0)[0], d.x(0, 2));
}

}  // namespace
