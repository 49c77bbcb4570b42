#include "armopt/arm_optimal_control/optimize.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/arm_optimal_control/joint_load_constraint.hpp"
#include "start_pool.hpp"
#include "armopt/optimal_control/mesh_refinement.hpp"
#include "armopt/optimal_control/nlopt_solver.hpp"
#include "armopt/optimal_control/replay.hpp"

namespace armopt::arm_optimal_control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// 0 = every core the machine has.
int resolvedThreads(int threads) {
  if (threads < 0) throw std::invalid_argument("optimize: threads must be >= 0 (0 = all cores), got " + std::to_string(threads));
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

// Cold-start settings: Ipopt's defaults (monotone barrier, mu_init 0.1) with optimal_control's
// "defects" scaling and the exact Hessian. Measured on this machine (SU-1 = swing_up.json,
// Hermite-Simpson N = 100; times with the machine quiet):
// - scaling: "defects" 180 iterations, 1.9-2.6 s; Ipopt's gradient-based scaling (CasADi's
//   default) 217 iterations, as CasADi reports, and about 20% slower;
// - mu_strategy adaptive: 123 iterations but no faster (each iteration costs more), and in warm
//   starts it changed the local optimum reached (below), so it is not the default;
// - hessian limited-memory: 237 iterations and slower than the exact Hessian (whose evaluation is
//   cheap: ~18 us per node, see ArmDynamics::hessian);
// - MUMPS pivot order, scaling and pivot tolerance: no difference beyond the timing noise.
// Profile of SU-1 (print_timing_statistics): Ipopt's own work 0.96 s (mostly MUMPS), Hessian
// 0.65 s, constraint Jacobian 0.22 s, constraints 0.03 s.
oc::IpoptOptions ipoptOptionsFor(const ArmProblem& problem, WarmStart warm, const OptimizeOptions& options) {
  oc::IpoptOptions o;
  o.tol = problem.solver.tol.value_or(1e-8);
  o.max_iter = problem.solver.max_iter.value_or(3000);
  o.hessian = problem.solver.hessian;
  o.print_level = options.print_level;
  o.scaling = "defects";
  // MUMPS's own row/column scaling (Ipopt's mumps_scaling 77, automatic) is recomputed at every
  // factorization and buys nothing here: the NLP is already scaled (defects per unit time). Off:
  // the same iterates and costs (SU-1, MT-1, light-base, heavy-tip and trapezoidal variants:
  // equal iteration counts to +-2), and CPU time of MT-1 HS50 0.24 -> 0.17 s, SU-1 -7 %.
  o.integer_options["mumps_scaling"] = 0;
  if (warm == WarmStart::on_mesh) {
    // A point of this NLP without its multipliers (a file on the same mesh, e.g. written with
    // --no-duals or by NLopt): treated as its optimum. The closest primal-only equivalent of
    // Ipopt's warm_start_init_point (which needs multipliers): least-squares constraint
    // multipliers (Ipopt's default), bound multipliers mu / slack (mu-based) at a barrier of
    // the size a tol = 1e-8 solve ends with, and bound pushes that leave active bounds active.
    // From SU-1's and MT-1's own optima: 5 and 4 iterations (12 and 11 with the interpolated
    // preset below), same cost to 1e-12; but from another mesh's optimum this preset is worse
    // (SU-1 N = 100 from N = 50: 268 iterations instead of 113), hence the distinction.
    o.numeric_options["mu_init"] = 1e-8;
    o.string_options["bound_mult_init_method"] = "mu-based";
    o.numeric_options["bound_push"] = 1e-9;
    o.numeric_options["bound_frac"] = 1e-9;
    // The slacks of inequality rows (active joint-load limits) too: left at Ipopt's 1e-2 they
    // would start every active row 1e-2 inside its bound.
    o.numeric_options["slack_bound_push"] = 1e-9;
    o.numeric_options["slack_bound_frac"] = 1e-9;
  } else if (warm == WarmStart::interpolated) {
    // A refinement pass starts from the previous optimum interpolated onto the finer mesh
    // (primal only, when the multipliers are not carried over: OptimizeOptions::refinement_duals).
    // Ipopt's cold defaults (mu_init 0.1, bound_push 0.01) would first push that point away from its active bounds; a barrier of
    // 1e-3 and bound push of 1e-6 keep it. Measured on SU-1 refined from 25 intervals to 1e-4:
    // 140 iterations for the first pass instead of 215 (mu_init 1e-5, the iterate is not yet
    // close enough for so small a barrier) or 125-130 with more iterations later (0.1 / 1e-2).
    // mu_strategy adaptive was faster but left the second pass in a worse local optimum
    // (136.73 instead of 136.08), so the monotone default stays.
    o.numeric_options["mu_init"] = 1e-3;
    o.numeric_options["bound_push"] = 1e-6;
    o.numeric_options["bound_frac"] = 1e-6;
    o.numeric_options["slack_bound_push"] = 1e-6;
    o.numeric_options["slack_bound_frac"] = 1e-6;
  }
  // Typed by Ipopt's own registry when the solve starts (solveIpopt), after the presets above.
  o.text_options = options.ipopt_options;
  return o;
}

namespace {

// Everything a transcription refers to, kept alive together.
struct Context {
  ArmProblem problem;
  std::unique_ptr<ArmDynamics> dynamics;
  std::unique_ptr<JointLoadConstraint> loads;

  explicit Context(const ArmProblem& p) : problem(p) {
    dynamics = std::make_unique<ArmDynamics>(problem.model);
    if (problem.hasLoadLimits())
      loads = std::make_unique<JointLoadConstraint>(problem.model, problem.joint_force_limit, problem.joint_torque_limit);
  }

  std::unique_ptr<oc::Transcription> transcription(const oc::Mesh& mesh) const {
    return oc::makeTranscription(problem.transcription.method, *dynamics, problem.problem, mesh, loads.get());
  }
};

// duals: a primal-dual warm start (Ipopt's warm_start_init_point; solveIpopt then sets the
// barrier and bound pushes itself, so the primal-only warm preset is not applied on top).
oc::Result solve(const Context& c, const oc::Transcription& tr, const Eigen::VectorXd& z0, WarmStart warm,
                 const OptimizeOptions& options, const oc::Duals* duals = nullptr) {
  const SolverSettings& s = c.problem.solver;
  if (s.name == Solver::Nlopt) {
    oc::NloptOptions o;
    o.algorithm = s.algorithm;
    if (s.tol) o.ftol_rel = *s.tol;
    if (s.max_iter) o.max_eval = *s.max_iter;
    try {
      return oc::solveNlopt(tr, z0, o);
    } catch (const std::invalid_argument& e) {  // e.g. SLSQP's variable cap: name the problem file
      throw std::invalid_argument(c.problem.source + ": solver: " + e.what());
    }
  }
  if (duals) return oc::solveIpopt(tr, z0, *duals, ipoptOptionsFor(c.problem, WarmStart::cold, options));
  return oc::solveIpopt(tr, z0, ipoptOptionsFor(c.problem, warm, options));
}

// Why saved multipliers cannot start tr at z0 (the guess on tr's mesh); empty when they can.
std::string duals_mismatch(const SavedDuals& s, const ArmProblem& p, const oc::Transcription& tr,
                           const Eigen::VectorXd& z0) {
  if (p.solver.name != Solver::Ipopt) return "solver nlopt takes no multipliers";
  if (!s.success) return "the saved solve did not succeed";
  if (s.method != tr.method())
    return "saved for " + std::string(oc::Transcription::methodName(s.method)) + ", this is " + tr.name();
  if (static_cast<int>(s.mesh.size()) != tr.intervals())
    return "saved on " + std::to_string(s.mesh.size()) + " intervals, this mesh has " + std::to_string(tr.intervals());
  for (std::size_t k = 0; k < s.mesh.size(); ++k)
    if (std::abs(s.mesh[k] - tr.mesh().fractions[k]) > 1e-12) return "saved on another mesh of as many intervals";
  if (s.variables != tr.numVariables() || s.constraints != tr.numConstraints())
    return "saved for " + std::to_string(s.variables) + " variables and " + std::to_string(s.constraints) +
           " constraints, this NLP has " + std::to_string(tr.numVariables()) + " and " +
           std::to_string(tr.numConstraints());
  // The CSV's values (clamped to the bounds, which Ipopt may overstep by its bound relaxation
  // of 1e-8 relative) must be the saved point: otherwise the sidecar is another solve's.
  const double scale = 1.0 + s.z.cwiseAbs().maxCoeff();
  if ((z0 - s.z).cwiseAbs().maxCoeff() > 1e-6 * scale)
    return "the trajectory's values differ from the saved point (the duals file belongs to another solve)";
  return {};
}

// A guess trajectory sampled at K points over [0, T] with q(s) = q0 + dq shape(s) per joint,
// qd its time derivative, u = 0. Free final entries: dq = 0.
oc::Trajectory shaped_guess(const oc::Problem& p, int n, double T, const std::function<double(double)>& shape,
                            const std::function<double(double)>& dshape, const Eigen::MatrixXd& extra = {}) {
  const int K = 201;
  oc::Trajectory g;
  g.t = Eigen::VectorXd::LinSpaced(K, 0.0, T);
  g.x.resize(2 * n, K);
  g.u = Eigen::MatrixXd::Zero(n, K);
  Eigen::VectorXd dq(n);
  for (int i = 0; i < n; ++i) dq(i) = std::isnan(p.final_state(i)) ? 0.0 : p.final_state(i) - p.initial_state(i);
  for (int k = 0; k < K; ++k) {
    const double s = static_cast<double>(k) / (K - 1);
    for (int i = 0; i < n; ++i) {
      double q = p.initial_state(i) + dq(i) * shape(s), qd = dq(i) * dshape(s) / T;
      // extra: rows (joint, amplitude, frequency m) of a + a sin(m pi s) perturbation
      for (Eigen::Index r = 0; r < extra.rows(); ++r)
        if (static_cast<int>(extra(r, 0)) == i) {
          const double a = extra(r, 1), m = extra(r, 2);
          q += a * std::sin(m * std::numbers::pi * s);
          qd += a * m * std::numbers::pi * std::cos(m * std::numbers::pi * s) / T;
        }
      g.x(i, k) = q;
      g.x(n + i, k) = qd;
    }
  }
  return g;
}

struct Start {
  std::string description;
  Eigen::VectorXd z0;
  WarmStart warm = WarmStart::cold;  // a given trajectory (likely an earlier optimum): warm settings
  const oc::Duals* duals = nullptr;  // its multipliers, when they fit: primal-dual warm start
};

// A given trajectory whose samples are exactly this transcription's nodes (times and knot /
// midpoint marks) is a point of this NLP; otherwise it is interpolated.
WarmStart warm_kind(const oc::Transcription& tr, const oc::Trajectory& g) {
  if (g.t.size() != tr.nodes()) return WarmStart::interpolated;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(tr.numVariables());
  if (tr.freeTime()) w(tr.timeIndex()) = g.t(g.t.size() - 1);
  const Eigen::VectorXd t = tr.nodeTimes(w);
  for (int j = 0; j < tr.nodes(); ++j) {
    if (std::abs(t(j) - g.t(j)) > 1e-12 * (1.0 + std::abs(t(j)))) return WarmStart::interpolated;
    const int mark = j % tr.nodesPerInterval() == 0 ? 0 : 1;
    if (!g.node.empty() && g.node[static_cast<std::size_t>(j)] != mark) return WarmStart::interpolated;
  }
  return WarmStart::on_mesh;
}

std::vector<Start> make_starts(const Context& c, const oc::Transcription& tr, const OptimizeOptions& options,
                               const oc::Trajectory* file_guess) {
  const ArmProblem& ap = c.problem;
  const oc::Problem& p = ap.problem;
  const int n = ap.joints();
  std::vector<Start> starts;
  if (options.guess) {
    starts.push_back({"given trajectory", tr.initialGuess(*options.guess), warm_kind(tr, *options.guess)});
  } else if (file_guess) {
    starts.push_back({"file " + ap.initial_guess.file, tr.initialGuess(*file_guess), warm_kind(tr, *file_guess)});
  } else {
    starts.push_back({"linear", tr.initialGuess()});
  }
  const double T = p.free_time ? 0.5 * (p.free_time->min + p.free_time->max) : p.duration;
  const double pi = std::numbers::pi;
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int k = 1; k < options.starts; ++k) {
    oc::Trajectory g;
    std::string what;
    if (k == 1) {
      // Swing back first: s - 0.5 sin(pi s) starts backwards (slope 1 - pi/2 < 0), then goes through.
      g = shaped_guess(p, n, T, [&](double s) { return s - 0.5 * std::sin(pi * s); },
                       [&](double s) { return 1.0 - 0.5 * pi * std::cos(pi * s); });
      what = "swing back first";
    } else if (k == 2) {
      // Back, forward past the goal, back: s - 0.3 sin(2 pi s).
      g = shaped_guess(p, n, T, [&](double s) { return s - 0.3 * std::sin(2 * pi * s); },
                       [&](double s) { return 1.0 - 0.6 * pi * std::cos(2 * pi * s); });
      what = "swing back and forth";
    } else {
      // Linear plus random sine bumps on every joint (amplitude up to 0.5 rad, 1 to 3 half-waves).
      Eigen::MatrixXd extra(n, 3);
      for (int i = 0; i < n; ++i) {
        extra(i, 0) = i;
        extra(i, 1) = 0.5 * uniform(rng);
        extra(i, 2) = 1 + static_cast<int>(std::floor(1.5 * (uniform(rng) + 1.0)) ) % 3;
      }
      g = shaped_guess(p, n, T, [](double s) { return s; }, [](double) { return 1.0; }, extra);
      what = "perturbed linear (seed " + std::to_string(options.seed) + ", draw " + std::to_string(k - 2) + ")";
    }
    starts.push_back({what, tr.initialGuess(g), WarmStart::cold});
  }
  return starts;
}

// a better than b: a solution beats a failure, a converged one an acceptable-level stop (whose cost
// is not yet at the optimum's accuracy), then the lower cost.
bool better(const oc::Result& a, const oc::Result& b) {
  if (a.success != b.success) return a.success;
  if (a.acceptable != b.acceptable) return !a.acceptable;
  return a.cost < b.cost;
}

}  // namespace

namespace {

// One optimize() run: the context, the options and the report it fills, with the stages of
// optimize() as methods.
struct Driver {
  const Context& c;
  const OptimizeOptions& options;
  OptimizeReport& rep;
  std::unique_ptr<oc::Transcription> tr;  // the current mesh's
  oc::Result best;                        // the best solution on it
  oc::LocalError le;                      // its local error

  void note(const std::string& s) const {
    if (options.progress) options.progress(s);
  }

  void record(const std::string& phase, const oc::Transcription& t, const oc::Result& r, double local_error,
              bool duals = false) {
    rep.history.push_back({phase, t.intervals(), r.status, r.success, r.cost, r.iterations, r.solve_seconds,
                           r.function_seconds, local_error, duals});
    rep.iterations += r.iterations;
    rep.function_seconds += r.function_seconds;
    rep.solver_seconds += r.solver_seconds;
    char line[256];
    std::snprintf(line, sizeof line, "%s: %d intervals, %s, cost %.10g, %d iterations, %.3f s", phase.c_str(),
                  t.intervals(), r.status.c_str(), r.cost, r.iterations, r.solve_seconds);
    std::string text = line;
    if (!std::isnan(local_error)) {
      std::snprintf(line, sizeof line, ", local error %.3g", local_error);
      text += line;
    }
    note(text);
  }

  // Stage 1: every start on the first mesh; the best is kept.
  void solveStarts(std::vector<Start>& starts) {
    // Every start is independent: in parallel processes when asked (start_pool.hpp says why not
    // threads); the records and the choice of the best are made in start order either way.
    const auto run_start = [&](int index) {
      const Start& st = starts[static_cast<std::size_t>(index)];
      const std::string phase = "start " + std::to_string(index) + " (" + st.description + ")";
      detail::StartOutcome o;
      oc::Result r = solve(c, *tr, st.z0, st.warm, options, st.duals);
      if (!r.success && (st.warm != WarmStart::cold || st.duals)) {
        o.phases.push_back(phase + ", warm settings");
        o.results.push_back(std::move(r));
        r = solve(c, *tr, st.z0, WarmStart::cold, options);
      }
      o.phases.push_back(phase);
      o.results.push_back(std::move(r));
      return o;
    };
    const int processes = std::min<int>(static_cast<int>(starts.size()), resolvedThreads(options.threads));
    rep.start_processes = processes;
    std::vector<detail::StartOutcome> outcomes = detail::runStarts(static_cast<int>(starts.size()), processes, run_start);
    bool have_best = false;
    std::size_t best_record = 0;
    for (std::size_t s = 0; s < starts.size(); ++s) {
      detail::StartOutcome& o = outcomes[s];
      for (std::size_t k = 0; k + 1 < o.results.size(); ++k)
        record(o.phases[k], *tr, o.results[k], kNaN, k == 0 && starts[s].duals);
      oc::Result r = std::move(o.results.back());
      record(o.phases.back(), *tr, r, kNaN, o.results.size() == 1 && starts[s].duals);
      if (!have_best || better(r, best)) {
        best = std::move(r);
        rep.start = static_cast<int>(s);
        rep.start_description = starts[s].description;
        have_best = true;
        best_record = rep.history.size() - 1;
      }
    }
    le = oc::localError(*tr, best.z);
    rep.history[best_record].local_error = le.max;
  }

  // Intervals of the old mesh, split into the new one, whose error did not at least halve: the
  // split did not resolve them (typically a control switch inside). Named by their time spans.
  std::vector<std::string> stagnantIntervals(const std::vector<double>& old_fractions, const Eigen::VectorXd& old_err,
                                             const std::vector<int>& parts, const Eigen::VectorXd& new_err,
                                             double T) const {
    std::vector<std::string> out;
    std::size_t child = 0;
    double t = 0.0;
    for (std::size_t k = 0; k < old_fractions.size(); ++k) {
      double worst = 0.0;
      for (int i = 0; i < parts[k]; ++i, ++child) worst = std::max(worst, new_err(static_cast<Eigen::Index>(child)));
      const double e = old_err(static_cast<Eigen::Index>(k));
      if (parts[k] > 1 && worst > rep.tolerance && !(worst <= 0.5 * e)) {
        char span[96];
        std::snprintf(span, sizeof span, "[%.4g, %.4g] s", t, t + old_fractions[k] * T);
        out.push_back(span);
      }
      t += old_fractions[k] * T;
    }
    return out;
  }

  // The multipliers of the current solution carried onto `finer` (z0: its interpolated point),
  // when there are any to carry (Ipopt's final ones: NLopt gives none, a failed solve's are not an
  // optimum's) and z0 is close enough to use them (OptimizeOptions::refinement_duals_max_defect).
  std::optional<oc::Duals> carriedDuals(const oc::Transcription& finer, const Eigen::VectorXd& z0) const {
    if (!options.refinement_duals || c.problem.solver.name != Solver::Ipopt || !best.success ||
        best.iterate != "solution" || best.lambda.size() != tr->numConstraints())
      return std::nullopt;
    oc::Duals coarse{best.lambda, best.z_lower, best.z_upper, best.barrier};
    // Far from the new mesh's optimum the old multipliers and barrier (the ~1e-9 of a converged
    // solve) hold Ipopt on a path it must leave: start primal only there.
    if (!(finer.maxScaledDefect(z0) <= options.refinement_duals_max_defect)) return std::nullopt;
    return oc::interpolateDuals(*tr, best.z, coarse, finer, z0);
  }

  // Stage 2: with transcription.tolerance, refine the mesh until the local error is under it, or
  // say why not (rep.refinement_stop).
  void refineToTolerance() {
    if (!rep.tolerance_given) {
      rep.refinement_stop = "no tolerance given";
      return;
    }
    if (!best.success) {
      rep.refinement_stop = "the first solve failed";
      return;
    }
    rep.refinement_stop = "tolerance met";
    std::vector<double> fractions = tr->mesh().fractions;
    for (int pass = 1; !(le.max <= rep.tolerance); ++pass) {
      if (pass > options.max_refinements) {
        rep.refinement_stop = "pass cap (" + std::to_string(options.max_refinements) + " refinements)";
        break;
      }
      std::vector<int> parts;
      std::vector<double> next = oc::refineMesh(fractions, le.per_interval, rep.tolerance, tr->order(), &parts);
      if (static_cast<int>(next.size()) > options.max_intervals) {
        rep.refinement_stop = "interval cap: the next mesh would have " + std::to_string(next.size()) +
                              " intervals (cap " + std::to_string(options.max_intervals) + ")";
        break;
      }
      std::unique_ptr<oc::Transcription> finer = c.transcription(oc::Mesh(next));
      const Eigen::VectorXd z0 = oc::interpolateSolution(*tr, best.z, *finer);
      const std::string phase = "refinement " + std::to_string(pass);
      const std::optional<oc::Duals> duals = carriedDuals(*finer, z0);
      oc::Result r;
      bool primal_dual = false;  // the pass's final solve started from the carried multipliers
      if (duals) {
        r = solve(c, *finer, z0, WarmStart::interpolated, options, &*duals);
        primal_dual = r.success;
        if (!r.success) record(phase + " (primal-dual)", *finer, r, kNaN, true);
      }
      if (!primal_dual) {
        r = solve(c, *finer, z0, WarmStart::interpolated, options);
        if (!r.success) {
          // A warm start can stall; try once from the interpolated point with the cold settings.
          record(phase + " (warm)", *finer, r, kNaN);
          r = solve(c, *finer, z0, WarmStart::cold, options);
        }
      }
      const oc::LocalError le_next = r.success ? oc::localError(*finer, r.z) : oc::LocalError{kNaN, kNaN, {}};
      record(phase, *finer, r, le_next.max, primal_dual);
      ++rep.refinements;
      if (!r.success) {
        // Keep the last solved mesh: a valid optimum whose local error is over the tolerance
        // (a warning says so) beats a failed iterate.
        rep.refinement_stop = "refinement " + std::to_string(pass) + " failed (" + r.status + "); kept the " +
                              std::to_string(tr->intervals()) + "-interval solution";
        break;
      }
      // Stagnation: the largest error failed to halve over the pass, and some split intervals did
      // not improve (a single interval that does not halve while the rest converge is only the
      // solution moving, and refinement goes on).
      const bool max_halved = le_next.max <= 0.5 * le.max;
      const std::vector<std::string> stuck =
          max_halved ? std::vector<std::string>{}
                     : stagnantIntervals(fractions, le.per_interval, parts, le_next.per_interval, tr->finalTime(best.z));
      best = std::move(r);
      tr = std::move(finer);
      fractions = std::move(next);
      le = le_next;
      if (!stuck.empty() && !(le.max <= rep.tolerance)) {
        std::string list;
        for (std::size_t k = 0; k < stuck.size() && k < 8; ++k) list += (k ? ", " : "") + stuck[k];
        if (stuck.size() > 8) list += ", ... (" + std::to_string(stuck.size()) + " in all)";
        rep.refinement_stop = "stagnation: splitting did not halve the local error in " + list +
                              " (typically a control switch: more intervals there will not converge at the scheme's order)";
        rep.refinement_stagnated = true;
        break;
      }
    }
    note("refinement: " + rep.refinement_stop);
  }

  // Stage 3: what the final solution is worth: local and resimulation errors, the controls'
  // overshoot, the joint loads at the nodes and replayed between them.
  void measure() {
    if (!best.success || le.per_interval.size() != tr->intervals()) le = oc::localError(*tr, best.z);
    rep.local_error = le.max;
    rep.local_error_relative = le.max_relative;
    rep.interval_errors = le.per_interval;
    rep.resimulation_error = oc::resimulationError(*tr, best.z);
    rep.replay_control_overshoot = oc::controlOvershoot(*tr, best.z);
    rep.effort_along_interpolant = oc::clampedEffort(*tr, best.z);
    rep.tolerance_met = le.max <= rep.tolerance;
    rep.intervals = tr->intervals();
    rep.mesh = tr->mesh().fractions;
    rep.max_scaled_defect = tr->maxScaledDefect(best.z);
    const int n = c.problem.joints();
    rep.peak_joint_force = Eigen::VectorXd::Zero(n);
    rep.peak_joint_torque = Eigen::VectorXd::Zero(n);
    const JointLoadConstraint probe(c.problem.model, Eigen::VectorXd::Constant(n, kInf), Eigen::VectorXd::Constant(n, kInf));
    Eigen::VectorXd fn, rn;
    for (int j = 0; j < tr->nodes(); ++j) {
      probe.loadNorms(best.trajectory.x.col(j), best.trajectory.u.col(j), fn, rn);
      rep.peak_joint_force = rep.peak_joint_force.cwiseMax(fn);
      rep.peak_joint_torque = rep.peak_joint_torque.cwiseMax(rn);
    }
    const PeakLoads replayed = replayedPeakLoads(*tr, best.z, probe);
    rep.replayed_peak_joint_force = replayed.force;
    rep.replayed_peak_joint_torque = replayed.torque;
    rep.peak_u = best.trajectory.u.cwiseAbs().rowwise().maxCoeff();
    rep.hessian = hessianNote(best);
  }

  std::string hessianNote(const oc::Result& r) const {
    const ArmProblem& p = c.problem;
    if (p.solver.name == Solver::Nlopt) return "none (NLopt " + p.solver.algorithm + ")";
    if (r.hessian == "limited-memory" || r.hessian == "none") return r.hessian;
    std::string h = c.dynamics->hessianIsExact()
                        ? "exact cost and dynamics"
                        : "exact cost; dynamics second derivatives approximate (central differences of exact gradients)";
    if (c.loads)
      h += c.loads->hessianIsExact()
               ? "; exact joint-load constraint"
               : "; joint-load constraint second derivatives approximate (central differences of its exact Jacobian)";
    return h;
  }
};

// The guess and multipliers from the problem's initial_guess file, read before the clock starts
// (solve_seconds excludes file I/O).
struct FileGuess {
  std::optional<oc::Trajectory> trajectory;
  std::optional<SavedDuals> duals;
};
FileGuess readFileGuess(const ArmProblem& problem, const OptimizeOptions& options) {
  FileGuess g;
  if (options.guess || problem.initial_guess.linear()) return g;
  g.trajectory = readTrajectory(problem.initial_guess.file, problem.joints());
  const std::string dp = dualsPathFor(problem.initial_guess.file);
  if (std::filesystem::exists(dp)) g.duals = readDuals(dp);
  return g;
}

// Makes start 0 a primal-dual one when the saved multipliers fit the first mesh; says why not.
void attachSavedDuals(const SavedDuals* saved, const ArmProblem& problem, const oc::Transcription& tr,
                      std::vector<Start>& starts, OptimizeReport& rep) {
  if (!saved) {
    rep.warm_start_note = "no saved multipliers: primal warm start";
  } else if (const std::string why = duals_mismatch(*saved, problem, tr, starts[0].z0); !why.empty()) {
    rep.warm_start_note = saved->source + " not used (" + why + "): primal warm start";
  } else {
    starts[0].z0 = saved->z;  // the exact point the multipliers belong to
    starts[0].duals = &saved->duals;
    starts[0].description += " with multipliers";
    rep.dual_warm_start = true;
    rep.warm_start_note = "primal-dual warm start from " + saved->source;
  }
}

}  // namespace

OptimizeReport optimize(const ArmProblem& problem, const OptimizeOptions& options) {
  if (options.starts < 1) throw std::invalid_argument("optimize: starts must be >= 1");
  if (!options.ipopt_options.empty() && problem.solver.name != Solver::Ipopt)
    throw std::invalid_argument("Ipopt options (--ipopt " + options.ipopt_options.front().first +
                                "=...) given, but " + problem.source + " uses solver \"nlopt\"");
  resolvedThreads(options.threads);  // refuse a bad count before any work
  const FileGuess file = readFileGuess(problem, options);
  const SavedDuals* saved = options.guess ? options.guess_duals : (file.duals ? &*file.duals : nullptr);
  const auto t_start = Clock::now();
  const Context c(problem);

  OptimizeReport rep;
  rep.method = problem.transcription.method;
  rep.tolerance_given = problem.transcription.tolerance.has_value();
  rep.tolerance = problem.transcription.tolerance.value_or(kDefaultLocalErrorTolerance);
  Driver d{c, options, rep, nullptr, {}, {}};

  // With a tolerance the mesh is the refinement's output: a warm start from a refined solution
  // starts on its mesh (else the solve would begin again from the coarse uniform one).
  oc::Mesh first_mesh(problem.transcription.intervals);
  if (saved && rep.tolerance_given && saved->success && saved->method == problem.transcription.method)
    first_mesh = oc::Mesh(saved->mesh);
  d.tr = c.transcription(first_mesh);
  std::vector<Start> starts = make_starts(c, *d.tr, options, file.trajectory ? &*file.trajectory : nullptr);
  rep.starts = static_cast<int>(starts.size());
  if (options.guess != nullptr || file.trajectory.has_value()) {
    attachSavedDuals(saved, problem, *d.tr, starts, rep);
    d.note(rep.warm_start_note);
  }
  d.solveStarts(starts);
  d.refineToTolerance();
  d.measure();
  rep.result = std::move(d.best);
  rep.solve_seconds = seconds_since(t_start);
  return rep;
}

}  // namespace armopt::arm_optimal_control
