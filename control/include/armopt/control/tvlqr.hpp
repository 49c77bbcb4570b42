// Time-varying LQR along a trajectory (the reference point is Drake's
// FiniteHorizonLinearQuadraticRegulator, here in its discrete-time form at the controller rate).
//
// On the ticks t_k = k h of a TrackingReference (control/include/armopt/control/reference.hpp),
// with the deviations dx_k = x_k - x_ref,k and du_k = u_k - u_ff,k, the design minimizes
//   J = sum_(k=0)^(N-1) (dx_k' Q dx_k + du_k' R du_k) + dx_N' Q_f dx_N
// subject to dx_(k+1) = A_k dx_k + B_k du_k, where A_k, B_k are the Jacobians of the exact
// one-period map of the planning model (control/include/armopt/control/period_map.hpp) from
// x_ref,k under the held u_ff,k. The backward Riccati recursion (Joseph form, symmetric by
// construction)
//   K_k = (R + B_k' S_(k+1) B_k)^-1 B_k' S_(k+1) A_k,
//   S_k = Q + K_k' R K_k + (A_k - B_k K_k)' S_(k+1) (A_k - B_k K_k),   S_N = Q_f,
// gives u_k = u_ff,k - K_k (x_k - x_ref,k) (B. D. O. Anderson and J. B. Moore, Optimal Control:
// Linear Quadratic Methods, Prentice Hall 1990, §2.4). Q_f is by default the infinite-horizon S of
// the discrete LQR at the final state (control::discreteTimeLinearQuadraticRegulator in lqr.hpp, at
// the same period, Q and R): the cost-to-go of the hold that follows, so the last gains already
// stabilize what comes after the trajectory instead of relaxing towards an arbitrary terminal
// weight. After the trajectory the discrete LQR holds the final state: u = u_hold - K_inf (x - x_f).
//
// Returns the gains, the cost-to-go matrices, the reference on the ticks and the hold; exports
// them as CSV or JSON (docs/formats.md, "TVLQR gains"). Errors: std::invalid_argument with what to
// change.
#pragma once

#include "armopt/control/lqr.hpp"
#include "armopt/control/period_map.hpp"
#include "armopt/control/reference.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <optional>
#include <string>
#include <vector>

namespace armopt::control {

// The default per-step weights for an n-joint arm at 100 Hz (see TvlqrOptions): Q = diag(q_weight
// on every angle, qd_weight on every velocity), R = r_weight I.
Eigen::MatrixXd defaultTrackingQ(int joints);
Eigen::MatrixXd defaultTrackingR(int joints);

// The period maps of the design: Gragg-Bulirsch-Stoer extrapolation at rtol = atol = 1e-9. The
// issue's bar is A_k, B_k within 1e-8 of the exact flow's sensitivities; the error control bounds
// the lower-order solution of each step's table (T_(j,j-1)) a decade below it, and the step keeps
// the higher-order T_jj: measured along SU-1, 1.8e-10 off DOPRI5 at rtol 1e-13 over the 300
// periods (tests/control/test_tvlqr_period_map.cpp), for 17 instead of 23 evaluations per period
// at the map's own default rtol 1e-11.
inline PeriodMapOptions tvlqrPeriodMapDefaults() {
  PeriodMapOptions o;
  o.integrator.rtol = 1e-9;
  o.integrator.atol = 1e-9;
  return o;
}

// The design's period maps run in chunks of this many consecutive periods, each chunk on one map
// that starts from a fresh step proposal (PeriodMap::resetStepProposal), the chunks shared out
// among the threads: A_k, B_k are then bit for bit the same for any thread count. 25 periods make
// 12 chunks along a 3 s trajectory at 100 Hz, enough to keep 2-4 threads busy to the end, while
// the fresh start (at worst one rejected first step) comes once per 25 periods.
inline constexpr int kTvlqrPeriodsPerChunk = 25;

struct TvlqrOptions {
  // Per-step state weight (nx x nx); empty = defaultTrackingQ: 100 per rad^2 of angle, 1 per
  // (rad/s)^2 of velocity. An angle error of 0.1 rad then costs as much as 1 N m of extra torque
  // (R = I per N m^2), which puts the upright hold's slowest closed-loop mode at ~0.3 s: fast enough
  // to settle within the 1 s hold to well under 0.02 rad, while the gains (~50 N m/rad) keep the
  // torque noise of sigma_q = 1e-3 rad sensing well under 1 N m. The velocity weight damps without
  // amplifying the velocity noise (sigma_qd = 1e-2 rad/s) into the torques.
  Eigen::MatrixXd Q;
  // Per-step control weight (nu x nu); empty = defaultTrackingR = I (per N m^2).
  Eigen::MatrixXd R;
  // Terminal weight (nx x nx); none = the hold's infinite-horizon S (above).
  std::optional<Eigen::MatrixXd> Qf;
  // The period maps' integrator (tvlqrPeriodMapDefaults: the tolerances from the 1e-8 bar).
  PeriodMapOptions period_map = tvlqrPeriodMapDefaults();
  // The hold's Riccati solver.
  DareOptions dare;
  // Threads for the period maps (0: std::thread::hardware_concurrency()). All cores by default:
  // the maps are independent given the reference and dominate the design's cost, the result does
  // not depend on the count (kTvlqrPeriodsPerChunk), and the threads end with the design. The
  // backward Riccati recursion that follows is serial.
  int threads = 0;
};

// The finite-horizon recursion alone, for any (A_k, B_k), k = 0..N-1: K (N gains, nu x nx) and S
// (N + 1 matrices, S[N] = Qf). Refuses sizes that do not fit and an R that is not positive
// definite.
struct FiniteHorizonLqr {
  std::vector<Eigen::MatrixXd> K;
  std::vector<Eigen::MatrixXd> S;
};
FiniteHorizonLqr finiteHorizonDiscreteLqr(const std::vector<Eigen::MatrixXd>& A, const std::vector<Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Qf);

struct Tvlqr {
  double period = 0.0;               // h (s)
  Eigen::VectorXd t;                 // t_k = k h, k = 0..N
  Eigen::MatrixXd x_ref;             // nx x (N + 1): reference at the ticks (x_f past T)
  Eigen::MatrixXd u_ff;              // nu x N: the held feed-forward per period
  std::vector<Eigen::MatrixXd> A, B;  // N period-map Jacobians along the reference
  std::vector<Eigen::MatrixXd> K;     // N gains: u_k = u_ff,k - K_k (x_k - x_ref,k)
  std::vector<Eigen::MatrixXd> S;     // N + 1 cost-to-go matrices, S[N] = Q_f
  // |Phi(x_ref,k, u_ff,k) - x_ref,k+1|_inf per period (rad, rad/s): how far the nominal plant under
  // the held feed-forward leaves the reference in one period (the transcription's own error plus
  // the hold's), the disturbance the feedback corrects on the exact plant.
  Eigen::VectorXd hold_defect;
  Eigen::MatrixXd Q, R, Qf;
  // The discrete LQR at the final state that holds it after the trajectory (its x_equilibrium,
  // u_equilibrium, K, S); for a generic design (no arm model) its K and S are empty.
  EquilibriumLqr hold;
  double design_seconds = 0.0;       // wall time of the design
  long integrator_evaluations = 0;   // right-hand sides of the period maps

  int ticks() const { return static_cast<int>(K.size()); }
};

// The arm design along `reference` (built by armReference: it carries the planning model). Refuses
// a reference without a model, weights of the wrong size, Q not positive semi-definite or R not
// positive definite (as the Riccati solvers do).
Tvlqr designTvlqr(const TrackingReference& reference, const TvlqrOptions& options = {});

// The generic design, for any system: A_k, B_k from the period map of `dynamics` along the
// reference (one thread: a ContinuousDynamics may keep workspaces of its own; the same chunks,
// so the same numbers as the threaded arm design would give), then the recursion from S_N = Qf.
// `hold` is left empty.
Tvlqr designTvlqr(const optimal_control::ContinuousDynamics& dynamics, const TrackingReference& reference,
                  const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                  const Eigen::Ref<const Eigen::MatrixXd>& Qf, const PeriodMapOptions& options = {});

// The gains as a table (docs/formats.md, "TVLQR gains"): one row per tick k = 0..N, columns t,
// q1_ref..qdn_ref, u1_ff..un_ff, K<i>_<j> (row i, column j, 1-based, row-major), S<i>_<j>; the
// row at t_N carries the hold: u_hold, K_inf and S_N.
std::vector<std::string> tvlqrGainColumns(const Tvlqr& gains);
Eigen::MatrixXd tvlqrGainTable(const Tvlqr& gains);
void writeTvlqrGainsCsv(const std::string& path, const Tvlqr& gains);
// The same as JSON: {"format": "armopt tvlqr 1", "period", "t", "x_ref", "u_ff", "K", "S", "Q",
// "R", "Qf", "hold": {"x", "u", "K", "S"}} (matrices as arrays of rows).
nlohmann::json tvlqrGainsJson(const Tvlqr& gains);
void writeTvlqrGainsJson(const std::string& path, const Tvlqr& gains);

}  // namespace armopt::control
