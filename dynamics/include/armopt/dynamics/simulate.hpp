// The arm simulator: integrates x = (q, qd), xdot = (qd, aba(q, qd, u)) under a given input and
// records it at a fixed rate, as an experiment would (docs/formats.md, `armopt simulate`).
#pragma once

#include "armopt/core/integrators.hpp"
#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace armopt::dynamics {

// The motor torques u(t) driving the simulation.
class Input {
 public:
  enum class Kind { Zero, ZeroOrderHold, Callback };
  // A controller: writes u (arriving sized to the number of joints; must stay that size) from the
  // time and the true (noise-free) state. Continuous in time: no breakpoints.
  using Callback = std::function<void(double t, const Eigen::VectorXd& x, Eigen::VectorXd& u)>;

  // u = 0 (the default).
  Input() = default;
  static Input zero() { return Input(); }

  // Zero-order hold of the rows (t_k, u_k), times strictly increasing, one row of `values` per time:
  //   u(t) = u_k for t_k <= t < t_(k+1), held past the last row (u = u_last for t >= t_last), and
  //   u = u_0 before the first row (t < t_0), so that a table starting after t = 0 holds its first
  //   value from the start instead of jumping from an invented zero.
  // The row times are breakpoints of the integration: it lands on them and restarts there.
  // Throws std::invalid_argument on no rows, size mismatch, non-finite values or times that do not
  // increase.
  static Input zeroOrderHold(Eigen::VectorXd times, Eigen::MatrixXd values);
  // The same from a table with columns t and u1..u<joints> found by name (others are ignored; a
  // column u<joints+1> is refused: the table was made for a bigger arm). Errors name the table
  // (its file) and, for times that do not increase, the line.
  static Input zeroOrderHold(const core::Table& table, int joints);

  static Input callback(Callback f);

  Kind kind() const { return kind_; }
  // Number of inputs of a zero-order hold (0 for the other kinds, which adapt to the model).
  int size() const { return static_cast<int>(values_.cols()); }
  const Eigen::VectorXd& times() const { return times_; }
  const Eigen::MatrixXd& values() const { return values_; }
  const Callback& function() const { return callback_; }

  // The zero-order-hold row in force at t (the rule above). Kind::ZeroOrderHold only.
  int rowAt(double t) const;

 private:
  Kind kind_ = Kind::Zero;
  Eigen::VectorXd times_;
  Eigen::MatrixXd values_;
  Callback callback_;
};

enum class IntegratorKind { Dopri5, RungeKutta4 };

struct SimulateOptions {
  // Adaptive Dormand-Prince 5(4) by default: error controlled, and samples come from its dense
  // output without shortening steps. RungeKutta4: fixed steps of at most rk4_step (for comparison
  // and for reproducing fixed-step results).
  IntegratorKind integrator = IntegratorKind::Dopri5;
  // Relative tolerance per step. 1e-10 (docs/formats.md's default for `armopt simulate`): the simulated
  // log stands in for a measurement and is used to judge identification and optimal trajectories
  // (local_error needs rtol <= 1e-10), so integration error must sit orders of magnitude below any
  // realistic sensor noise (~1e-4 rad) and below the optimizers' tolerances (~1e-8), while staying
  // above the ~1e-15 rounding floor of double precision; DOPRI5 reaches it at a few hundred steps
  // per second of arm motion.
  double rtol = 1e-10;
  // Absolute tolerance (rad, rad/s). 1e-12 = rtol * 1e-2: rtol governs every component bigger than
  // 0.01 rad or rad/s, and a joint passing through zero is still held to 1e-12 absolute, far below
  // anything a log records.
  double atol = 1e-12;
  // DOPRI5 step budget for the whole run (accepted + rejected), a guard against a run that cannot
  // finish (stiff, singular): past it IntegrationError names the cap and the time reached.
  // 2e6: ten minutes of an input table at 1 kHz (every row is a breakpoint: one or two steps
  // each) with a margin, while a 10 s log of the default arm at 100 Hz needs ~3000 and a light
  // link (0.02 x 0.1 x 0.02 m) under friction 1e3, stiff but finishable, ~1e6 for 1 s. A run
  // whose step size has collapsed stops long before the cap: every max(1e4, max_steps / 100)
  // steps the pace of the last window is projected to the end, and a projection over 10 x
  // max_steps ends the run with IntegrationError saying so (a 1 mg link under friction 1e4 stops
  // after 2e4 steps instead of at the cap; README, Command line, has the times).
  long max_steps = 2'000'000;
  // Largest RK4 step (s). 1 ms: the default arm's fastest motions (swinging periods ~1 s, speeds of
  // a few rad/s) are resolved with a local error ~(h/tau)^5 ~ 1e-12 per step; sample intervals and
  // input rows are always landed on exactly.
  double rk4_step = 1e-3;
  // Standard deviations of iid Gaussian noise added to the recorded q (rad) and qd (rad/s), after
  // integration (the simulated motion itself is noise-free; recorded u is the true u). 0 = none.
  // At most max_sigma_q and max_sigma_qd (docs/formats.md): beyond them the log is noise alone
  // (10 rad is a turn and a half), and 1e308 would write inf.
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
  static constexpr double max_sigma_q = 10.0;     // rad
  static constexpr double max_sigma_qd = 1000.0;  // rad/s
  // Seed of the std::mt19937_64 that draws the noise (docs/formats.md: seed 0 by default).
  std::uint64_t seed = 0;
};

// A recorded run: one row per sample (t, q, qd, u: core::JointLog, with qd always recorded; u is
// the input in force at each sample time), and the integrator's statistics.
struct SimulationLog : core::JointLog {
  core::IntegratorStats stats;  // of the integration
};

// Sample times of a run of `duration` at `rate_hz`: t_k = k / rate_hz for k = 0 .. count - 1 with
// count = floor(duration * rate_hz + 1e-9) + 1, the last one exactly `duration` when
// duration * rate_hz is within 1e-9 of an integer.
Eigen::VectorXd sampleTimes(double duration, double rate_hz);

// Simulates from x0 = (q, qd) for `duration` seconds, sampling at t = 0, 1/rate_hz, ..., duration
// (sampleTimes). Each sample holds q, qd (plus noise when asked) and the u in force at that time
// (the zero-order-hold row at t, or the callback at the true state). Noise: row by row, n draws for
// q then n for qd from N(0, 1), scaled by sigma_q and sigma_qd (all drawn whenever either sigma is
// non-zero, so the q noise of a seed does not depend on sigma_qd).
// Throws std::invalid_argument for x0 of the wrong size, not finite or beyond StateLimits (model.hpp),
// non-positive or non-finite
// duration or rate, an input for another number of joints, negative noise levels or bad options;
// IntegrationError when the integration cannot finish.
SimulationLog simulate(const Model& model, const Eigen::VectorXd& x0, const Input& input, double duration,
                       double rate_hz, const SimulateOptions& options = {});

// Writes the log as CSV (columns t, q1..qn, qd1..qdn, u1..un; 17 significant digits), whole or not
// at all.
void writeSimulationLog(const std::string& path, const SimulationLog& log);

}  // namespace armopt::dynamics
