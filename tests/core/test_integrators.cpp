// Tests of the generic integrators (integrators.hpp): RK4 convergence order, DOPRI5 accuracy
// against closed-form solutions, dense output, breakpoints, statistics and failure modes.
// (That stepping allocates nothing is checked in the nomalloc binary, which alone is compiled
// with EIGEN_RUNTIME_NO_MALLOC: defining it in one file of a multi-file binary would be an ODR
// violation that the linker may resolve by silently disarming the check.)

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/core/integrators.hpp"
#include "armopt/dynamics/model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace ad = armopt::core;
using Eigen::VectorXd;

namespace {

// x' = -x, x(0) = 1: x = exp(-t).
struct Decay {
  void operator()(double, const VectorXd& x, VectorXd& xd) const { xd = -x; }
};

// Harmonic oscillator x'' = -x as (x, v): x = cos t, v = -sin t from (1, 0).
struct Oscillator {
  void operator()(double, const VectorXd& x, VectorXd& xd) const {
    xd[0] = x[1];
    xd[1] = -x[0];
  }
};
VectorXd oscillatorExact(double t) {
  VectorXd x(2);
  x << std::cos(t), -std::sin(t);
  return x;
}

// y' = y cos t, y(0) = 1: y = exp(sin t).
struct CosGrowth {
  void operator()(double t, const VectorXd& x, VectorXd& xd) const { xd[0] = x[0] * std::cos(t); }
};

double rk4DecayError(int steps) {
  armopt::core::RungeKutta4 rk(1);
  VectorXd x = VectorXd::Ones(1);
  rk.integrate(Decay{}, 0.0, 1.0, steps, x);
  return std::abs(x[0] - std::exp(-1.0));
}

double rk4OscillatorError(int steps) {
  armopt::core::RungeKutta4 rk(2);
  VectorXd x = oscillatorExact(0.0);
  const double T = 2.0 * std::numbers::pi;
  rk.integrate(Oscillator{}, 0.0, T, steps, x);
  return (x - oscillatorExact(T)).norm();
}

}  // namespace

// Global error of a 4th-order method is C h^4 (1 + O(h)): halving h divides it by 16 as h -> 0.
// The band [15, 17] allows the O(h) correction at these step sizes (h <= 0.1 for the decay, measured
// ratios 16.7, 16.3, 16.2; h <= 2pi/20 for the oscillator, measured 15.99-16.00) and still excludes
// order 3 (ratio 8) and order 5 (32). The errors stay above 7e-11, far above rounding (~1e-16 per step).
TEST(IntegratorRk4, GlobalOrderFourOnDecay) {
  for (int n : {10, 20, 40}) {
    const double ratio = rk4DecayError(n) / rk4DecayError(2 * n);
    EXPECT_GT(ratio, 15.0) << "N = " << n;
    EXPECT_LT(ratio, 17.0) << "N = " << n;
  }
}

TEST(IntegratorRk4, GlobalOrderFourOnHarmonicOscillator) {
  for (int n : {20, 40, 80}) {
    const double ratio = rk4OscillatorError(n) / rk4OscillatorError(2 * n);
    EXPECT_GT(ratio, 15.0) << "N = " << n;
    EXPECT_LT(ratio, 17.0) << "N = " << n;
  }
}

TEST(IntegratorRk4, StatsAndExactEnd) {
  armopt::core::RungeKutta4 rk(2);
  VectorXd x = oscillatorExact(0.0);
  // The last step ends exactly at t1 and the end time is not accumulated: check via a rhs that
  // records the largest time it saw (must be below 0.7: the half-open rule at t1).
  double t_max = -1.0;
  auto rhs = [&](double t, const VectorXd& y, VectorXd& yd) {
    t_max = std::max(t_max, t);
    Oscillator{}(t, y, yd);
  };
  rk.integrate(rhs, 0.0, 0.7, 7, x);
  EXPECT_EQ(rk.stats().steps, 7);
  EXPECT_EQ(rk.stats().evaluations, 28);
  EXPECT_EQ(rk.stats().rejected, 0);
  EXPECT_LT(t_max, 0.7);
  EXPECT_EQ(t_max, armopt::core::leftLimit(0.7));
  EXPECT_THROW(rk.integrate(rhs, 0.0, 1.0, 0, x), std::invalid_argument);
  VectorXd wrong(3);
  EXPECT_THROW(rk.integrate(rhs, 0.0, 1.0, 1, wrong), std::invalid_argument);
}

// DOPRI5 controls the local error per step; the global error after many steps is a multiple of the
// tolerance that grows with the length of the run (on this neutral problem the phase error of each
// step adds up). Measured: 38-39x tol after 20 periods at every tolerance (500-3100 steps). Bound:
// 100x tol for a state of size 1, and the global error must shrink with the tolerance (tolerance
// proportionality: 100x tighter tol, measured 100x smaller error, required > 30x).
TEST(IntegratorDopri5, HarmonicOscillatorManyPeriods) {
  const double T = 40.0 * std::numbers::pi;  // 20 periods
  double previous = 0.0;
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    armopt::core::Dopri5Options opt;
    opt.rtol = tol;
    opt.atol = tol;
    armopt::core::Dopri5 solver(2, opt);
    VectorXd x = oscillatorExact(0.0);
    solver.integrate(Oscillator{}, 0.0, T, x);
    const double err = (x - oscillatorExact(T)).lpNorm<Eigen::Infinity>();
    EXPECT_LT(err, 100.0 * tol) << "tol = " << tol;
    if (previous > 0.0) {
      EXPECT_LT(err, previous / 30.0) << "tol = " << tol;
    }
    previous = err;
    // FSAL: 6 evaluations per attempted step, plus the first f and hinit's Euler probe.
    EXPECT_EQ(solver.stats().evaluations, 6 * solver.stats().steps + 2);
    EXPECT_EQ(solver.stats().steps, solver.stats().accepted + solver.stats().rejected);
  }
}

// y' = y cos t: a time-dependent right-hand side with a solution varying over [e^-1, e]. Measured
// worst relative error at the 201 outputs 5x and 9x rtol; bound 100x rtol as above (3 periods).
TEST(IntegratorDopri5, CosGrowthMeetsTolerance) {
  for (double tol : {1e-7, 1e-10}) {
    armopt::core::Dopri5Options opt;
    opt.rtol = tol;
    opt.atol = tol * 1e-2;
    armopt::core::Dopri5 solver(1, opt);
    VectorXd x = VectorXd::Ones(1);
    std::vector<double> outs;
    for (int k = 0; k <= 200; ++k) outs.push_back(0.1 * k);
    double worst = 0.0;
    solver.integrate(CosGrowth{}, 0.0, 20.0, x, outs, [&](double t, const VectorXd& y) {
      const double exact = std::exp(std::sin(t));
      worst = std::max(worst, std::abs(y[0] - exact) / exact);
    });
    EXPECT_LT(worst, 100.0 * tol) << "tol = " << tol;
    EXPECT_NEAR(x[0], std::exp(std::sin(20.0)), 100.0 * tol * std::exp(1.0));
  }
}

// Dense output: 4th-order interpolant between steps, with an error of the same order as the step's
// local error. Check at 2001 points (about 20 per step: 101 steps of ~0.1) against the closed form:
// measured worst 3x tol, which includes the global error accumulated over 1.6 periods; bound 20x
// tol. And asking for outputs must change no step.
TEST(IntegratorDopri5, DenseOutputBetweenSteps) {
  const double tol = 1e-8;
  armopt::core::Dopri5Options opt;
  opt.rtol = tol;
  opt.atol = tol;
  const double T = 10.0;
  std::vector<double> outs;
  for (int k = 0; k <= 2000; ++k) outs.push_back(T * k / 2000.0);

  armopt::core::Dopri5 plain(2, opt);
  VectorXd x_plain = oscillatorExact(0.0);
  plain.integrate(Oscillator{}, 0.0, T, x_plain);

  armopt::core::Dopri5 dense(2, opt);
  VectorXd x = oscillatorExact(0.0);
  double worst = 0.0;
  int calls = 0;
  double t_prev = -1.0;
  dense.integrate(Oscillator{}, 0.0, T, x, outs, [&](double t, const VectorXd& y) {
    EXPECT_GE(t, t_prev);  // in order
    t_prev = t;
    EXPECT_EQ(t, outs[calls]);
    ++calls;
    worst = std::max(worst, (y - oscillatorExact(t)).lpNorm<Eigen::Infinity>());
  });
  EXPECT_EQ(calls, 2001);
  EXPECT_LT(worst, 20.0 * tol);
  EXPECT_GT(plain.stats().accepted, 10);  // so the 2000 outputs really fall between steps
  EXPECT_LT(plain.stats().accepted, 200);
  EXPECT_EQ(dense.stats().steps, plain.stats().steps);
  EXPECT_EQ(dense.stats().evaluations, plain.stats().evaluations);
  EXPECT_EQ(x, x_plain);  // bit-identical: outputs do not influence the steps

  // The interpolant reproduces the ends of the last step exactly (to rounding).
  VectorXd y;
  dense.denseOutput(dense.lastStepEnd(), y);
  EXPECT_LT((y - x).lpNorm<Eigen::Infinity>(), 1e-15);
}

// A right-hand side that jumps at t = 0.3. With a breakpoint there the integrator lands on 0.3,
// evaluates the step that ends there with the left value (the half-open rule) and restarts, so each
// smooth piece is integrated to the tolerance. Piecewise-constant f: DOPRI5 is exact for it, so
// the result must equal the closed form to rounding (1e-14); without the breakpoint the same run
// is off by far more (measured 5e-10, after 31 rejected steps: the step across the jump sees an
// O(h) error that the controller must hunt down by shrinking the step).
TEST(IntegratorDopri5, BreakpointWithDiscontinuousRhs) {
  const double tb = 0.3;
  double t_seen_max_left = -1.0;  // largest time at which the left branch was evaluated
  auto rhs = [&](double t, const VectorXd&, VectorXd& xd) {
    if (t < tb) {
      xd[0] = 1.0;
      t_seen_max_left = std::max(t_seen_max_left, t);
    } else {
      xd[0] = -2.0;
    }
  };
  auto exact = [&](double t) { return t < tb ? t : tb - 2.0 * (t - tb); };
  const std::vector<double> bps{tb};
  const std::vector<double> outs{0.1, 0.2, 0.3, 0.5, 1.0};
  armopt::core::Dopri5Options opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-12;
  armopt::core::Dopri5 solver(1, opt);
  VectorXd x = VectorXd::Zero(1);
  std::vector<double> got;
  solver.integrate(rhs, 0.0, 1.0, x, outs, [&](double, const VectorXd& y) { got.push_back(y[0]); }, bps);
  ASSERT_EQ(got.size(), outs.size());
  for (std::size_t k = 0; k < outs.size(); ++k) EXPECT_NEAR(got[k], exact(outs[k]), 1e-14) << "t = " << outs[k];
  EXPECT_NEAR(x[0], exact(1.0), 1e-14);
  EXPECT_EQ(t_seen_max_left, armopt::core::leftLimit(tb));  // reached the left limit, never beyond
  EXPECT_EQ(solver.stats().rejected, 0);

  armopt::core::Dopri5 blind(1, opt);
  VectorXd y = VectorXd::Zero(1);
  blind.integrate(rhs, 0.0, 1.0, y);
  EXPECT_GT(std::abs(y[0] - exact(1.0)), 1e-13);  // worse than with the breakpoint...
  EXPECT_GT(blind.stats().rejected, 0);           // ...and found the hard way
}

// A forced oscillator x'' = -x + f(t) with f switching from 1 to -2 at t = 0.3 (smooth pieces,
// closed form f + (x0 - f) cos(t - t0) + v0 sin(t - t0) on each). Bound 100x tol as above (< 1
// period).
TEST(IntegratorDopri5, BreakpointForcedOscillator) {
  const double tb = 0.3, tol = 1e-10;
  auto force = [&](double t) { return t < tb ? 1.0 : -2.0; };
  auto rhs = [&](double t, const VectorXd& x, VectorXd& xd) {
    xd[0] = x[1];
    xd[1] = -x[0] + force(t);
  };
  auto piece = [](double x0, double v0, double f, double dt) {
    VectorXd x(2);
    x << f + (x0 - f) * std::cos(dt) + v0 * std::sin(dt), -(x0 - f) * std::sin(dt) + v0 * std::cos(dt);
    return x;
  };
  const VectorXd at_tb = piece(1.0, 0.0, 1.0, tb);
  const VectorXd at_end = piece(at_tb[0], at_tb[1], -2.0, 5.0 - tb);
  armopt::core::Dopri5Options opt;
  opt.rtol = tol;
  opt.atol = tol;
  armopt::core::Dopri5 solver(2, opt);
  VectorXd x(2);
  x << 1.0, 0.0;
  const std::vector<double> bps{tb};
  const std::vector<double> outs{tb};
  VectorXd x_tb;
  solver.integrate(rhs, 0.0, 5.0, x, outs, [&](double, const VectorXd& y) { x_tb = y; }, bps);
  EXPECT_LT((x_tb - at_tb).lpNorm<Eigen::Infinity>(), 100.0 * tol);
  EXPECT_LT((x - at_end).lpNorm<Eigen::Infinity>(), 100.0 * tol);
  // Restart at the breakpoint: one extra first-stage evaluation.
  EXPECT_EQ(solver.stats().evaluations, 6 * solver.stats().steps + 3);
}

TEST(IntegratorDopri5, MaxStepsExceededThrows) {
  armopt::core::Dopri5Options opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-10;
  opt.max_steps = 20;
  armopt::core::Dopri5 solver(2, opt);
  VectorXd x = oscillatorExact(0.0);
  try {
    solver.integrate(Oscillator{}, 0.0, 100.0, x);
    FAIL() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    EXPECT_NE(std::string(e.what()).find("max_steps = 20"), std::string::npos) << e.what();
    EXPECT_GT(e.t(), 0.0);
    EXPECT_LT(e.t(), 100.0);
  }
}

// y' = y^2 from 1 blows up at t = 1: the step size must collapse there and the integrator must
// say so instead of looping. The numerical solution's singularity is displaced by its error
// (measured: underflow at t = 1 + 2.4e-7, after 421 steps); allowed: within 1e-3 of 1.
TEST(IntegratorDopri5, BlowUpThrows) {
  armopt::core::Dopri5 solver(1);
  VectorXd x = VectorXd::Ones(1);
  auto rhs = [](double, const VectorXd& y, VectorXd& yd) { yd[0] = y[0] * y[0]; };
  try {
    solver.integrate(rhs, 0.0, 2.0, x);
    FAIL() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    EXPECT_NEAR(e.t(), 1.0, 1e-3);
    EXPECT_NE(std::string(e.what()).find("underflow"), std::string::npos) << e.what();
  }
}

TEST(IntegratorDopri5, RejectsBadArguments) {
  armopt::core::Dopri5Options bad;
  bad.rtol = -1.0;
  EXPECT_THROW(armopt::core::Dopri5(2, bad), std::invalid_argument);
  armopt::core::Dopri5 solver(2);
  VectorXd x = oscillatorExact(0.0);
  VectorXd wrong(3);
  EXPECT_THROW(solver.integrate(Oscillator{}, 0.0, 1.0, wrong), std::invalid_argument);
  EXPECT_THROW(solver.integrate(Oscillator{}, 1.0, 0.0, x), std::invalid_argument);
  const std::vector<double> unsorted{0.5, 0.2};
  EXPECT_THROW(solver.integrate(Oscillator{}, 0.0, 1.0, x, unsorted), std::invalid_argument);
  EXPECT_THROW(solver.integrate(Oscillator{}, 0.0, 1.0, x, unsorted, [](double, const VectorXd&) {}),
               std::invalid_argument);
  const std::vector<double> outside{1.5};
  EXPECT_THROW(solver.integrate(Oscillator{}, 0.0, 1.0, x, outside, [](double, const VectorXd&) {}),
               std::invalid_argument);
}


// The step cap at its boundary: a run that needs K attempted steps passes with max_steps = K and
// stops with K - 1, the message naming the cap and the time reached.
TEST(IntegratorDopri5, StepCapAtItsBoundary) {
  armopt::core::Dopri5Options opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-10;
  armopt::core::Dopri5 probe(2, opt);
  VectorXd x = oscillatorExact(0.0);
  probe.integrate(Oscillator{}, 0.0, 10.0, x);
  const long needed = probe.stats().steps;
  ASSERT_GT(needed, 10);
  opt.max_steps = needed;
  armopt::core::Dopri5 enough(2, opt);
  x = oscillatorExact(0.0);
  EXPECT_NO_THROW(enough.integrate(Oscillator{}, 0.0, 10.0, x));
  opt.max_steps = needed - 1;
  armopt::core::Dopri5 short_of(2, opt);
  x = oscillatorExact(0.0);
  try {
    short_of.integrate(Oscillator{}, 0.0, 10.0, x);
    FAIL() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("max_steps = " + std::to_string(needed - 1)), std::string::npos) << what;
    EXPECT_NE(what.find("stopped at t = "), std::string::npos) << what;
    EXPECT_GT(e.t(), 9.0);
    EXPECT_LT(e.t(), 10.0);
  }
  EXPECT_EQ(armopt::core::Dopri5Options{}.max_steps, 100000);  // docs/formats.md, Limits
}

// A right-hand side that is not finite at an accepted state stops the run at once, with the time.
TEST(IntegratorDopri5, NonFiniteRightHandSideStopsWithAMessage) {
  armopt::core::Dopri5 solver(1);
  VectorXd x = VectorXd::Ones(1);
  auto nan_at_start = [](double, const VectorXd&, VectorXd& yd) { yd[0] = std::nan(""); };
  try {
    solver.integrate(nan_at_start, 0.0, 1.0, x);
    FAIL() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    EXPECT_EQ(e.t(), 0.0);
    EXPECT_NE(std::string(e.what()).find("not finite at t = 0"), std::string::npos) << e.what();
  }
  // From t = 0.5 on f overflows: every step past it is non-finite, so the run stops there.
  auto inf_later = [](double t, const VectorXd&, VectorXd& yd) {
    yd[0] = t < 0.5 ? 1.0 : std::numeric_limits<double>::infinity();
  };
  x = VectorXd::Ones(1);
  try {
    solver.integrate(inf_later, 0.0, 1.0, x);
    FAIL() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    EXPECT_NEAR(e.t(), 0.5, 1e-6);
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
}
