// Pictures of a trajectory (`armopt plot`): a PNG of q, qd and u against time, a GIF animation of
// the arm in 3-D and a filmstrip PNG of a few poses side by side, drawn by gnuplot.
//
// gnuplot (Debian package gnuplot-nox, installed by scripts/install-deps) renders the pictures in a
// temporary directory; they are moved into the output directory only when every one of them has
// been made, so a failure leaves nothing behind. ARMOPT_PLOT_KEEP=1 keeps that directory (its
// gnuplot scripts and data, to tweak a picture by hand) and names it on stderr.
#pragma once

#include "armopt/core/io.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/optimal_control/problem.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace armopt::app {

struct ArmPose {
  std::vector<Eigen::Vector3d> skeleton;          // joint 1, ..., joint n, tip of link n
  std::vector<Eigen::Matrix<double, 3, 8>> boxes;  // corners of each link's prism, corner k at
                                                    // offsets (+-dx, +-dy, +-dz)/2 by bits 0, 1, 2 of k
};
ArmPose armPose(const dynamics::Model& model, dynamics::Data& data, const Eigen::VectorXd& q);

// A box holding every point of the arm in every configuration (the prisms and the tip), from the
// model alone: the axes of the animation are fixed from it. Joint 1 turns about a fixed line, so
// the arm lies in a cylinder about that line: link 1 and joint 2 at fixed distances from it, the
// rest within the summed link lengths beyond joint 2.
struct ArmBounds {
  Eigen::Vector3d lo, hi;
};
ArmBounds armBounds(const dynamics::Model& model);

struct PlotOptions {
  int gif_delay_cs = 4;      // GIF frame delay in 1/100 s: 4 = 25 frames per second of trajectory time
  int max_frames = 1500;     // longer trajectories get a longer delay (still real time)
  double hold_end = 0.5;     // seconds the last pose is held before the GIF loops
  int snapshots = 6;         // poses in the filmstrip
  std::string gnuplot;       // the gnuplot executable; empty: $ARMOPT_GNUPLOT, else gnuplot on $PATH
  // Longest span of rows drawn (s); longer is refused with std::invalid_argument. 1e5 s (28 h,
  // also the span limit of an identification log): max_frames frames of it last 67 s each, and a
  // GIF frame's delay field holds at most 655.35 s, so far longer spans cannot play at all.
  static constexpr double max_span = 1e5;
};

struct PlotResult {
  std::vector<std::string> files;  // written, in the output directory
  int frames = 0;                  // distinct poses in the GIF
  double frame_seconds = 0.0;      // trajectory time between frames
  int knots = 0, midpoints = 0;
};

// The gnuplot executable, or std::runtime_error naming the Debian package to install.
std::string findGnuplot(const std::string& hint = "");

// Writes out_dir/trajectory.png, out_dir/arm.gif and out_dir/filmstrip.png. out_dir is created
// when missing (its parent must exist), and only once gnuplot has made all three pictures.
PlotResult plotTrajectory(const dynamics::Model& model, const optimal_control::Trajectory& trajectory,
                          const std::string& source, const std::string& out_dir,
                          const PlotOptions& options = {});

// A closed-loop log of `armopt track` (docs/formats.md, "Closed-loop log"): a table with the
// reference's columns q1_ref, qd1_ref and u1_ff besides t, q.., qd.., u...
bool isTrackingLog(const core::Table& table);
// Writes out_dir/tracking.png (each joint's q against q_ref, qd against qd_ref and u against
// u_ff, in three panels, the reference dashed in the joint's colour), and arm.gif and
// filmstrip.png of the plant's motion, all or none as plotTrajectory. `motion` is the log's
// t, q, qd, u (readTrajectory of the file), `log` the same file as readCsv's table, for the
// reference's columns; one of joints 1..n missing is refused by name.
PlotResult plotTrackingLog(const dynamics::Model& model, const optimal_control::Trajectory& motion,
                           const core::Table& log, const std::string& source, const std::string& out_dir,
                           const PlotOptions& options = {});

}  // namespace armopt::app
