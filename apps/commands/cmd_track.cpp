// `armopt track --problem P --traj T.csv [--plant PLANT.json] --out LOG.csv --summary S.json
//  [--controller tvlqr|lqr|open-loop|pd|mpc] [--rate HZ] [--hold S] [--q D] [--r D] [--qf D] [--kp D]
//  [--kd D] [--noise-q S] [--noise-qd S] [--delay K] [--sense x|q] [--kalman-sigma-q S]
//  [--kalman-sigma-u S] [--seed N] [--monte-carlo N
//  [--spread density=S,friction=S | --from-fit FIT.json]] [--success-tol TOL] [--threads T]
//  [--gains-out F.csv|F.json] [--mpc-rate HZ] [--horizon S] [--mpc-budget wall-clock|iterations]
//  [--mpc-iterations N] [--json]`
//
// An optimized trajectory tracked on a plant (control::track): parses the options, runs the one
// library call, writes the log, the summary and the gains, prints the report (or the summary with
// --json). D is a comma-separated diagonal; one number broadcasts.
#include "armopt/app/command.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/control/track.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"

#include <cstdint>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace {

namespace ac = armopt::control;
namespace aoc = armopt::arm_optimal_control;

struct TrackArgs {
  std::string problem, traj, plant, out, summary, gains_out;
  std::string controller = "tvlqr";
  std::string q, r, qf, kp, kd, spread, from_fit, sense = "x", mpc_budget;
  ac::TrackOptions options;
};

Eigen::VectorXd list(const std::string& text, const char* what) {
  return text.empty() ? Eigen::VectorXd() : armopt::core::parseNumberList(text, what);
}

int runTrack(TrackArgs& a, const armopt::app::GlobalOptions& global) {
  using armopt::app::NamedFile;
  ac::TrackOptions& o = a.options;
  o.controller = ac::parseTrackController(a.controller);
  if (!a.mpc_budget.empty()) o.mpc_budget = ac::parseMpcBudget(a.mpc_budget);
  o.sense = ac::parseSensing(a.sense);
  o.q_diagonal = list(a.q, "--q");
  o.r_diagonal = list(a.r, "--r");
  o.qf_diagonal = list(a.qf, "--qf");
  o.kp = list(a.kp, "--kp");
  o.kd = list(a.kd, "--kd");
  if (!a.spread.empty()) o.spread = ac::parsePlantSpread(a.spread);
  o.from_fit = a.from_fit;
  o.export_gains = !a.gains_out.empty();
  if (o.export_gains) ac::requireGainsPath(a.gains_out);
  for (const auto& [option, path] : {std::pair{"--out", a.out}, {"--summary", a.summary}, {"--gains-out", a.gains_out}})
    if (!path.empty()) armopt::app::requireOutputPath(path, option);
  const aoc::ArmProblem problem = aoc::loadProblem(a.problem);
  std::vector<NamedFile> inputs{{"--problem", a.problem}, {"--traj", a.traj}, {"--plant", a.plant},
                                {"--from-fit", a.from_fit}};
  if (problem.model_source != "inline") inputs.push_back({"the problem's model", problem.model_source});
  armopt::app::requireDistinctFiles(inputs, {{"--out", a.out}, {"--summary", a.summary}, {"--gains-out", a.gains_out}});
  const armopt::optimal_control::Trajectory trajectory = aoc::readTrajectory(a.traj, problem.joints());
  const armopt::dynamics::Model plant = a.plant.empty() ? problem.model : armopt::dynamics::loadModel(a.plant);

  const ac::TrackResult result = ac::track(problem, trajectory, plant, o);

  ac::writeClosedLoopLog(a.out, result.nominal.log);
  armopt::core::writeFileAtomically(a.summary, ac::trackSummaryJson(result).dump(2) + "\n");
  if (o.export_gains) ac::writeTrackGains(a.gains_out, result);
  if (global.json)
    armopt::app::printJson(ac::trackSummaryJson(result));
  else
    std::cout << ac::trackReport(result) << std::flush;
  return 0;
}

std::function<int()> setupTrack(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto a = std::make_shared<TrackArgs>();
  ac::TrackOptions& o = a->options;
  CLI::App* sub = parent.add_subcommand(
      "track", "track an optimized trajectory on a plant in closed loop (TVLQR, LQR, PD, MPC or open loop), "
               "optionally over Monte Carlo plants");
  sub->add_option("--problem", a->problem, "problem file the trajectory was optimized for (JSON)")
      ->required()
      ->type_name("P.json");
  sub->add_option("--traj", a->traj, "trajectory CSV of armopt optimize for that problem")->required()->type_name("T.csv");
  sub->add_option("--plant", a->plant, "model file of the arm being controlled; default: the problem's model")
      ->type_name("PLANT.json");
  sub->add_option("--out", a->out, "closed-loop log CSV, one row per controller tick (the nominal plant's run)")
      ->required()
      ->type_name("LOG.csv");
  sub->add_option("--summary", a->summary, "summary JSON (errors, saturation, effort, loads, Monte Carlo)")
      ->required()
      ->type_name("S.json");
  sub->add_option("--controller", a->controller, "tvlqr, lqr, open-loop, pd or mpc")
      ->capture_default_str()
      ->type_name("NAME");
  sub->add_option("--rate", o.rate, "controller rate (Hz), zero-order hold")->capture_default_str()->type_name("HZ");
  sub->add_option("--hold", o.hold, "seconds held at the final state after the trajectory")
      ->capture_default_str()
      ->type_name("S");
  sub->add_option("--q", a->q, "diagonal of the per-step Q (2n entries or 1); default 100 per angle, 1 per velocity")
      ->type_name("D");
  sub->add_option("--r", a->r, "diagonal of the per-step R (n entries or 1); default 1")->type_name("D");
  sub->add_option("--qf", a->qf, "diagonal of TVLQR's terminal weight; default: the hold's infinite-horizon S")
      ->type_name("D");
  sub->add_option("--kp", a->kp, "PD stiffness per joint (N m/rad, n entries or 1); default 50")->type_name("D");
  sub->add_option("--kd", a->kd, "PD damping per joint (N m s/rad, n entries or 1); default 10")->type_name("D");
  sub->add_option("--noise-q", o.sigma_q, "sensor noise on q, standard deviation (rad)")
      ->capture_default_str()
      ->type_name("S");
  sub->add_option("--noise-qd", o.sigma_qd, "sensor noise on qd, standard deviation (rad/s)")
      ->capture_default_str()
      ->type_name("S");
  sub->add_option("--delay", o.delay, "whole controller periods between a measurement and its command")
      ->capture_default_str()
      ->type_name("K");
  sub->add_option("--sense", a->sense,
                  "x: the whole state is measured; q: angles only, the controller runs on a Kalman filter's estimate "
                  "(the planning model's period map along the reference; not with open-loop or --noise-qd)")
      ->capture_default_str()
      ->type_name("x|q");
  sub->add_option_function<double>(
         "--kalman-sigma-q", [&o](const double& v) { o.kalman_sigma_q = v; },
         "--sense q: the angle noise the filter assumes (rad, standard deviation; default 1e-3)")
      ->type_name("S");
  sub->add_option_function<double>(
         "--kalman-sigma-u", [&o](const double& v) { o.kalman_sigma_u = v; },
         "--sense q: the unknown torque per joint the filter allows for (N m, standard deviation; default 2): "
         "larger follows the angles more, smaller the model")
      ->type_name("S");
  sub->add_option("--seed", o.seed, "seed of the sensor noise; Monte Carlo plant i draws from seed + i")
      ->capture_default_str()
      ->type_name("N");
  sub->add_option("--monte-carlo", o.monte_carlo, "also run N plants drawn from --spread or --from-fit")
      ->type_name("N");
  sub->add_option("--spread", a->spread,
                  "relative standard deviations of the Monte Carlo plants around --plant (truncated to 0.5..1.5x); "
                  "default density=0.05,friction=0.2, a key left out is not varied")
      ->type_name("density=S,friction=S");
  sub->add_option("--from-fit", a->from_fit,
                  "draw the Monte Carlo plants from an armopt identify fit (estimates, std, correlation)")
      ->type_name("FIT.json");
  sub->add_option("--success-tol", o.success_tolerance, "success: final error after the hold <= this (rad)")
      ->capture_default_str()
      ->type_name("TOL");
  sub->add_option("--threads", o.threads,
                  "Monte Carlo threads (0: all cores; the result does not depend on it); MPC runs serially (Ipopt "
                  "with Debian's sequential MUMPS is not thread-safe): 1 only")
      ->capture_default_str()
      ->type_name("T");
  sub->add_option("--gains-out", a->gains_out, "write the TVLQR gains (K_k, S_k, x_ref, u_ff per tick), CSV or JSON "
                                               "by extension")
      ->type_name("F");
  sub->add_option_function<double>(
         "--mpc-rate", [&o](const double& v) { o.mpc_rate = v; },
         "MPC re-solve rate (Hz; default 20); --rate must be a whole multiple of it")
      ->type_name("HZ");
  sub->add_option_function<double>(
         "--horizon", [&o](const double& v) { o.horizon = v; },
         "MPC horizon (s; default 1), a whole number of re-solve periods")
      ->type_name("S");
  sub->add_option("--mpc-budget", a->mpc_budget,
                  "MPC: wall-clock (a re-solve over the period overruns and keeps the previous plan) or iterations "
                  "(only the iteration cap counts: reproducible); default wall-clock")
      ->type_name("B");
  sub->add_option_function<int>(
         "--mpc-iterations", [&o](const int& v) { o.mpc_iterations = v; },
         "MPC: Ipopt iterations per re-solve (default 20); a re-solve that needs more overruns")
      ->type_name("N");
  armopt::app::addJsonFlag(*sub, global);
  sub->footer(
      "The exit code is 0 when the run completes, whatever its success, and 1 for bad input. Formats: docs/formats.md "
      "(\"Closed-loop log\", \"Closed-loop summary JSON\", \"TVLQR gains\").\n");
  return [a, &global] { return runTrack(*a, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("track", setupTrack);
