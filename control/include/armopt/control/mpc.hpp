// Model predictive control along a tracking reference: receding-horizon re-solves of the
// collocation problem from the measured state (J. B. Rawlings, D. Q. Mayne, M. M. Diehl, Model
// Predictive Control: Theory, Computation, and Design, 2nd ed., Nob Hill 2017, ch. 1-2 and §8.9
// for the warm start by shifting; M. Diehl, H. G. Bock, J. P. Schloeder, "A real-time iteration
// scheme for nonlinear optimization in optimal feedback control", SIAM J. Control Optim. 43(5),
// 2005, for solving within the sampling period).
//
// Every re-solve period P = 1 / rate (default 20 Hz), at t_i = i P, the controller solves the
// problem's own transcription (optimal_control/include/armopt/optimal_control/transcription.hpp:
// the same scheme as the plan, the planning model ArmDynamics, the problem's torque and state
// bounds and joint-load limits) over the horizon [t_i, t_i + H] (default H = 1 s) on
// H / P * intervals_per_period equal intervals, with
//   x(t_i) = the measured state,    the final state free,
//   J = int (x - x_ref)' Q (x - x_ref) + (u - u_ref)' R (u - u_ref) dt + (x(t_i + H) - x_ref)' Q_f (..),
// x_ref, u_ref the plan (the solution's own interpolants) and after its end T its final state
// held with the holding torque; Q_f = h S(t_i + H), the TVLQR cost-to-go of the reference at the
// horizon's end (tvlqr.hpp; h its period, since Q, R here are per second and TVLQR's per step),
// the hold's infinite-horizon S past T: the standard stabilizing terminal cost (Rawlings et al.
// §2.5). The transcription is built once; each tick only replaces x(t_i), the references and Q_f.
//
// Warm start (default): the previous solution shifted by the time elapsed (whole
// intervals: a knot falls on every re-solve tick), its tail continued along the reference with
// the deviation at its end, and its multipliers (defects, path constraints, bounds) shifted the
// same way with the barrier it ended with (Ipopt's warm_start_init_point). An overrun's last
// iterate, not applied, is still the next start: the solver goes on from where it was stopped
// (as a real-time iteration does). Cold: the reference's window with Ipopt's defaults.
//
// Between re-solves the controller runs at the reference's rate (100 Hz) and applies the plan:
// the mean of the solved control interpolant over each controller period (reference.hpp explains
// the mean) plus u -= K_k (x - x_plan(t_k)), the reference's TVLQR gains about the plan's own
// state (`feedback`, on by default): the plan alone is open loop for a whole period (50 ms) and,
// in the wall-clock budget, for its solve's latency too; the plan stays close to the reference,
// so the reference's gains are the plan's to first order (measured on the corners of the plant
// box, README "MPC": max tracking error 0.46-0.66 rad without, 0.09-0.35 with). Past the plan's
// horizon (every re-solve since failed) it falls back to TVLQR.
//
// Budgets. "The plant keeps running while the controller thinks": a re-solve that needs more
// than max_iterations Ipopt iterations, or (WallClock) more wall time than P, overruns: the
// previous plan stays and the tick is counted. WallClock also applies an accepted plan only from
// the first controller tick after its solve time (the ticks in between keep the previous plan);
// Iterations (the deterministic budget for tests) applies it at its own tick. Ipopt with Debian's
// sequential MUMPS is not thread-safe: threadSafe() is false, runMonteCarlo runs it serially.
#pragma once

#include "armopt/control/controller.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace armopt::optimal_control {
class Transcription;
}
namespace armopt::control {

enum class MpcBudget { WallClock, Iterations };
enum class MpcWarmStart { PrimalDual, Primal, Cold };
std::string mpcBudgetName(MpcBudget b);          // "wall-clock", "iterations"
std::string mpcWarmStartName(MpcWarmStart w);    // "primal-dual", "primal", "cold"

struct MpcOptions {
  // Re-solves per second (Hz): the 20. The controller rate (the reference's) must be a
  // whole multiple of it (100 Hz: every 5th tick).
  double rate = 20.0;
  // Seconds looked ahead: the 1 s, a third of SU-1 and three times the upright hold's
  // slowest closed-loop mode (~0.3 s), so the terminal cost sees a settled tail. A whole number of
  // re-solve periods.
  double horizon = 1.0;
  // Collocation intervals per re-solve period: 1 (50 ms Hermite-Simpson intervals at 20 Hz,
  // 20 over the horizon) puts a knot on every re-solve tick, so the shift is exact; SU-1's plan
  // uses 30 ms intervals and the error of 50 ms ones is corrected at the next re-solve.
  int intervals_per_period = 1;
  // Tracking weights per second (nx x nx, nu x nu); empty = defaultTrackingQ, defaultTrackingR
  // (tvlqr.hpp gives the reasons): TVLQR's per-step weights used per second weigh the same
  // trade-off, and so make TVLQR's S (times its period) the matching terminal cost.
  Eigen::MatrixXd Q, R;
  MpcBudget budget = MpcBudget::WallClock;
  // Ipopt iterations per re-solve (both budgets); a re-solve that needs more overruns. 20: a warm
  // re-solve along SU-1 takes 3-6, a disturbed one ~10 (measured: README, "MPC").
  int max_iterations = 20;
  MpcWarmStart warm_start = MpcWarmStart::PrimalDual;
  // Ipopt's tol (scaled NLP error): 1e-6 moves the torques by far less than the sensor noise does.
  double tol = 1e-6;
  // The Lagrangian's Hessian: Gauss-Newton (the tracking cost's alone; ipopt_solver.hpp) needs no
  // second derivatives of the dynamics and no inertia correction, and along a tracked plan the
  // multipliers it leaves out are small: fewer milliseconds per iteration for about as many
  // iterations as Exact (measured: README, "MPC").
  optimal_control::HessianMode hessian = optimal_control::HessianMode::GaussNewton;
  // Adds the reference's TVLQR gains about the plan between re-solves (above); off: the plan alone.
  bool feedback = true;
  // Keeps one Ipopt application for every re-solve (optimal_control::IpoptSession: Ipopt's
  // algorithm objects and MUMPS's analysis kept); off: a fresh solveIpopt per re-solve.
  bool keep_solver = true;
  // More Ipopt options, KEY -> VALUE as `optimize --ipopt` takes them (IpoptOptions::text_options).
  std::vector<std::pair<std::string, std::string>> ipopt_options;
};

// One re-solve.
struct MpcTick {
  double t = 0.0;          // its tick (s)
  double seconds = 0.0;    // wall time: the window, the solve and the plan
  double function_seconds = 0.0, solver_seconds = 0.0;  // of the solve: callbacks, Ipopt's own work
  double cpu_seconds = 0.0;  // the thread's CPU time over `seconds`: the wall time less what other processes took
  int iterations = 0;      // Ipopt's
  bool accepted = false;   // its plan was applied
  bool overrun = false;    // over the iteration budget or (WallClock) the period
  int latency_ticks = 0;   // controller ticks before its plan applied (WallClock)
  double cost = 0.0;
};

// The re-solves of a run: counts, and the solve time and iteration quantiles (numpy's linear).
struct MpcStats {
  double period = 0.0;     // P (s)
  double horizon = 0.0;    // H (s)
  int intervals = 0;       // of the horizon
  int ticks = 0, accepted = 0, overruns = 0, failures = 0;  // failures: not overruns, not solved
  double seconds_median = 0.0, seconds_p95 = 0.0, seconds_max = 0.0, seconds_mean = 0.0;
  double cpu_seconds_median = 0.0, cpu_seconds_p95 = 0.0, cpu_seconds_max = 0.0;
  double iterations_median = 0.0, iterations_p95 = 0.0, iterations_mean = 0.0;
  int iterations_max = 0;
  long iterations_total = 0;
  double prepare_seconds = 0.0;  // the untimed first solve of reset(), before the run
  int prepare_iterations = 0;
  bool real_time = false;        // seconds_p95 <= period
};

class MpcController final : public ReferenceController {
 public:
  // `gains`: TVLQR designed along `reference` (an arm reference: armReference) with the same
  // Q, R as options (per step there); they give the terminal cost, the feedback and the fallback.
  // Refuses, saying what to change, a rate that does not divide the controller rate, a horizon
  // that is not a whole number of periods, weights of the wrong size, max_iterations < 1.
  MpcController(std::shared_ptr<const TrackingReference> reference, std::shared_ptr<const Tvlqr> gains,
                MpcOptions options = {});
  ~MpcController() override;
  MpcController(const MpcController&) = delete;
  MpcController& operator=(const MpcController&) = delete;

  std::string name() const override { return "mpc"; }
  bool threadSafe() const override { return false; }
  // Forgets the run and prepares it: one solve from the reference's initial state (untimed).
  void reset() override;
  void control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) override;
  std::unique_ptr<Controller> clone() const override;

  const MpcOptions& options() const { return options_; }
  const std::vector<MpcTick>& ticks() const { return ticks_; }
  MpcStats stats() const;
  const optimal_control::Transcription& transcription() const;

 private:
  struct Impl;
  void solveAt(int k, const Eigen::Ref<const Eigen::VectorXd>& x);
  std::shared_ptr<const Tvlqr> gains_;
  MpcOptions options_;
  std::unique_ptr<Impl> impl_;
  std::vector<MpcTick> ticks_;
};

// TVLQR along the reference with options' Q, R (tvlqr.hpp), then the controller.
std::unique_ptr<MpcController> makeMpcController(std::shared_ptr<const TrackingReference> reference,
                                                 const MpcOptions& options = {});

// {"rate", "period", "horizon", "intervals", "budget", "max_iterations", "warm_start", "feedback",
//  "ticks", "accepted", "overruns", "failures", "solve_seconds": {"median", "p95", "max", "mean"},
//  "iterations": {"median", "p95", "max", "mean", "total"}, "real_time", "prepare_seconds",
//  "prepare_iterations"} (docs/formats.md, "Closed-loop summary JSON").
nlohmann::json mpcStatsJson(const MpcStats& stats, const MpcOptions& options);

}  // namespace armopt::control
