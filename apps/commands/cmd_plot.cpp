// `armopt plot --traj traj.csv [--model M] --out DIR [--json]`
//
// Pictures of a trajectory CSV (columns t, q1..qn, qd1..qdn, u1..un, optional node, found by name):
// DIR/trajectory.png (q, qd and u against time, every row in time order, knots and midpoints
// marked), DIR/arm.gif (the arm in 3-D, real-time playback) and DIR/filmstrip.png (a few poses side
// by side). A closed-loop log of `armopt track` (its q1_ref, qd1_ref, u1_ff columns say so) gets
// DIR/tracking.png instead of trajectory.png: each joint's q, qd, u against the reference's. Drawn
// by gnuplot (Debian package gnuplot-nox); all three are written or none.
#include "armopt/app/command.hpp"
#include "armopt/app/plot.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

namespace {

namespace ad = armopt::dynamics;

struct PlotCliOptions {
  std::string traj;
  std::string columns;
  std::string model;
  std::string out;
};

// A closed-loop log of `armopt track`: q, qd, u against the reference, and the plant's motion.
int runPlotTrackingLog(const PlotCliOptions& o, const ad::Model& model, const armopt::core::Table& log,
                       const armopt::core::CsvOptions& csv, const armopt::app::GlobalOptions& global) {
  // The plant's motion by the trajectory reader (its checks: rows, times, the arm's size).
  const armopt::optimal_control::Trajectory motion = armopt::arm_optimal_control::readTrajectory(o.traj, model.nq(), csv);
  const armopt::app::PlotResult r = armopt::app::plotTrackingLog(model, motion, log, o.traj, o.out);
  const double span = motion.t[motion.t.size() - 1] - motion.t[0];
  if (global.json) {
    armopt::app::printJson({{"kind", "closed-loop log"},
                            {"files", r.files},
                            {"rows", log.rows()},
                            {"duration", span},
                            {"frames", r.frames},
                            {"frame_seconds", r.frame_seconds}});
    return 0;
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: closed-loop log, %d rows, %.6g s, model %s (%d joints)\n", o.traj.c_str(),
                log.rows(), span, model.name.c_str(), model.nq());
  std::cout << buf << "wrote " << r.files[0] << " (q, qd, u against q_ref, qd_ref, u_ff)\n";
  std::snprintf(buf, sizeof buf, " (%d frames, one every %.3g s, played in real time)\n", r.frames, r.frame_seconds);
  std::cout << "wrote " << r.files[1] << buf << "wrote " << r.files[2] << " (snapshots of the arm)" << std::endl;
  return 0;
}

int runPlot(const PlotCliOptions& o, const armopt::app::GlobalOptions& global) {
  // The trajectory CSV does not name its model: without --model it is the default arm.
  const ad::Model model = o.model.empty() ? ad::defaultArm() : ad::loadModel(o.model);
  const armopt::core::CsvOptions csv = armopt::app::csvOptions(o.columns);
  if (const armopt::core::Table table = armopt::core::readCsv(o.traj, csv); armopt::app::isTrackingLog(table))
    return runPlotTrackingLog(o, model, table, csv, global);
  const armopt::optimal_control::Trajectory data = armopt::arm_optimal_control::readTrajectory(o.traj, model.nq(), csv);
  const armopt::app::PlotResult r = armopt::app::plotTrajectory(model, data, o.traj, o.out);
  const double span = data.t[data.t.size() - 1] - data.t[0];
  if (global.json) {
    armopt::app::printJson({{"kind", "trajectory"},
                            {"files", r.files},
                            {"rows", static_cast<int>(data.t.size())},
                            {"knots", r.knots},
                            {"midpoints", r.midpoints},
                            {"duration", span},
                            {"frames", r.frames},
                            {"frame_seconds", r.frame_seconds}});
    return 0;
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %d rows (%d knots, %d midpoints), %.6g s, model %s (%d joints)\n",
                o.traj.c_str(), static_cast<int>(data.t.size()), r.knots, r.midpoints, span, model.name.c_str(), model.nq());
  std::cout << buf;
  std::cout << "wrote " << r.files[0] << " (q, qd, u against time)\n";
  std::snprintf(buf, sizeof buf, " (%d frames, one every %.3g s of trajectory time, played in real time)\n", r.frames,
                r.frame_seconds);
  std::cout << "wrote " << r.files[1] << buf;
  std::cout << "wrote " << r.files[2] << " (snapshots of the arm)" << std::endl;
  return 0;
}

std::function<int()> setupPlot(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<PlotCliOptions>();
  CLI::App* sub = parent.add_subcommand(
      "plot", "Pictures of a trajectory: q, qd, u against time (PNG), the arm in 3-D (GIF) and a filmstrip (PNG)");
  sub->add_option("--traj", o->traj,
                  "trajectory CSV (columns t, q1..qn, qd1..qdn, u1..un, optional node), e.g. from armopt optimize; "
                  "or a closed-loop log of armopt track (with q1_ref.., qd1_ref.., u1_ff..): then tracking.png "
                  "instead of trajectory.png, each joint against its reference")
      ->required()
      ->type_name("traj.csv");
  sub->add_option("--model", o->model, "model file (JSON) the trajectory belongs to; default: the default arm")
      ->type_name("M.json");
  sub->add_option("--out", o->out,
                  "output directory (created if missing; its parent must exist): trajectory.png, arm.gif, "
                  "filmstrip.png, written all or none")
      ->required()
      ->type_name("DIR");
  armopt::app::addColumnsOption(*sub, o->columns);
  armopt::app::addJsonFlag(*sub, global);
  sub->footer(
      "The animation shows the arm every 0.04 s of trajectory time (25 frames per second; longer delays for "
      "trajectories over a minute), q interpolated by cubic Hermite between rows with qd as the slope, which on "
      "a Hermite-Simpson trajectory is the transcription's own cubic. Needs gnuplot (Debian package gnuplot-nox; "
      "ARMOPT_GNUPLOT overrides the executable).\n");
  return [o, &global] { return runPlot(*o, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("plot", setupPlot);
