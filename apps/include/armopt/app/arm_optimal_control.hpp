// The arm behind optimal_control's interface, and the trajectory-optimization driver of
// `armopt optimize` (design.md: "Problem file", "Trajectory CSV", "Summary JSON").
//
// - ArmDynamics: xdot = f(x, u) of the arm through dynamics::DifferentiableStep. First
//   derivatives are exact (DerivativeMethod::Jet: RNEA identity with Jets); second derivatives are
//   exact up to 4 links, an approximation (differences of exact gradients) beyond (see hessian()).
// - JointLoadConstraint: the reaction-load limits |f_i|^2 <= F_i^2, |r_i|^2 <= R_i^2 at every node,
//   from dynamics::constraintDynamics, exact first derivatives by Jets, approximate Hessian.
// - localError / resimulationError: integrate the true dynamics under the transcription's own
//   control interpolant (never the collocation polynomial).
// - optimize(): builds the transcription, solves (Ipopt or NLopt), optionally from several starts
//   and with adaptive mesh refinement, and measures the result.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "armopt/app/problem_file.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::app {

namespace oc = optimal_control;

/// x = (q, qd), xdot = (qd, qdd(q, qd, u)) of `model` (kept by reference: it must outlive this).
class ArmDynamics : public oc::ContinuousDynamics {
 public:
  explicit ArmDynamics(const dynamics::Model& model,
                       dynamics::DerivativeMethod method = dynamics::DerivativeMethod::Jet);
  ArmDynamics(dynamics::Model&&, dynamics::DerivativeMethod = dynamics::DerivativeMethod::Jet) = delete;
  ~ArmDynamics() override;

  int nx() const override { return 2 * nq_; }
  int nu() const override { return nq_; }
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot) const override;
  /// Exact (to rounding) with the default Jet method.
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot, oc::MatrixRef A,
                oc::MatrixRef B) const override;
  /// H = sum_k lambda_k d2 f_k/dz2, z = (x, u). Differentiating the identity
  /// tau_ID(q, qd, qdd(q, qd, u)) = u twice gives, with the qd rows of f linear,
  ///     H = -Z' W Z,   Z = d(q, qd, a)/d(x, u) = [I 0; qdd_x qdd_u]  (exact, Jets),
  ///     W = Hessian of g(q, qd, a) = mu' tau_ID(q, qd, a) in (q, qd, a),  mu = M(q)^-1 lambda_qdd.
  /// Up to 4 links W is EXACT (to rounding): second-order forward differentiation (value,
  /// gradient and Hessian carried through one recursive Newton-Euler pass). Beyond 4 links, or
  /// with use_difference_hessian(true), W is an APPROXIMATION: central differences (step
  /// cbrt(eps) max(1, |x_i|)) of g's exact gradient, and the u-x block by differences of
  /// mu(q); its error grows with |M(q)^-1| (up to ~1e-5 relative on the default arm, whose light
  /// last link makes |M^-1| ~ 1e3). The u-u block is exactly zero either way (qdd is affine in u).
  /// hessian_is_exact() says which.
  void hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override;
  bool hessian_is_exact() const override;
  /// Forces the difference path (for cross-checks).
  void use_difference_hessian(bool on) { force_difference_hessian_ = on; }
  /// dq/dt = qd: the top rows of [A B] are a shifted identity; the qdd rows are dense.
  oc::BoolMatrix jacobian_pattern() const override;

  const dynamics::Model& model() const { return *model_; }
  /// Evaluations of eval / jacobian / hessian since construction (for profiling).
  struct Counters {
    long eval = 0, jacobian = 0, hessian = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  struct Workspace;
  void gradient_g(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const;

  const dynamics::Model* model_;
  int nq_;
  mutable dynamics::DifferentiableStep step_;
  std::unique_ptr<Workspace> ws_;
  bool force_difference_hessian_ = false;
  mutable Eigen::VectorXd xp_, fp_;
  mutable Eigen::MatrixXd Ap_, Bp_;
  mutable Counters counters_;
};

/// Reaction-load limits at every node: one row per limited load, g = |f_i|^2 / F_i^2 <= 1 (force
/// of link i-1 on link i) or |r_i|^2 / R_i^2 <= 1 (constraint torque about the pin), the loads of
/// dynamics::constraintDynamics (design.md, "Tables"). The squared norm keeps g smooth where the
/// load vanishes; dividing by the squared limit keeps the row O(1) for Ipopt. Values: from
/// constraintDynamics. Derivatives up to 4 links: the loads are those of the RNEA at
/// a = qdd(x, u) (dynamics::jointReactions' route: the same loads), so with g(z) = G(q, qd, qdd(z))
///   Jacobian  dG/dy E + dG/da qdd_z                        (first-order forward differentiation),
///   Hessian   Z' W Z + sum_k dG/da_k d2 qdd_k/dz2            (second-order; ArmDynamics::hessian),
/// both EXACT to rounding. Beyond 4 links: Jacobian exact by Jets through constraintDynamics,
/// Hessian the interface's default APPROXIMATION (central differences of that Jacobian).
class JointLoadConstraint : public oc::PathConstraint {
 public:
  struct Row {
    int joint;     // 0-based
    bool torque;   // false: |f_i| (N); true: |r_i| (N m)
    double limit;  // F_i or R_i
  };
  /// force_limit, torque_limit: n entries each, +inf = none. `model` must outlive this.
  JointLoadConstraint(const dynamics::Model& model, const Eigen::VectorXd& force_limit,
                      const Eigen::VectorXd& torque_limit);
  JointLoadConstraint(dynamics::Model&&, const Eigen::VectorXd&, const Eigen::VectorXd&) = delete;
  ~JointLoadConstraint() override;

  int ng() const override { return static_cast<int>(rows_.size()); }
  void bounds(oc::VectorRef lower, oc::VectorRef upper) const override;
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g) const override;
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g, oc::MatrixRef Gx,
                oc::MatrixRef Gu) const override;
  void hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override;
  bool hessian_is_exact() const override;

  const std::vector<Row>& rows() const { return rows_; }
  /// |f_i| and |r_i| for every joint at (x, u) (n entries each).
  void loadNorms(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, Eigen::VectorXd& force,
                 Eigen::VectorXd& torque) const;

 private:
  struct Workspace;
  const dynamics::Model* model_;
  std::vector<Row> rows_;
  std::unique_ptr<Workspace> ws_;
};

/// Local error of a solution z of `tr` (design.md, "Summary JSON"): per interval, the max-norm
/// difference between knot k+1 and the state reached by integrating tr.dynamics() from knot k
/// under tr.control() (Dopri5, rtol as given, atol = rtol / 100).
struct LocalError {
  double max = 0.0;
  Eigen::VectorXd per_interval;
};
LocalError localError(const oc::Transcription& tr, const Eigen::VectorXd& z, double rtol = 1e-10);
/// Replays tr.control() open loop from x(0) through every interval (Dopri5, restarted at every
/// knot); max-norm difference from the last knot. Infinity when the integration cannot finish.
double resimulationError(const oc::Transcription& tr, const Eigen::VectorXd& z, double rtol = 1e-10);

/// Peak reaction loads between the nodes: every interval is integrated from its first knot by the
/// accurate integrator (rtol) under the transcription's control interpolant, as localError does,
/// and sampled at `samples_per_interval` + 1 evenly spaced times (both ends included); at each
/// sample |f_i| and |r_i| come from the constraint formulation (probe.loadNorms). Returns the
/// largest per joint (n entries each). An interval whose integration fails gives +inf.
struct PeakLoads {
  Eigen::VectorXd force, torque;
};
PeakLoads replayedPeakLoads(const oc::Transcription& tr, const Eigen::VectorXd& z, const JointLoadConstraint& probe,
                            int samples_per_interval = 16, double rtol = 1e-10);

/// Trajectory CSV of `armopt optimize`: t, q1..qn, qd1..qdn, u1..un, node (written whole or not
/// at all, 17 significant digits).
void writeTrajectory(const std::string& path, const oc::Trajectory& trajectory, int joints);
/// Reads t, q.., qd.., u.. (node optional, other columns ignored); times must increase.
oc::Trajectory readTrajectory(const std::string& path, int joints);

/// The multipliers of a solve, saved beside its trajectory CSV so that a warm start from that
/// file is a primal-dual one and stays at its optimum (docs/formats.md, "Duals JSON"). They
/// belong to one NLP: the transcription method, the mesh and the variable layout (sizes, free
/// final time, peak variable), all recorded and checked before use.
struct SavedDuals {
  std::string source;  // the file, for messages
  std::string method;  // "trapezoidal" or "hermite-simpson"
  std::vector<double> mesh;  // interval lengths as fractions of T
  int variables = 0, constraints = 0;
  bool success = false;  // of the solve that produced them (a failed one is not used)
  Eigen::VectorXd z;     // the primal point, exactly (the CSV's values, in NLP order)
  oc::Duals duals;
};
/// "traj.csv" -> "traj.duals.json" (any other name: + ".duals.json").
std::string dualsPathFor(const std::string& trajectory_path);
/// Writes whole or not at all (17 significant digits: exact round trip).
void writeDuals(const std::string& path, const std::string& method, const std::vector<double>& mesh,
                const oc::Result& result);
/// Reads and checks the structure; throws std::invalid_argument naming the file and the key.
SavedDuals readDuals(const std::string& path);

/// Local-error tolerance used for the warning when the problem gives no transcription.tolerance
/// (rad, rad/s).
inline constexpr double kDefaultLocalErrorTolerance = 1e-3;

struct OptimizeOptions {
  /// Initial guesses tried on the first mesh (start 0: the problem's own guess; then swing-back
  /// and perturbed ones); the best successful one is kept (and refined).
  int starts = 1;
  /// Seed of the perturbed starts.
  unsigned seed = 0;
  /// Refinement passes allowed after the first solve when the problem has a tolerance.
  int max_refinements = 8;
  /// Mesh-size cap for refinement.
  int max_intervals = 4000;
  /// A guess that replaces the problem's (e.g. from a file given on the command line), and its
  /// saved multipliers if any (used when they fit the first mesh, see optimize()).
  const oc::Trajectory* guess = nullptr;
  const SavedDuals* guess_duals = nullptr;
  /// Ipopt's print level (0 silent) and extra options passed to Ipopt as is (override the
  /// defaults chosen by ipoptOptionsFor).
  int print_level = 0;
  std::vector<std::pair<std::string, std::string>> ipopt_options;
  /// Progress lines (one per solve), or null.
  std::function<void(const std::string&)> progress;
};

/// One solve (a start or a refinement pass).
struct SolveRecord {
  std::string phase;  // "start 0 (linear)", "refinement 1", ...
  int intervals = 0;
  std::string status;
  bool success = false;
  double cost = 0.0;
  int iterations = 0;
  double seconds = 0.0;
  double function_seconds = 0.0;  // of seconds: in the NLP's callbacks (oc::Result)
  double local_error = 0.0;  // NaN when not computed (failed solve)
};

struct OptimizeReport {
  oc::Result result;  // the final solve (its iterations and solve_seconds are that solve's only)
  std::string method;
  std::vector<double> mesh;  // final interval fractions of T
  int intervals = 0;
  double local_error = 0.0;
  Eigen::VectorXd interval_errors;
  double resimulation_error = 0.0;
  double tolerance = kDefaultLocalErrorTolerance;  // the problem's, or the default
  bool tolerance_given = false;
  bool tolerance_met = false;
  int iterations = 0;          // summed over starts and refinements
  double solve_seconds = 0.0;  // wall time: set-up, starts, refinements, error measurement
  /// Of solve_seconds, summed over every solve: in the NLP's callbacks (transcription and
  /// dynamics: cost, constraints, Jacobian, Hessian), and the solver's own work (Ipopt: linear
  /// solver, line search, ...). The rest is set-up, local error and measurements.
  double function_seconds = 0.0;
  double solver_seconds = 0.0;
  /// Warm start from a file: whether its saved multipliers were used, and if not why not
  /// (empty when there was no file).
  bool dual_warm_start = false;
  std::string warm_start_note;
  int start = 0;               // the winning start
  std::string start_description;
  int refinements = 0;
  std::vector<SolveRecord> history;
  /// How second derivatives were obtained ("exact cost and dynamics", ...; approximations say so).
  std::string hessian;
  /// Largest |f_i|, |r_i| per joint over the nodes of the solution (N, N m).
  Eigen::VectorXd peak_joint_force, peak_joint_torque;
  /// The same peaks along the replayed trajectory (replayedPeakLoads): what a load limit is checked
  /// against afterwards, since the NLP imposes it at the nodes only.
  Eigen::VectorXd replayed_peak_joint_force, replayed_peak_joint_torque;
  /// Peak |u_i| over the nodes.
  Eigen::VectorXd peak_u;
};

/// How close a starting point is believed to be to the optimum (primal only; a primal-dual start
/// takes oc::WarmStartOptions).
enum class WarmStart {
  cold,          // a guess (linear, swing-back, perturbed): Ipopt's defaults
  interpolated,  // an optimum of another mesh interpolated onto this one (refinement, a file)
  on_mesh,       // a point of this very NLP (a file on the same mesh): likely its optimum
};

/// The Ipopt options used for a problem: its tol, max_iter and hessian, plus the defaults of this
/// driver for the kind of start (documented in the .cpp next to their reasons).
oc::IpoptOptions ipoptOptionsFor(const ArmProblem& problem, WarmStart warm, const OptimizeOptions& options);

/// Solves the problem:
/// 1. every start on the problem's mesh (uniform, transcription.intervals); the best is the
///    successful one of lowest cost (a failed one only when none succeeds). A guess from a file
///    or OptimizeOptions::guess is treated as an earlier optimum: warm-start settings (retried
///    with the cold ones if that fails). Its saved multipliers (the file's dualsPathFor sidecar,
///    or OptimizeOptions::guess_duals) make it a primal-dual warm start when they fit: same
///    method and mesh (with transcription.tolerance the first mesh is then the saved one: the
///    mesh is the refinement's output, not an input), same layout, a successful solve, and a
///    primal point equal to the trajectory's; otherwise primal only, and warm_start_note says why;
/// 2. with transcription.tolerance: while the local error is over it (and at most
///    max_refinements times), split every interval whose local error exceeds the tolerance into
///    2 parts, or 3 when halving cannot be enough (local error ~ h^(order+1)), interpolate the
///    solution onto the new mesh (states by the cubic Hermite interpolant, controls by the
///    scheme's own interpolant; primal only: the multipliers of another mesh do not fit) and solve warm.
///    A failed pass keeps the last solved mesh (the local error is then over the tolerance);
/// 3. local and resimulation errors and peak loads of the final solution.
/// Never throws for a failed solve (the report says); throws std::invalid_argument for a bad
/// problem or guess.
OptimizeReport optimize(const ArmProblem& problem, const OptimizeOptions& options = {});

/// The summary JSON of design.md (status, success, cost, duration, intervals, iterations,
/// solve_seconds, max_defect, local_error, resimulation_error, variables, constraints) plus
/// details: problem, method, solver, solver_detail, hessian, max_violation, local_error_tolerance
/// (and its source), tolerance_met, refinements, mesh (when refined), start {index, description},
/// starts, history (one entry per solve), peak_u, peak_joint_force, peak_joint_torque.
nlohmann::json summaryJson(const ArmProblem& problem, const OptimizeReport& report);

}  // namespace armopt::app
