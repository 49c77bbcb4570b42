#pragma once
// Ipopt back end: the transcription as an Ipopt::TNLP (exact sparse Jacobian; exact or
// limited-memory Hessian), solved with MUMPS.

#include <limits>
#include <map>
#include <memory>
#include <string_view>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::optimal_control {

/// Settings of a primal-dual warm start (solveIpopt with Duals). The point given is an earlier
/// optimum of the same NLP, so nothing must move it: Ipopt's cold defaults (bound_push and
/// mult_bound_push 1e-3, mu_init 0.1) would first push every active bound 1e-3 inwards and
/// restart the barrier far from the solution, costing dozens of iterations to come back.
struct WarmStartOptions {
  /// warm_start_bound_push / _bound_frac and the slack ones: how far a variable at a bound is
  /// moved inside (absolute / relative). 1e-9: less than Ipopt's bound relaxation
  /// (bound_relax_factor 1e-8) and than tol, so an active bound stays active.
  double bound_push = 1e-9;
  /// warm_start_mult_bound_push: least value of a bound multiplier. 1e-9: a multiplier of an
  /// inactive bound at the optimum is ~ mu / slack, far below 1e-3.
  double mult_bound_push = 1e-9;
  /// mu_init when Duals::barrier is unknown (NaN): the barrier a tol = 1e-8 solve ends with is
  /// of that order; a larger one (Ipopt's 0.1) re-centres the iterate away from the optimum.
  double mu_init = 1e-9;
};

/// Second derivatives of the Lagrangian: the transcription's (exact where its dynamics and path
/// constraint say so, see Result::hessian), Ipopt's limited-memory quasi-Newton approximation, or
/// the Gauss-Newton one: the cost's Hessian alone, without the constraints' curvature (positive
/// semi-definite, so no inertia correction, and no second derivatives of the dynamics). For
/// least-squares costs whose residuals are small at the optimum, such as a tracking cost (model
/// predictive control: H. G. Bock, "Recent advances in parameter identification techniques for
/// ODE", 1983; M. Diehl et al., SIAM J. Control Optim. 43(5), 2005, §3), where it converges fast.
enum class HessianMode { Exact, LimitedMemory, GaussNewton };
/// "exact" / "limited-memory" / "gauss-newton" and back; fromName accepts the problem file's names
/// only ("exact", "limited-memory": Gauss-Newton suits tracking costs, not a problem file's) and
/// throws std::invalid_argument naming them.
std::string_view hessianModeName(HessianMode mode);
HessianMode hessianModeFromName(std::string_view name);

struct IpoptOptions {
  /// Ipopt's tol: the scaled NLP error (dual infeasibility, constraint violation of the rows as
  /// scaled by `scaling`, complementarity). 1e-8: Ipopt's default.
  double tol = 1e-8;
  int max_iter = 3000;
  /// Exact: the transcription assembles the Hessian in a few microseconds per node and saves
  /// iterations over the quasi-Newton approximation.
  HessianMode hessian = HessianMode::Exact;
  /// An "acceptable" stop (Solved_To_Acceptable_Level) needs the scaled error below
  /// acceptable_tol and the unscaled constraint violation below acceptable_constr_viol_tol for
  /// acceptable_iter consecutive iterations. Set explicitly instead of Ipopt's defaults (1e-6,
  /// 1e-2, 15): a violation of 1e-2 would let a point that misses the dynamics by a centimetre
  /// count as a solution.
  double acceptable_tol = 1e-6;
  double acceptable_constr_viol_tol = 1e-6;
  int acceptable_iter = 15;
  /// Wall-clock seconds after which the solve stops at the end of the current iteration
  /// (status User_Requested_Stop, the last accepted iterate kept): a real-time deadline, e.g. a
  /// model predictive controller's period. Ipopt 3.11 (Debian 12) has max_cpu_time but no
  /// max_wall_time. Infinity = none.
  double wall_time_limit = std::numeric_limits<double>::infinity();
  int print_level = 0;            // 0 = silent (no banner either); 5 = Ipopt's usual log
  std::string linear_solver = "mumps";
  /// "defects" (default): user scaling, defect rows times 1/h_k at the initial guess (see
  /// Transcription::constraint_scaling); "gradient-based" or "none": Ipopt's own.
  std::string scaling = "defects";
  /// Any other Ipopt option as text, KEY -> VALUE (e.g. from the command line's --ipopt): its type
  /// (number, integer, string) is that of the option Ipopt registered, so "max_cpu_time" = "60"
  /// is a number; an unknown key or a value Ipopt's option does not accept is refused with
  /// std::invalid_argument naming the key. Applied after the typed maps below.
  std::vector<std::pair<std::string, std::string>> text_options;
  /// Anything else, passed to Ipopt as is (e.g. {"mu_strategy", "adaptive"}).
  std::map<std::string, std::string> string_options;
  std::map<std::string, double> numeric_options;
  std::map<std::string, int> integer_options;
  /// Used only when solveIpopt is given Duals (overridden by the maps above).
  WarmStartOptions warm_start;
};

/// The multipliers of an earlier solve of the same NLP (same transcription, mesh and variable
/// layout), as Result gives them: lambda per constraint, z_lower / z_upper per variable (Ipopt's
/// convention, both >= 0), and the barrier parameter mu that solve ended with (NaN: unknown).
struct Duals {
  Eigen::VectorXd lambda, z_lower, z_upper;
  double barrier = std::numeric_limits<double>::quiet_NaN();
};

/// Solves from z0 (e.g. transcription.initialGuess()). Never throws for a failed solve: the
/// status says what happened. Throws std::invalid_argument for a z0 of the wrong size or an
/// unknown option value.
Result solveIpopt(const Transcription& transcription, const Eigen::VectorXd& z0,
                   const IpoptOptions& options = {});

/// Primal-dual warm start from z0 and the multipliers of an earlier solve (Ipopt's
/// warm_start_init_point with options.warm_start): from an optimum it converges in a few
/// iterations to the same point. Throws std::invalid_argument when the sizes do not match the
/// transcription (a dual vector belongs to one mesh and layout only).
Result solveIpopt(const Transcription& transcription, const Eigen::VectorXd& z0, const Duals& duals,
                   const IpoptOptions& options = {});

/// Repeated solves of one NLP whose values change between solves but not its structure (a
/// receding horizon: Transcription::setInitialState, setTrackingReference). One IpoptApplication
/// is kept: the first solve is OptimizeTNLP, the later ones ReOptimizeTNLP, which re-reads the
/// bounds, the options and the starting point but keeps Ipopt's algorithm objects and MUMPS's
/// symbolic analysis of the KKT matrix. Each solve is as solveIpopt (with or without duals) with
/// options(); the transcription must outlive the session. Not thread-safe (no Ipopt is).
class IpoptSession {
 public:
  IpoptSession(const Transcription& transcription, IpoptOptions options = {});
  ~IpoptSession();
  IpoptSession(const IpoptSession&) = delete;
  IpoptSession& operator=(const IpoptSession&) = delete;
  /// Changes apply from the next solve.
  IpoptOptions& options();
  Result solve(const Eigen::VectorXd& z0, const Duals* duals = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armopt::optimal_control
