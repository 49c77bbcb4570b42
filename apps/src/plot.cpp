#include "armopt/app/plot.hpp"

#include "armopt/arm_optimal_control/trajectory_file.hpp"

#include "armopt/core/io.hpp"
#include "armopt/dynamics/kinematics.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace armopt::app {

namespace fs = std::filesystem;
namespace ad = armopt::dynamics;
namespace oc = armopt::optimal_control;

namespace {

// 0 at a knot, 1 at a Hermite-Simpson midpoint (all knots without a node column).
int nodeOf(const oc::Trajectory& d, int row) {
  return row < static_cast<int>(d.node.size()) ? d.node[static_cast<std::size_t>(row)] : 0;
}

// Numbers for gnuplot's data files: 9 digits are far below a pixel.
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The time axis of the time-series plots: t - offset, so that 9 digits still resolve the rows
// when the times sit far from zero (a log stamped in Unix time, t = 1e9 s, spans seconds: as
// written, every row's time was the same 9-digit number and gnuplot found an empty x range).
struct TimeAxis {
  double offset = 0.0;
  std::string label = "t (s)";
};
TimeAxis timeAxis(double t0, double t1) {
  TimeAxis a;
  if (std::max(std::abs(t0), std::abs(t1)) > 1e3 * (t1 - t0)) {
    a.offset = t0;
    char buf[64];
    std::snprintf(buf, sizeof buf, "t - %.17g (s)", t0);
    a.label = buf;
  }
  return a;
}

// A gnuplot single-quoted string (a quote inside is doubled).
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("''") : std::string(1, c);
  return q + "'";
}

// A temporary directory removed with everything in it when it goes out of scope.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "armopt-plot-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("cannot create a temporary directory in " + fs::temp_directory_path().string());
    path_ = tmpl;
  }
  ~TempDir() {
    // ARMOPT_PLOT_KEEP=1 keeps the gnuplot scripts and data, for tweaking a picture by hand.
    if (const char* keep = std::getenv("ARMOPT_PLOT_KEEP"); keep && std::string(keep) == "1") {
      std::fprintf(stderr, "armopt plot: kept %s (ARMOPT_PLOT_KEEP=1)\n", path_.c_str());
      return;
    }
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write the temporary file " + path.string());
}

// Runs `gnuplot script` in `dir` and waits; throws with gnuplot's first error line on failure.
void runGnuplot(const std::string& gnuplot, const fs::path& dir, const std::string& script) {
  const fs::path log = dir / "gnuplot.log";
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("cannot start gnuplot (fork failed)");
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null = ::open("/dev/null", O_RDONLY);
    if (fd < 0 || null < 0) ::_exit(126);
    ::dup2(null, 0);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    char* const argv[] = {const_cast<char*>("gnuplot"), const_cast<char*>(script.c_str()), nullptr};
    ::execv(gnuplot.c_str(), argv);
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error("lost track of the gnuplot process");
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  // gnuplot reports an error as a few lines: the offending command, a caret and the message; the
  // message (the last non-empty line) is what a user can act on.
  std::string last, line;
  std::ifstream in(log);
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t^");
    if (first != std::string::npos && line.find("warning") == std::string::npos) last = line.substr(first);
  }
  std::string why = WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                      : "killed by signal " + std::to_string(WTERMSIG(status));
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) why += ": cannot execute " + gnuplot;
  throw std::runtime_error("gnuplot failed on " + script + " (" + why + (last.empty() ? "" : ": " + last) + ")");
}

bool isExecutable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

// The prism's corner k: offsets (+-dx, +-dy, +-dz)/2 by bits 0, 1, 2 of k, in frame i.
Eigen::Vector3d cornerOffset(const ad::Link& link, int k) {
  return 0.5 * Eigen::Vector3d((k & 1) ? link.size.x() : -link.size.x(), (k & 2) ? link.size.y() : -link.size.y(),
                               (k & 4) ? link.size.z() : -link.size.z());
}

// The point of link n that the drawing calls its tip: the far end of the prism from the joint,
// i.e. the joint mirrored through the centre of mass (o + R b); a link whose centre of mass sits
// on the joint gets the end of its longest edge instead.
Eigen::Vector3d tipOffset(const ad::Link& link) {
  if (link.b.norm() > 1e-12) return link.b;
  Eigen::Index longest = 0;
  link.size.maxCoeff(&longest);
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  e[longest] = 0.5 * link.size[longest];
  return e;
}

const char* const kLinkColours[] = {"#8c8c8c", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};

}  // namespace

ArmPose armPose(const ad::Model& model, ad::Data& data, const Eigen::VectorXd& q) {
  ad::forwardKinematics(model, data, q);
  ArmPose pose;
  const int n = model.nq();
  for (int i = 0; i < n; ++i) {
    pose.skeleton.push_back(ad::jointPosition(model, data, i));
    Eigen::Matrix<double, 3, 8> corners;
    for (int k = 0; k < 8; ++k)
      corners.col(k) = ad::bodyPoint<double>(data, i, cornerOffset(model.links[i], k));
    pose.boxes.push_back(corners);
  }
  pose.skeleton.push_back(ad::bodyPoint<double>(data, n - 1, tipOffset(model.links[n - 1])));
  return pose;
}

namespace {

double chainReach(const ad::Model& model, int from) {
  // Distance from joint `from` to joint k is at most the sum of |b_i| + |a_(i+1)| before it; a
  // point of link k is then within |b_k| + half its prism's diagonal (and the tip within 2 |b_k|).
  double reach = 0.0, to_joint = 0.0;
  for (int k = from; k < model.nq(); ++k) {
    const ad::Link& l = model.links[k];
    reach = std::max(reach, to_joint + l.b.norm() + std::max(0.5 * l.size.norm(), tipOffset(l).norm()));
    if (k + 1 < model.nq()) to_joint += l.b.norm() + model.links[k + 1].a.norm();
  }
  return reach;
}

}  // namespace

ArmBounds armBounds(const ad::Model& model) {
  // Joint 1 turns about a fixed line: the distance from that line and the position along it of
  // every point of link 1, and of joint 2, never change. Everything beyond joint 2 stays within
  // chainReach(1) of it. So the arm lives in a cylinder about joint 1's axis.
  const ad::Link& l1 = model.links[0];
  const Eigen::Vector3d e = l1.axis.normalized();
  double along_lo = 0, along_hi = 0, radius = 0;
  auto include = [&](const Eigen::Vector3d& p_minus_j1, double pad) {
    const double along = e.dot(p_minus_j1);
    along_lo = std::min(along_lo, along - pad);
    along_hi = std::max(along_hi, along + pad);
    radius = std::max(radius, (p_minus_j1 - along * e).norm() + pad);
  };
  for (int k = 0; k < 8; ++k) include(l1.b + cornerOffset(l1, k), 0.0);
  if (model.nq() == 1) {
    include(l1.b + tipOffset(l1), 0.0);
  } else {
    include(l1.b + model.links[1].a, chainReach(model, 1));
  }
  ArmBounds box;
  for (int i = 0; i < 3; ++i) {
    const double c0 = l1.a[i] + along_lo * e[i], c1 = l1.a[i] + along_hi * e[i];
    const double r = radius * std::sqrt(std::max(0.0, 1.0 - e[i] * e[i]));
    box.lo[i] = std::min(c0, c1) - r;
    box.hi[i] = std::max(c0, c1) + r;
  }
  return box;
}

std::string findGnuplot(const std::string& hint) {
  std::string chosen = hint;
  if (chosen.empty()) {
    if (const char* env = std::getenv("ARMOPT_GNUPLOT"); env && *env) chosen = env;
  }
  if (!chosen.empty()) {
    if (!isExecutable(chosen))
      throw std::runtime_error("gnuplot " + chosen + " (ARMOPT_GNUPLOT) is not an executable file");
    return chosen;
  }
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / "gnuplot";
    if (isExecutable(candidate)) return candidate.string();
  }
  throw std::runtime_error(
      "gnuplot not found on PATH: install the Debian package gnuplot-nox (scripts/install-deps does), or set "
      "ARMOPT_GNUPLOT to the gnuplot executable");
}

namespace {

// The output directory, checked before gnuplot runs: "pics/" is "pics"; it must be a directory
// or not exist yet, in a directory that does.
fs::path checkedOutputDirectory(const std::string& out_dir) {
  if (out_dir.empty()) throw std::invalid_argument("--out: empty directory name");
  fs::path out = fs::path(out_dir).lexically_normal();
  if (!out.has_filename() && out.has_parent_path()) out = out.parent_path();
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw std::invalid_argument("--out " + out_dir + ": exists and is not a directory");
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  if (!fs::is_directory(out, ec) && !fs::is_directory(parent, ec))
    throw std::invalid_argument("--out " + out_dir + ": directory '" + parent.string() + "' does not exist");
  return out;
}

// trajectory.png: every row in time order; lines between rows, a marker per row.
void writeTimeSeriesScript(const fs::path& dir, const oc::Trajectory& d, int n, const std::string& source,
                           const PlotResult& result) {
  const int rows = static_cast<int>(d.t.size());
  const TimeAxis axis = timeAxis(d.t[0], d.t[rows - 1]);
  const double t0 = d.t[0] - axis.offset, t1 = d.t[rows - 1] - axis.offset;
  std::ostringstream dat;
  for (int r = 0; r < rows; ++r) {
    dat << num(d.t[r] - axis.offset);
    for (int j = 0; j < 2 * n; ++j) dat << ' ' << num(d.x(j, r));
    for (int j = 0; j < n; ++j) dat << ' ' << num(d.u(j, r));
    dat << ' ' << nodeOf(d, r) << '\n';
  }
  writeText(dir / "traj.dat", dat.str());
  const int node_col = 2 + 3 * n;
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,1000 font 'Sans,10' noenhanced\n"
     << "set output 'trajectory.png'\n"
     << "set multiplot layout 3,1 title "
     << quoted(fs::path(source).filename().string() + ": " + std::to_string(result.knots) + " knots" +
               (result.midpoints
                    ? ", " + std::to_string(result.midpoints) + " midpoints (filled: knot, open: midpoint)"
                    : std::string()))
     << "\n"
     << "set grid\nset key outside right top\nset lmargin 10\nset rmargin 12\n"
     << "set xrange [" << num(t0) << ":" << num(t1) << "]\n"
     << "n = " << n << "\n";
  const char* labels[] = {"q (rad)", "qd (rad/s)", "u (N m)"};
  const char* names[] = {"q", "qd", "u"};
  for (int panel = 0; panel < 3; ++panel) {
    const int first = 2 + panel * n;  // column of joint 1
    gp << "set ylabel '" << labels[panel] << "'\n";
    if (panel == 2) gp << "set xlabel " << quoted(axis.label) << "\n";
    gp << "plot for [j=1:n] 'traj.dat' using 1:(column(" << first - 1 << "+j)) with lines lw 1.5 lc j title sprintf('"
       << names[panel] << "%d', j), \\\n"
       << "  for [j=1:n] 'traj.dat' using 1:(column(" << node_col << ")==0 ? column(" << first - 1
       << "+j) : NaN) with points pt 7 ps 0.45 lc j notitle";
    if (result.midpoints)
      gp << ", \\\n  for [j=1:n] 'traj.dat' using 1:(column(" << node_col << ")==1 ? column(" << first - 1
         << "+j) : NaN) with points pt 6 ps 0.5 lc j notitle";
    gp << "\n";
  }
  gp << "unset multiplot\n";
  writeText(dir / "trajectory.gp", gp.str());
}

// When the poses are drawn: animation frames every `delay` centiseconds of trajectory time (real
// time playback, slower when the trajectory is long) ending on the last pose, and the snapshots.
struct PoseTimes {
  int delay = 4;  // centiseconds
  double dt = 0.04;
  std::vector<double> frames, snapshots;
};
// A trajectory longer than PlotOptions::max_span is refused before anything is drawn.
void checkSpan(const oc::Trajectory& d, const std::string& source) {
  const double t0 = d.t[0], t1 = d.t[d.t.size() - 1], span = t1 - t0;
  if (span <= PlotOptions::max_span) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, ": the rows span %.6g s (t = %.6g to %.6g s); armopt plot draws at most %.0e s", span,
                t0, t1, PlotOptions::max_span);
  throw std::invalid_argument(source + buf +
                              " (28 h: beyond it a frame of the animation would outlast what a GIF can hold)");
}

PoseTimes poseTimes(double t0, double t1, const PlotOptions& o) {
  PoseTimes p;
  const double span = t1 - t0;  // at most kMaxPlotSpan (checkedSpan)
  // The smallest delay (cs) with span / delay + 1 <= max_frames, in closed form.
  const int max_frames = std::max(2, o.max_frames);
  const double needed = std::ceil(span * 100.0 / (max_frames - 1) * (1.0 - 1e-12));
  p.delay = std::max(std::max(1, o.gif_delay_cs), static_cast<int>(needed));
  p.dt = p.delay / 100.0;
  const long count = static_cast<long>(std::floor((span + 1e-9 * std::max(1.0, span)) / p.dt)) + 1;
  for (long k = 0; k < count; ++k) p.frames.push_back(std::min(t0 + static_cast<double>(k) * p.dt, t1));
  if (p.frames.back() < t1 - 1e-9 * std::max(1.0, span)) p.frames.push_back(t1);
  const int snapshots = std::max(2, o.snapshots);
  for (int s = 0; s < snapshots; ++s) p.snapshots.push_back(t0 + span * s / (snapshots - 1));
  return p;
}

// One file per pose: each prism face is a 2 x 2 pm3d surface (datasets split by two blank lines);
// the 4th column picks the link's colour from the palette.
void writePose(const fs::path& path, const ArmPose& pose, int n) {
  std::ostringstream f;
  for (int i = 0; i < n; ++i) {
    const auto& c = pose.boxes[i];
    for (int axis = 0; axis < 3; ++axis) {
      const int b = 1 << ((axis + 1) % 3), cbit = 1 << ((axis + 2) % 3);
      for (int side = 0; side < 2; ++side) {
        const int base = side ? (1 << axis) : 0;
        for (int sb = 0; sb < 2; ++sb) {
          for (int sc = 0; sc < 2; ++sc) {
            const Eigen::Vector3d p = c.col(base | (sb ? b : 0) | (sc ? cbit : 0));
            f << num(p.x()) << ' ' << num(p.y()) << ' ' << num(p.z()) << ' ' << i << '\n';
          }
          f << '\n';
        }
        f << '\n';
      }
    }
  }
  writeText(path, f.str());
}

std::string skeletonBlock(const ArmPose& pose) {
  std::ostringstream s;
  for (const auto& p : pose.skeleton) s << num(p.x()) << ' ' << num(p.y()) << ' ' << num(p.z()) << '\n';
  return s.str();
}

// The pose files of every frame and snapshot, the skeletons and the tip's path.
void writePoseFiles(const fs::path& dir, const ad::Model& model, const oc::Trajectory& d, const PoseTimes& times) {
  const int n = model.nq();
  ad::Data data(model);
  std::ostringstream skel, tip;
  std::string snap_skel;
  for (std::size_t k = 0; k < times.frames.size(); ++k) {
    const ArmPose pose = armPose(model, data, arm_optimal_control::interpolateJointAngles(d, times.frames[k]));
    writePose(dir / ("f" + std::to_string(k) + ".dat"), pose, n);
    skel << skeletonBlock(pose) << "\n\n";
    const Eigen::Vector3d& p = pose.skeleton.back();
    tip << num(p.x()) << ' ' << num(p.y()) << ' ' << num(p.z()) << '\n';
  }
  for (std::size_t s = 0; s < times.snapshots.size(); ++s) {
    const ArmPose pose = armPose(model, data, arm_optimal_control::interpolateJointAngles(d, times.snapshots[s]));
    writePose(dir / ("s" + std::to_string(s) + ".dat"), pose, n);
    snap_skel += skeletonBlock(pose) + "\n\n";
  }
  writeText(dir / "skel.dat", skel.str());
  writeText(dir / "snap_skel.dat", snap_skel);
  writeText(dir / "tip.dat", tip.str());
}

// The scene every 3-D picture shares (view, ranges, palette) and its decorations.
void writeSceneScripts(const fs::path& dir, const ad::Model& model) {
  const int n = model.nq();
  // Fixed axes for every frame: the arm's reach around joint 1 (which never moves), the floor at
  // z = 0 unless the arm goes below it.
  ArmBounds bounds = armBounds(model);
  const double zfloor = std::min(0.0, bounds.lo.z());
  // A square floor (the x and y ranges as wide as the wider of them), so that a planar arm is not
  // drawn in a slit.
  const double half = 0.5 * std::max(bounds.hi.x() - bounds.lo.x(), bounds.hi.y() - bounds.lo.y());
  for (int i = 0; i < 2; ++i) {
    const double centre = 0.5 * (bounds.lo[i] + bounds.hi[i]);
    bounds.lo[i] = centre - half;
    bounds.hi[i] = centre + half;
  }
  {
    std::ostringstream sc;
    sc << "set view equal xyz\nset view 62, 32, 1.25\n"
       << "set xrange [" << num(bounds.lo.x()) << ":" << num(bounds.hi.x()) << "]\n"
       << "set yrange [" << num(bounds.lo.y()) << ":" << num(bounds.hi.y()) << "]\n"
       << "set zrange [" << num(zfloor) << ":" << num(bounds.hi.z()) << "]\n"
       << "set xyplane at " << num(zfloor) << "\n"
       << "set pm3d depthorder border lc 'black' lw 0.5\nset pm3d lighting primary 0.3 specular 0.1\n"
       // A discrete palette: link i (column 4) gets band [i, i + 1) of it, one colour, no blending.
       << "unset colorbox\nset cbrange [-0.5:" << n - 0.5 << "]\nset palette defined (";
    for (int i = 0; i < n; ++i) {
      const char* colour = kLinkColours[i % (sizeof kLinkColours / sizeof *kLinkColours)];
      sc << (i ? ", " : "") << i << " '" << colour << "', " << i + 1 << " '" << colour << "'";
    }
    sc << ")\nunset key\n";
    writeText(dir / "scene.gp", sc.str());
    // Decorations of the animation, of the filmstrip's small panes, and none (for the overlay).
    writeText(dir / "decor.gp",
              "set border 31\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset zlabel 'z (m)' rotate parallel\n"
              "set xtics\nset ytics\nset ztics\nset tics scale 1\nset grid xtics ytics\n");
    writeText(dir / "strip_decor.gp",
              "set border 31\nunset xlabel\nunset ylabel\nunset zlabel\nset xtics format '' scale 0\n"
              "set ytics format '' scale 0\nset ztics format '' scale 0\nset grid xtics ytics\n");
    // The overlay keeps the tic labels, axis labels and title (drawn again in the same place, outside
    // the box) so that gnuplot computes the same margins and the two plots line up; only the lines
    // that would cross the prisms go.
    writeText(dir / "bare.gp", "unset grid\nset border 0\nset tics scale 0\n");
  }
}

// The animation and the filmstrip.
void writeAnimationScripts(const fs::path& dir, const PoseTimes& times, const PlotOptions& o) {
  const int frames = static_cast<int>(times.frames.size()), snapshots = static_cast<int>(times.snapshots.size());
  const int delay = times.delay;
  const double dt = times.dt;
  const std::vector<double>& frame_t = times.frames;
  const std::vector<double>& snap_t = times.snapshots;
  // gnuplot draws depth-sorted pm3d faces after every line of the same plot, which would hide the
  // skeleton inside the prisms: it is drawn by a second, bare plot on top (same view and ranges),
  // so the joints show through as an x-ray stick figure.
  auto drawPose = [](const std::string& pose_file, const std::string& skel_file, int index, double t,
                   const std::string& decor, double point_size) {
    char title[64];
    std::snprintf(title, sizeof title, "t = %.2f s", t);
    return "load '" + decor + "'\nset title '" + title + "'\nsplot '" + pose_file +
           "' using 1:2:3:4 with pm3d, 'tip.dat' using 1:2:3 with lines lw 1 lc '#d62728'\nload 'bare.gp'\nsplot '" +
           skel_file + "' index " + std::to_string(index) +
           " using 1:2:3 with linespoints lw 1.5 lc 'black' pt 7 ps " + num(point_size) + "\n";
  };
  {
    std::ostringstream gp;
    gp << "set terminal gif animate delay " << delay << " loop 0 optimize size 720,640 font 'DejaVuSans,11'\n"
       << "set output 'arm.gif'\nload 'scene.gp'\n";
    const int hold = static_cast<int>(std::lround(std::max(0.0, o.hold_end) / dt));
    for (int k = 0; k < frames + hold; ++k) {
      const int f = std::min(k, frames - 1);  // a multiplot is one frame of the animation
      std::string data = "f";  // appended, not "f" + ...: GCC 12 warns falsely (-Wrestrict) on that
      data += std::to_string(f) + ".dat";
      gp << "set multiplot\n" << drawPose(data, "skel.dat", f, frame_t[f], "decor.gp", 1.2) << "unset multiplot\n";
    }
    writeText(dir / "arm.gp", gp.str());
  }
  {
    std::ostringstream gp;
    gp << "set terminal pngcairo size " << 320 * snapshots << ",380 font 'Sans,10' noenhanced\n"
       << "set output 'filmstrip.png'\nload 'scene.gp'\nset view 62, 32, 1.3\nset multiplot\n"
       << "set size " << num(1.0 / snapshots) << ",1\n";
    for (int s = 0; s < snapshots; ++s)
      gp << "set origin " << num(static_cast<double>(s) / snapshots) << ",0\n"
         << drawPose("s" + std::to_string(s) + ".dat", "snap_skel.dat", s, snap_t[s], "strip_decor.gp", 0.6);
    gp << "unset multiplot\n";
    writeText(dir / "filmstrip.gp", gp.str());
  }
}

// Into out_dir: copy every picture beside its final name first, then rename them all, so a
// failure part-way leaves no picture (and no directory that was not there before).
void publishPictures(const fs::path& dir, const fs::path& out, const std::string& out_dir,
                     const std::vector<std::pair<std::string, std::string>>& jobs) {
  std::error_code ec;
  const bool created = !fs::is_directory(out, ec);
  if (created && !fs::create_directory(out, ec))
    throw std::runtime_error("--out " + out_dir + ": cannot create the directory (" + ec.message() + ")");
  std::vector<fs::path> staged;
  try {
    for (const auto& job : jobs) {
      const fs::path part = out / ("." + job.second + ".part-" + std::to_string(::getpid()));
      staged.push_back(part);
      fs::copy_file(dir / job.second, part, fs::copy_options::overwrite_existing);
    }
    for (std::size_t i = 0; i < jobs.size(); ++i) fs::rename(staged[i], out / jobs[i].second);
  } catch (const fs::filesystem_error& e) {
    for (const auto& p : staged) fs::remove(p, ec);
    if (created) fs::remove(out, ec);
    throw std::runtime_error("--out " + out_dir + ": cannot write the pictures (" + e.code().message() + ")");
  }
}

}  // namespace

namespace {

// The poses, the scenes, gnuplot on every script, then the pictures into out_dir (all or none);
// `series` is the time-series picture the caller's script in `dir` draws.
void render(const ad::Model& model, const oc::Trajectory& d, const fs::path& dir, const fs::path& out,
            const std::string& out_dir, const std::string& gnuplot, const std::string& series,
            const PlotOptions& options, PlotResult& result) {
  const PoseTimes times = poseTimes(d.t[0], d.t[d.t.size() - 1], options);
  writePoseFiles(dir, model, d, times);
  writeSceneScripts(dir, model);
  writeAnimationScripts(dir, times, options);
  const std::string script = fs::path(series).replace_extension(".gp").string();
  const std::vector<std::pair<std::string, std::string>> jobs = {
      {script, series}, {"arm.gp", "arm.gif"}, {"filmstrip.gp", "filmstrip.png"}};
  std::error_code ec;
  for (const auto& [file, picture] : jobs) {
    runGnuplot(gnuplot, dir, file);
    if (fs::file_size(dir / picture, ec) == 0 || ec)
      throw std::runtime_error("gnuplot made no " + picture + " from " + file);
  }
  publishPictures(dir, out, out_dir, jobs);
  for (const auto& job : jobs) result.files.push_back((out / job.second).string());
  result.frames = static_cast<int>(times.frames.size());
  result.frame_seconds = times.dt;
}

// tracking.png: per panel, each joint's log column (solid) and its reference (dashed, same
// colour); `ref` holds q_ref, qd_ref, u_ff per row.
void writeTrackingScript(const fs::path& dir, const oc::Trajectory& d, const Eigen::MatrixXd& ref, int n,
                         const std::string& source) {
  const int rows = static_cast<int>(d.t.size());
  const TimeAxis axis = timeAxis(d.t[0], d.t[rows - 1]);
  std::ostringstream dat;
  for (int r = 0; r < rows; ++r) {
    dat << num(d.t[r] - axis.offset);
    for (int j = 0; j < 2 * n; ++j) dat << ' ' << num(d.x(j, r));
    for (int j = 0; j < n; ++j) dat << ' ' << num(d.u(j, r));
    for (int j = 0; j < 3 * n; ++j) dat << ' ' << num(ref(r, j));
    dat << '\n';
  }
  writeText(dir / "tracking.dat", dat.str());
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,1000 font 'Sans,10' noenhanced\nset output 'tracking.png'\n"
     << "set multiplot layout 3,1 title "
     << quoted(fs::path(source).filename().string() + ": closed-loop log (solid) against its reference (dashed)")
     << "\nset grid\nset key outside right top\nset lmargin 10\nset rmargin 14\n"
     << "set xrange [" << num(d.t[0] - axis.offset) << ":" << num(d.t[rows - 1] - axis.offset) << "]\nn = " << n
     << "\n";
  const char* labels[] = {"q (rad)", "qd (rad/s)", "u (N m)"};
  const char* names[] = {"q", "qd", "u"};
  const char* refs[] = {"_ref", "_ref", "_ff"};
  for (int panel = 0; panel < 3; ++panel) {
    const int own = 1 + panel * n, theirs = 1 + (3 + panel) * n;  // column before joint 1's
    gp << "set ylabel '" << labels[panel] << "'\n";
    if (panel == 2) gp << "set xlabel " << quoted(axis.label) << "\n";
    gp << "plot for [j=1:n] 'tracking.dat' using 1:(column(" << own << "+j)) with lines lw 1.5 lc j title sprintf('"
       << names[panel] << "%d', j), \\\n  for [j=1:n] 'tracking.dat' using 1:(column(" << theirs
       << "+j)) with lines lw 1.2 dt 2 lc j title sprintf('" << names[panel] << "%d" << refs[panel] << "', j)\n";
  }
  gp << "unset multiplot\n";
  writeText(dir / "tracking.gp", gp.str());
}

}  // namespace

PlotResult plotTrajectory(const ad::Model& model, const oc::Trajectory& d, const std::string& source,
                          const std::string& out_dir, const PlotOptions& options) {
  if (d.u.rows() != model.nq() || d.x.rows() != 2 * model.nq())
    throw std::invalid_argument("the trajectory has " + std::to_string(d.u.rows()) + " joints, the model " +
                                std::to_string(model.nq()));
  // Everything that can be checked before gnuplot runs is checked first.
  checkSpan(d, source);
  const fs::path out = checkedOutputDirectory(out_dir);
  const std::string gnuplot = findGnuplot(options.gnuplot);
  const int rows = static_cast<int>(d.t.size());
  PlotResult result;
  for (int r = 0; r < rows; ++r) (nodeOf(d, r) ? result.midpoints : result.knots)++;
  TempDir tmp;
  writeTimeSeriesScript(tmp.path(), d, model.nq(), source, result);
  render(model, d, tmp.path(), out, out_dir, gnuplot, "trajectory.png", options, result);
  return result;
}

bool isTrackingLog(const core::Table& table) {
  return table.has("q1_ref") && table.has("qd1_ref") && table.has("u1_ff");
}

PlotResult plotTrackingLog(const ad::Model& model, const oc::Trajectory& motion, const core::Table& log,
                           const std::string& source, const std::string& out_dir, const PlotOptions& options) {
  const int n = model.nq();
  if (motion.u.rows() != n || motion.x.rows() != 2 * n || motion.t.size() != log.rows())
    throw std::invalid_argument("the log's motion has " + std::to_string(motion.u.rows()) + " joints and " +
                                std::to_string(motion.t.size()) + " rows, the model " + std::to_string(n) +
                                " joints and the table " + std::to_string(log.rows()) + " rows");
  Eigen::MatrixXd ref(log.rows(), 3 * n);
  const char* prefixes[] = {"q", "qd", "u"};
  const char* suffixes[] = {"_ref", "_ref", "_ff"};
  for (int block = 0; block < 3; ++block)
    for (int j = 1; j <= n; ++j) {
      std::string name = prefixes[block];
      name += std::to_string(j);
      name += suffixes[block];
      ref.col(block * n + j - 1) = log.column(name);  // names the file and the column when absent
    }
  checkSpan(motion, source);
  const fs::path out = checkedOutputDirectory(out_dir);
  const std::string gnuplot = findGnuplot(options.gnuplot);
  PlotResult result;
  result.knots = static_cast<int>(motion.t.size());
  TempDir tmp;
  writeTrackingScript(tmp.path(), motion, ref, n, source);
  render(model, motion, tmp.path(), out, out_dir, gnuplot, "tracking.png", options, result);
  return result;
}

}  // namespace armopt::app
