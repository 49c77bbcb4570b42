// armopt optimize --problem P.json --out traj.csv [--summary S.json] [--starts K] [--guess G.csv]
//                 [--no-duals] [--ipopt KEY=VALUE]... [--verbose] [--json]
//
// Solves the trajectory optimization problem of a problem file (docs/formats.md, "Problem file") and
// writes the trajectory CSV, beside it the multipliers (traj.duals.json, unless --no-duals; Ipopt
// only) so that a warm start from traj.csv stays at its optimum, and, when asked, the summary
// JSON. Prints status, cost, iterations, local error and time (or, with --json, the summary on
// stdout).
//
// Exit codes: 0 solved; 3 the solver did not succeed (infeasible, iteration limit, ...): the last
// iterate and the summary (success: false) are still written, whole, for inspection, and stderr
// says so in one line; 1 bad input (problem file, guess, options) — nothing is written.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/app/command.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/core/io.hpp"

namespace {

using namespace armopt::app;
using namespace armopt::arm_optimal_control;

struct OptimizeArgs {
  std::string problem, out, summary, guess;
  std::string columns;
  int starts = 1;
  int threads = 0;
  unsigned seed = 0;
  bool verbose = false;
  bool no_duals = false;
  std::vector<std::string> ipopt;
};

int run(const OptimizeArgs& a, const GlobalOptions& global) {
  OptimizeOptions o;
  o.starts = a.starts;
  o.threads = a.threads;
  o.seed = a.seed;
  for (const std::string& kv : a.ipopt) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == kv.size())
      throw std::invalid_argument("--ipopt expects KEY=VALUE, got \"" + kv + "\"");
    o.ipopt_options.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
  }
  // Before a possibly long solve: the output directories must exist.
  for (const std::string* f : {&a.out, &a.summary}) {
    if (f->empty()) continue;
    const std::filesystem::path dir = std::filesystem::path(*f).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw std::invalid_argument("cannot write " + *f + ": directory " + dir.string() + " does not exist");
  }
  const ArmProblem problem = loadProblem(a.problem);
  // Nothing this run reads may be overwritten by what it writes, nor one output by another.
  std::vector<NamedFile> inputs{{"--problem", a.problem}, {"--guess", a.guess}};
  if (problem.model_source != "inline") inputs.push_back({"the problem's model", problem.model_source});
  if (!problem.initial_guess.linear()) {
    inputs.push_back({"the problem's initial_guess", problem.initial_guess.file});
    inputs.push_back({"the initial_guess's duals", dualsPathFor(problem.initial_guess.file)});
  }
  if (!a.guess.empty()) inputs.push_back({"--guess's duals", dualsPathFor(a.guess)});
  requireDistinctFiles(inputs, {{"--out", a.out},
                                {"--out's duals", a.no_duals ? std::string() : dualsPathFor(a.out)},
                                {"--summary", a.summary}});
  armopt::optimal_control::Trajectory guess;
  std::optional<SavedDuals> guess_duals;
  if (!a.guess.empty()) {
    guess = readTrajectory(a.guess, problem.joints(), csvOptions(a.columns));
    o.guess = &guess;
    const std::string dp = dualsPathFor(a.guess);
    if (std::filesystem::exists(dp)) {
      guess_duals = readDuals(dp);
      o.guess_duals = &*guess_duals;
    }
  }
  if (a.verbose) o.progress = [](const std::string& line) { std::cerr << "armopt optimize: " << line << std::endl; };

  const OptimizeReport rep = optimize(problem, o);
  const auto& r = rep.result;
  // An option Ipopt accepted by name and type but refused once solving started is bad input, as
  // one refused up front: nothing is written.
  if (r.status == "Invalid_Option") {
    const auto p = r.detail.find("Ipopt: ");  // Ipopt's own words, when it gave any
    throw std::invalid_argument("Ipopt refused an option (--ipopt or the problem's solver settings) when the solve "
                                "started: " + (p == std::string::npos ? r.detail : r.detail.substr(p + 7)) +
                                "; nothing written");
  }
  const nlohmann::json summary = summaryJson(problem, rep);

  // The files are written whole (temporary name, then rename) even for a failed solve (the
  // duals file then says success: false, and is not used for a warm start).
  if (r.iterate != "none") {
    writeTrajectory(a.out, r.trajectory, problem.joints());
    const bool duals = !a.no_duals && r.lambda.size() == r.constraints && r.constraints > 0;
    if (duals) writeDuals(dualsPathFor(a.out), rep.method, rep.mesh, r);
  }
  if (!a.summary.empty()) armopt::core::writeFileAtomically(a.summary, summary.dump(2) + "\n");

  if (global.json) {
    printJson(summary);
  } else {
    std::cout << optimizeReportText(problem, rep) << std::flush;
  }
  if (!r.success) {
    std::cerr << "armopt optimize: the solve failed: " << r.status << " (" << r.detail << "); "
              << (r.iterate == "none" ? "the solver had no iterate of its own: wrote none"
                                      : "wrote the " + r.iterate + " to " + a.out +
                                            (a.summary.empty() ? "" : " and the summary to " + a.summary) +
                                            " for inspection only")
              << std::endl;
    return 3;
  }
  for (const std::string& w : optimizeWarnings(problem, rep)) std::cerr << "armopt optimize: warning: " << w << std::endl;
  return 0;
}

std::function<int()> setup(CLI::App& parent, GlobalOptions& global) {
  auto* sub = parent.add_subcommand(
      "optimize",
      "Optimal trajectory of the arm by direct collocation (Ipopt or NLopt).\n"
      "Writes the trajectory CSV (t, q.., qd.., u.., node; node 1 = Hermite-Simpson midpoint), beside it the "
      "multipliers (OUT.duals.json, Ipopt; --no-duals to skip) and the summary JSON; prints status, cost, "
      "iterations, local error and time.\n"
      "Warm start: initial_guess {\"file\": \"traj.csv\"} or --guess traj.csv; with traj.duals.json beside it "
      "and the same method and mesh, primal-dual (stays at that optimum in a few iterations), else primal only.\n"
      "local error: the largest over intervals of the max-norm gap (rad, rad/s) between the collocation states "
      "(the next knot and, for Hermite-Simpson, the midpoint) and the true dynamics integrated (Dopri5, rtol "
      "1e-10) from the interval's first knot under the scheme's control interpolant clamped to the bounds. A "
      "warning goes to stderr when it exceeds transcription.tolerance, or 1e-3 when the problem gives none; with "
      "transcription.tolerance the mesh is refined (intervals over it split into the least number of parts that "
      "lands them at half the tolerance, warm-started, primal-dual from the coarser mesh's multipliers when "
      "the interpolated start is close) until it holds or refinement stagnates; the summary's refinements "
      "counts the passes and refinement_stop says why they ended.\n"
      "Exit codes: 0 solved; 3 the solver failed (infeasible, limits): the last iterate and the summary "
      "(success: false) are still written for inspection; 1 bad input (nothing written).");
  auto args = std::make_shared<OptimizeArgs>();
  sub->add_option("--problem", args->problem, "problem file (JSON, docs/formats.md \"Problem file\")")->required();
  sub->add_option("--out", args->out, "trajectory CSV to write")->required();
  sub->add_option("--summary", args->summary, "summary JSON to write");
  sub->add_option("--starts", args->starts,
                  "initial guesses to try, the best successful one is kept: the problem's, then swing-back-first "
                  "ones, then perturbed ones")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--threads", args->threads,
                  "starts solved at once, each in a process of its own (0 = every core, the default); the "
                  "results are those of solving them one by one")
      ->check(CLI::Range(0, 256));
  sub->add_option("--seed", args->seed, "seed of the perturbed starts (default 0)");
  sub->add_option("--guess", args->guess,
                  "trajectory CSV (t, q.., qd.., u..) to start from, replacing the problem's initial_guess (its "
                  ".duals.json beside it is used when it fits)");
  sub->add_option("--ipopt", args->ipopt,
                  "extra Ipopt option KEY=VALUE (repeatable), e.g. --ipopt mu_strategy=adaptive");
  sub->add_flag("--no-duals", args->no_duals,
                "do not write the multipliers beside the trajectory (OUT with .csv replaced by .duals.json, "
                "written by default with Ipopt; a warm start from OUT uses them when they fit its mesh)");
  sub->add_flag("--verbose", args->verbose, "one line per solve (starts, refinements) on stderr");
  addColumnsOption(*sub, args->columns);
  addJsonFlag(*sub, global);
  return [args, &global] { return run(*args, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("optimize", setup);
