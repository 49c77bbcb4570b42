// Problem files of `armopt optimize` (docs/formats.md, "Problem file"): JSON in, an arm trajectory
// optimization problem out, every key checked; and back out (problemToJson, saveProblem).
//
//   {
//     "model": "../models/arm3.json",            path relative to the problem file, or an object
//     "initial_state": [q.., qd..],              2n numbers (fixed)
//     "final_state": [q.., qd..],                2n entries, number or null (= free); optional
//     "duration": 3.0 | {"min": .., "max": ..},  fixed, or free final time in [min, max]
//     "bounds": {"u": [[lo, hi], ..], "q": .., "qd": ..,   one [lo, hi] per joint
//                "joint_force": [F1|null, ..], "joint_torque": [R1|null, ..]},
//     "cost": {"effort": w, "time": w, "peak": w},
//     "transcription": {"method": "trapezoidal"|"hermite-simpson", "intervals": N, "tolerance": e},
//     "solver": {"name": "ipopt"|"nlopt", "algorithm": "LD_SLSQP", "tol": .., "max_iter": ..,
//                "hessian": "exact"|"limited-memory"},
//     "initial_guess": "linear" | {"file": "traj.csv"}
//   }
//
// Defaults and extensions (all documented in docs and `armopt optimize --help`):
// - final_state absent: the whole final state is free;
// - bounds absent: unbounded. A joint's [lo, hi] may be null (no bound on that joint) and lo or
//   hi may be null (that side open). joint_force / joint_torque: positive limits, null = none;
// - cost absent: {"effort": 1}. cost given: weights not named are 0; weights are >= 0;
// - transcription: hermite-simpson, 50 intervals (at most 100000), no tolerance (no refinement);
// - solver: ipopt, tol 1e-8, max_iter 3000, hessian exact. `algorithm` belongs to nlopt only
//   (default LD_SLSQP), `hessian` to ipopt only; for nlopt `tol` is NLopt's ftol_rel and
//   `max_iter` its max_eval;
// - initial_guess: linear.
// Any other key, a wrong type, a wrong size or an out-of-range value is refused with
// std::invalid_argument naming the file and the key (e.g. "bounds.u[2]").
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "armopt/dynamics/model.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/problem.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::arm_optimal_control {

struct TranscriptionSettings {
  /// Hermite-Simpson: fourth order, so far fewer intervals than trapezoidal for the same error.
  optimal_control::Transcription::Method method = optimal_control::Transcription::Method::HermiteSimpson;
  int intervals = 50;
  /// Mesh refinement target for the local error (rad, rad/s); none = solve on the given mesh.
  std::optional<double> tolerance;
};

/// The NLP solver of a problem: Ipopt (sparse, exact Hessian, the default) or NLopt (dense, a
/// cross-check on small problems).
enum class Solver { Ipopt, Nlopt };
/// "ipopt" / "nlopt" and back (fromName throws std::invalid_argument naming the accepted names).
std::string_view solverName(Solver solver);
Solver solverFromName(std::string_view name);

struct SolverSettings {
  Solver name = Solver::Ipopt;
  std::string algorithm = "LD_SLSQP";  // nlopt only: "LD_SLSQP" or "AUGLAG"
  std::optional<double> tol;         // ipopt: 1e-8 when absent; nlopt: ftol_rel (its default when absent)
  std::optional<int> max_iter;       // ipopt: 3000 when absent; nlopt: max_eval
  optimal_control::HessianMode hessian = optimal_control::HessianMode::Exact;  // ipopt only
};

struct InitialGuessSettings {
  std::string file;  // empty: the linear guess; else a trajectory CSV, resolved against the problem file
  bool linear() const { return file.empty(); }
};

/// A parsed problem file.
struct ArmProblem {
  std::string source = "problem";  // the file name, for messages
  std::string model_source;        // the model file (resolved) or "inline"
  dynamics::Model model;
  /// Boundary conditions, state bounds (q and qd), control bounds, final time and cost.
  optimal_control::Problem problem;
  /// Limits on |f_i| (N) and |r_i| (N m) per joint; +inf = none. Always n entries.
  Eigen::VectorXd joint_force_limit, joint_torque_limit;
  TranscriptionSettings transcription;
  SolverSettings solver;
  InitialGuessSettings initial_guess;

  int joints() const { return model.nq(); }
  bool hasLoadLimits() const;
};

/// Reads and checks a problem file (paths in it are relative to the file's directory).
ArmProblem loadProblem(const std::string& path);
/// The same from JSON in memory; relative paths are resolved against base_dir; source names the
/// problem in messages.
ArmProblem problemFromJson(const nlohmann::json& j, const std::string& source, const std::string& base_dir);

struct ProblemJsonOptions {
  /// The directory the JSON will be read against (problemFromJson's base_dir, a file's directory):
  /// the model's and the guess's paths are written relative to it. Empty (the default): as the
  /// problem holds them (resolved when read: absolute, or relative to the current directory),
  /// which problemFromJson with an empty base_dir reads back unchanged.
  std::string base_dir;
  /// The model object inline even when it came from a file: the JSON then stands alone (a pickle,
  /// a problem sent to another machine) and no longer follows edits of the file. Off by default:
  /// a problem written beside its model keeps referring to it, as the user's file did.
  bool inline_model = false;
};

/// The problem as a problem file (docs/formats.md, "Problem file"), every setting explicit: the
/// final state (null = free), the duration or {min, max}, bounds u, q and qd per joint (null
/// joint = unbounded, null side = open) and the joint-load limits, the three cost weights,
/// the transcription, the solver's settings (its tol and max_iter only when set) and the
/// initial guess. The model by its path (ProblemJsonOptions), inline when it came inline. Numbers
/// go through core::jsonNumber, as in every JSON armopt writes: nlohmann_json prints a double in a
/// form that reads back to the same double, so
/// problemFromJson(problemToJson(p, {dir}), p.source, dir) equals p bit for bit. Refuses (std::
/// invalid_argument naming the key) what the format cannot state: a free-time guess, the
/// Gauss-Newton Hessian, a NaN or an infinity anywhere but the open side of a bound or limit.
nlohmann::json problemToJson(const ArmProblem& problem, const ProblemJsonOptions& options = {});
/// Writes problemToJson(problem, {the file's directory}) whole or not at all (2-space indent).
void saveProblem(const ArmProblem& problem, const std::string& path);

}  // namespace armopt::arm_optimal_control
