// Generic ODE integrators for x' = f(t, x): fixed-step classical Runge-Kutta 4 and the adaptive
// Dormand-Prince 5(4) pair with dense output.
//
// The right-hand side is any callable `rhs(double t, const Eigen::VectorXd& x, Eigen::VectorXd& xdot)`
// passed as a template argument (inlined, no std::function on the hot path). `xdot` arrives sized
// to n; rhs must write all n entries and must not resize it. Each integrator object holds its
// workspace, sized once by the constructor: stepping allocates nothing.
//
// Half-open segments. `integrate(t0, t1, ...)` evaluates the right-hand side only at times in
// [t0, t1) and, with breakpoints b_1 < b_2 < ..., only inside the half-open segments [b_k, b_(k+1)):
// a stage that falls exactly on the end of its segment (the c = 1 stages of the step that lands
// there) is evaluated at the largest double below it, std::nextafter(b, -inf). A right-continuous,
// piecewise-smooth f (a zero-order-hold input: u(t) = u_k for t_k <= t < t_(k+1)) is therefore seen
// as smooth by every step, which is what makes the integration across a jump exact up to the
// method's error on the smooth pieces. (The shift is one ulp in t: invisible for a continuous f.)
//
// Sources: RK4 — E. Hairer, S. P. Nørsett, G. Wanner, Solving Ordinary Differential Equations I,
// 2nd ed., Springer 1993, §II.1, Table 1.2 (left). DOPRI5 — same book, §II.5 Table 5.2 (the
// coefficients), §II.4 (error norm (4.11), step-size control (4.12)-(4.13), initial step (the
// "hinit" algorithm, p. 169)), §II.6 (dense output, the continuous extension of order 4) and the
// authors' Fortran code dopri5.f (subroutines DOPCOR, HINIT and CONTD5), which this follows,
// including its PI ("Lund") stabilization of the controller, FSAL and the 1.01 rule at the end.
#pragma once

#include <Eigen/Core>

#include <limits>
#include <span>
#include <stdexcept>
#include <string>

namespace armopt::core {

// Counters, accumulated over every call until resetStats().
struct IntegratorStats {
  long steps = 0;        // attempted steps: accepted + rejected
  long accepted = 0;     // accepted steps
  long rejected = 0;     // steps rejected by the error test (DOPRI5; always 0 for RK4)
  long evaluations = 0;  // calls of the right-hand side
};

// Thrown when an adaptive integration cannot finish: too many steps, or the step size underflows
// (the problem is stiff, singular or blows up). `t()` is the time reached.
class IntegrationError : public std::runtime_error {
 public:
  IntegrationError(const std::string& what, double t_reached)
      : std::runtime_error(what), t_(t_reached) {}
  double t() const { return t_; }

 private:
  double t_;
};

// The largest double below t: where a stage that falls on the end of a segment is evaluated.
double leftLimit(double t);

// ---------------------------------------------------------------------------------------------
// Classical fourth-order Runge-Kutta with a fixed step.
class RungeKutta4 {
 public:
  explicit RungeKutta4(int n);
  int size() const { return n_; }

  // One step in place: x(t) -> x(t + h). Stages at t, t + h/2, t + h/2, t + h.
  template <class Rhs>
  void step(Rhs&& rhs, double t, double h, Eigen::VectorXd& x);

  // `steps` equal steps from t0 to t1 in place. Step k starts at t0 + k (t1 - t0) / steps
  // (computed directly, not accumulated) and the last one ends exactly at t1; the evaluations at
  // t1 itself use leftLimit(t1) (the half-open rule above). Requires steps >= 1 and t1 >= t0.
  template <class Rhs>
  void integrate(Rhs&& rhs, double t0, double t1, int steps, Eigen::VectorXd& x);

  const IntegratorStats& stats() const { return stats_; }
  void resetStats() { stats_ = {}; }

 private:
  template <class Rhs>
  void stepTo(Rhs&& rhs, double t, double t_next, double t_end_eval, Eigen::VectorXd& x);

  int n_;
  Eigen::VectorXd k1_, k2_, k3_, k4_, tmp_;
  IntegratorStats stats_;
};

// ---------------------------------------------------------------------------------------------
// Options of the adaptive Dormand-Prince integrator. The defaults are those of Hairer's dopri5.f
// unless said otherwise.
struct Dopri5Options {
  // Relative tolerance of the local error per step (error norm below). 1e-6: a general-purpose
  // default (about six correct digits per step), the usual default of adaptive codes (dopri5.f
  // leaves it to the caller). Callers who need more say so: simulate() uses 1e-10.
  double rtol = 1e-6;
  // Absolute tolerance, in the units of x: the error allowed where x passes through zero, where a
  // relative tolerance alone would demand impossible accuracy. 1e-9 = rtol * 1e-3: keeps rtol in
  // charge for components of order 1e-3 and above.
  double atol = 1e-9;
  // Safety factor in the step-size proposal h_new = h * safety * err^(-1/5): aims a little below
  // the tolerance so that the next step is likely accepted (dopri5.f: 0.9).
  double safety = 0.9;
  // Bounds on h_new / h: never shrink by more than 5x or grow by more than 10x in one step, which
  // keeps a single bad error estimate from wrecking the step size (dopri5.f: FAC1 = 0.2, FAC2 = 10).
  double min_factor = 0.2;
  double max_factor = 10.0;
  // Exponent of the PI ("Lund") stabilization: h_new = h * safety * err^-(0.2 - 0.75 beta) *
  // err_prev^beta; damps step-size oscillation when stability, not accuracy, limits the step
  // (dopri5.f: 0.04, recommended for DOPRI5 in Hairer-Wanner II §IV.2). 0 gives the plain I
  // controller.
  double beta = 0.04;
  // First step; 0 = estimate it with Hairer's "hinit" (one extra evaluation), which adapts to the
  // problem's scale instead of trusting a guess.
  double initial_step = 0.0;
  // Largest step; infinity = only the interval length bounds it (dopri5.f: HMAX = XEND - X).
  // Set it when f has features narrower than the steps could jump over.
  double max_step = std::numeric_limits<double>::infinity();
  // Attempted steps (accepted and rejected) allowed per integrate() call (one run) before
  // IntegrationError, which names the cap and the time reached: a guard against a stiff or
  // singular problem looping for ever (dopri5.f: NMAX = 100000). The shipped uses need far fewer
  // (a second of the default arm's motion at rtol 1e-10: a few hundred); 1e5 steps of a 3-link
  // arm take ~0.5 s. Callers integrating long runs in one call raise it (simulate()).
  long max_steps = 100000;

  // Throws std::invalid_argument naming the field when an option is out of range.
  void validate() const;
};

// Adaptive Dormand-Prince 5(4) with FSAL, PI step-size control and 4th-order dense output.
//
// Error norm of a step (Hairer (4.11)): err = sqrt(mean_i (e_i / (atol + rtol max(|x_i|, |xnew_i|)))^2)
// with e the difference of the embedded 4th- and the 5th-order solutions; a step is accepted when
// err <= 1 and the solution is advanced with the 5th-order result (local extrapolation).
//
// Forward integration only (t1 >= t0).
class Dopri5 {
 public:
  explicit Dopri5(int n, const Dopri5Options& options = {});
  int size() const { return n_; }
  const Dopri5Options& options() const { return opt_; }
  void setOptions(const Dopri5Options& options);

  // Integrates x in place from t0 to t1 (the last step lands exactly on t1).
  // - outputs: times in [t0, t1], non-decreasing. For each, observer(t, x_t) is called, in order,
  //   with x_t from the dense output of the step that covers t (exactly the step's end state when
  //   t is a step end, and the initial state at t0). Outputs never shorten a step.
  // - breakpoints: strictly increasing times; those in (t0, t1) are landed on exactly and never
  //   stepped across; the integration restarts there (new first-stage evaluation at b itself,
  //   controller memory reset; the step size carries over). Others are ignored.
  // Throws std::invalid_argument on bad arguments (sizes, unsorted times, non-finite x0),
  // IntegrationError when max_steps is exceeded, the step size underflows, or the right-hand side
  // is not finite at an accepted (finite) state; the message names the time reached.
  template <class Rhs, class Observer>
  void integrate(Rhs&& rhs, double t0, double t1, Eigen::VectorXd& x, std::span<const double> outputs,
                 Observer&& observer, std::span<const double> breakpoints = {});
  template <class Rhs>
  void integrate(Rhs&& rhs, double t0, double t1, Eigen::VectorXd& x,
                 std::span<const double> breakpoints = {});

  // The dense output (Hairer's CONTD5) of the last accepted step at t in
  // [lastStepStart(), lastStepEnd()]; writes n entries into `out` (resized if needed).
  void denseOutput(double t, Eigen::VectorXd& out) const;
  double lastStepStart() const { return t_old_; }
  double lastStepEnd() const { return t_new_; }
  // The step size the controller proposes next (after integrate, for a continuation).
  double proposedStep() const { return h_; }

  const IntegratorStats& stats() const { return stats_; }
  void resetStats() { stats_ = {}; }

 private:
  // Hairer's HINIT: a first step from the sizes of x, f and an estimate of x''.
  template <class Rhs>
  double initialStep(Rhs& rhs, double t, const Eigen::VectorXd& x, double h_max, double t_eval_max);
  double errorNorm(const Eigen::VectorXd& x_old, const Eigen::VectorXd& x_new) const;
  void prepareDense(const Eigen::VectorXd& x, double h);
  [[noreturn]] void throwTooManySteps(double t, double t1) const;
  [[noreturn]] void throwUnderflow(double t, double h, bool nonfinite) const;
  [[noreturn]] void throwNonFinite(double t, const Eigen::VectorXd& x) const;

  int n_;
  Dopri5Options opt_;
  // Stages k1..k7 (k7 = f(t + h, x_new) becomes the next k1: FSAL), stage argument, new state,
  // embedded error, dense-output coefficients r1..r5, one dense-output value.
  Eigen::VectorXd k1_, k2_, k3_, k4_, k5_, k6_, k7_, arg_, xnew_, err_;
  Eigen::VectorXd r1_, r2_, r3_, r4_, r5_, xout_;
  double t_old_ = 0.0, t_new_ = 0.0, h_last_ = 0.0;
  double h_ = 0.0;  // next step size
  IntegratorStats stats_;
};

}  // namespace armopt::core

#include "armopt/core/integrators.hxx"
