// Speed of the control design on the default arm held upright (6 states, 3 inputs): the Riccati
// solvers by each method, and the whole LQR design (holding torque, exact Jacobians, ZOH,
// Riccati, gain, poles). Run in Release and quote medians (the machine is shared):
//   build/release/bench/armopt_bench --benchmark_filter='Care|Dare|Lqr' --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true
// Each benchmark reports the relative residual of its solution.
#include "armopt/control/lqr.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"

#include <benchmark/benchmark.h>

#include <numbers>

namespace {

using namespace armopt::control;
namespace dyn = armopt::dynamics;

const dyn::Model& arm() {
  static const dyn::Model model = dyn::defaultArm();
  return model;
}

Eigen::VectorXd upright() { return (Eigen::VectorXd(6) << 0.0, std::numbers::pi / 2, 0.0, 0, 0, 0).finished(); }
Eigen::MatrixXd armQ() { return (Eigen::VectorXd(6) << 10, 10, 10, 1, 1, 1).finished().asDiagonal(); }
Eigen::MatrixXd armR() { return Eigen::MatrixXd::Identity(3, 3); }

// The continuous linearization at the upright pose, and its zero-order hold at 100 Hz.
struct Plant {
  Eigen::MatrixXd A, B, A_d, B_d;
  Plant() {
    dyn::DifferentiableStep step(arm(), {dyn::DerivativeMethod::Jet});
    Eigen::VectorXd f(6);
    A.resize(6, 6);
    B.resize(6, 3);
    step.jacobian(upright(), holdingTorque(arm(), upright().head(3)), f, A, B);
    const ZeroOrderHold zoh = zeroOrderHold(A, B, 0.01);
    A_d = zoh.A;
    B_d = zoh.B;
  }
};
const Plant& plant() {
  static const Plant p;
  return p;
}

void care(benchmark::State& state, CareOptions options) {
  const Plant& p = plant();
  RiccatiSolution s;
  for (auto _ : state) {
    s = continuousAlgebraicRiccatiEquation(p.A, p.B, armQ(), armR(), options);
    benchmark::DoNotOptimize(s.S.data());
  }
  state.counters["residual"] = s.relative_residual;
  state.counters["iterations"] = s.iterations;
}

void BM_CareSignFunction(benchmark::State& state) { care(state, {}); }
BENCHMARK(BM_CareSignFunction);

void BM_CareSignFunctionPlain(benchmark::State& state) {
  CareOptions o;
  o.refinement_steps = 0;
  care(state, o);
}
BENCHMARK(BM_CareSignFunctionPlain);

void BM_CareNewton(benchmark::State& state) {
  CareOptions o;
  o.method = CareMethod::Newton;
  care(state, o);
}
BENCHMARK(BM_CareNewton);

void dare(benchmark::State& state, DareOptions options) {
  const Plant& p = plant();
  RiccatiSolution s;
  for (auto _ : state) {
    s = discreteAlgebraicRiccatiEquation(p.A_d, p.B_d, armQ(), armR(), options);
    benchmark::DoNotOptimize(s.S.data());
  }
  state.counters["residual"] = s.relative_residual;
  state.counters["iterations"] = s.iterations;
}

void BM_DareDoubling(benchmark::State& state) { dare(state, {}); }
BENCHMARK(BM_DareDoubling);

void BM_DareNewton(benchmark::State& state) {
  DareOptions o;
  o.method = DareMethod::Newton;
  dare(state, o);
}
BENCHMARK(BM_DareNewton);

// The whole continuous design from the model: u*, A and B by Jets, CARE, K, sorted poles.
void BM_LqrDesignContinuous(benchmark::State& state) {
  EquilibriumLqr lqr;
  for (auto _ : state) {
    lqr = linearQuadraticRegulator(arm(), upright(), armQ(), armR());
    benchmark::DoNotOptimize(lqr.K.data());
  }
  state.counters["residual"] = lqr.riccati_residual;
}
BENCHMARK(BM_LqrDesignContinuous);

// The discrete design at 100 Hz: as above plus the exact zero-order hold (expm) and the DARE.
void BM_LqrDesignDiscrete(benchmark::State& state) {
  EquilibriumLqr lqr;
  for (auto _ : state) {
    lqr = discreteTimeLinearQuadraticRegulator(arm(), upright(), 0.01, armQ(), armR());
    benchmark::DoNotOptimize(lqr.K.data());
  }
  state.counters["residual"] = lqr.riccati_residual;
}
BENCHMARK(BM_LqrDesignDiscrete);

}  // namespace

// ---- Tracking SU-1 (examples/problems/swing_up.json, solved once on first use, a few seconds) ----
//   build/release/bench/armopt_bench --benchmark_filter='Tvlqr|ClosedLoop' --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true
#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/tvlqr.hpp"

#include <memory>
#include <string>

namespace {

std::shared_ptr<const TrackingReference> su1Reference() {
  static const std::shared_ptr<const TrackingReference> ref = [] {
    const auto problem =
        armopt::arm_optimal_control::loadProblem(std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/swing_up.json");
    const auto report = armopt::arm_optimal_control::optimize(problem);
    return std::make_shared<const TrackingReference>(armReference(problem, report.result.trajectory));
  }();
  return ref;
}

// The whole TVLQR design along SU-1 at 100 Hz (300 periods): the period maps with their
// variational equations (extrapolation at tvlqrPeriodMapDefaults' tolerances, the arm's fused
// right-hand side) on `threads` threads, the hold's discrete LQR, the backward Riccati recursion.
// "Time" is the wall time a user waits, "CPU" the process's CPU time over all its threads.
void BM_TvlqrDesignSU1(benchmark::State& state) {
  const auto ref = su1Reference();
  TvlqrOptions o;
  o.threads = static_cast<int>(state.range(0));
  Tvlqr g;
  for (auto _ : state) {
    g = designTvlqr(*ref, o);
    benchmark::DoNotOptimize(g.K.data());
  }
  state.counters["periods"] = g.ticks();
  state.counters["evaluations"] = static_cast<double>(g.integrator_evaluations);
}
BENCHMARK(BM_TvlqrDesignSU1)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

// One closed-loop run of SU-1 (3 s of trajectory + 1 s hold) under TVLQR on a plant 12 % heavier
// with 1.5 times the friction, sensor noise and one period of delay; the counter
// `s_per_simulated_s` is the wall time per simulated second.
void BM_ClosedLoopSecondSU1(benchmark::State& state) {
  const auto ref = su1Reference();
  auto c = makeTvlqrController(ref);
  dyn::Model plant = *ref->model();
  for (auto& link : plant.links) link.density *= 1.12;
  for (double& k : plant.friction) k *= 1.5;
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.delay = 1;
  double simulated = 0.0, final_error = 0.0;
  for (auto _ : state) {
    const ClosedLoopResult r = simulateClosedLoop(plant, *ref, *c, o);
    simulated += r.duration + r.hold;
    final_error = r.final_error;
  }
  state.counters["s_per_simulated_s"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["final_error"] = final_error;
}
BENCHMARK(BM_ClosedLoopSecondSU1)->Unit(benchmark::kMillisecond);

}  // namespace

// ---- The same design with the period maps by DOPRI5 (the method before the extrapolation; at the
// same tolerances and right-hand side), and
// 100 Monte Carlo runs of SU-1 (monte_carlo.hpp) on 1 and 2 threads ----
#include "armopt/control/monte_carlo.hpp"

namespace {

void BM_TvlqrDesignSU1Dopri5(benchmark::State& state) {
  const auto ref = su1Reference();
  TvlqrOptions o;
  o.period_map.method = PeriodMapMethod::Dopri5;
  o.threads = 1;
  Tvlqr g;
  for (auto _ : state) {
    g = designTvlqr(*ref, o);
    benchmark::DoNotOptimize(g.K.data());
  }
  state.counters["evaluations"] = static_cast<double>(g.integrator_evaluations);
}
BENCHMARK(BM_TvlqrDesignSU1Dopri5)->Unit(benchmark::kMillisecond);

// 100 plants (densities 5 %, friction 20 %), sensor noise, 4 s each, on state.range(0) threads.
void BM_MonteCarlo100SU1(benchmark::State& state) {
  const auto ref = su1Reference();
  const auto c = makeTvlqrController(ref);
  const PlantDistribution d = PlantDistribution::fromSpread(*ref->model(), {0.05, 0.2});
  MonteCarloOptions o;
  o.plants = 100;
  o.threads = static_cast<int>(state.range(0));
  o.closed_loop.sigma_q = 1e-3;
  o.closed_loop.sigma_qd = 1e-2;
  double rate = 0.0;
  for (auto _ : state) rate = runMonteCarlo(d, *ref, *c, o).success_rate;
  state.counters["success_rate"] = rate;
}
BENCHMARK(BM_MonteCarlo100SU1)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// ---- One MPC re-solve along SU-1 (mpc.hpp with its defaults: 20 Hz, a 1 s horizon on 20
// Hermite-Simpson intervals, Gauss-Newton Hessian, primal-dual warm start from the shifted
// previous re-solve, one kept Ipopt application) ----
//   build/release/bench/armopt_bench --benchmark_filter=MpcTick --benchmark_repetitions=3
// Each benchmark iteration is the next re-solve tick of a run along the reference, measured
// 1e-3 rad off it in every angle; after the hold the run starts again (untimed). The counters are
// Ipopt's iterations per re-solve and the re-solves' wall and CPU time quantiles (ms) against
// the 50 ms period.
#include "armopt/control/mpc.hpp"

#include <cmath>
#include <vector>

namespace {

void BM_MpcTickSU1(benchmark::State& state) {
  const auto ref = su1Reference();
  auto c = makeMpcController(ref);
  c->reset();
  Eigen::VectorXd x(ref->nx()), u(ref->nu());
  const int every = static_cast<int>(std::lround(ref->rate() / c->options().rate));
  const int last = ref->ticks() + static_cast<int>(std::lround(ref->rate()));  // + 1 s of hold
  std::vector<MpcTick> ticks;
  int k = 0;
  for (auto _ : state) {
    x = k <= ref->ticks() ? Eigen::VectorXd(ref->states().col(k)) : ref->finalState();
    x.head(ref->nu()).array() += 1e-3;
    c->control(ref->tickTime(k), x, u);
    benchmark::DoNotOptimize(u.data());
    k += every;
    if (k > last) {
      state.PauseTiming();
      ticks.insert(ticks.end(), c->ticks().begin(), c->ticks().end());
      c->reset();
      k = 0;
      state.ResumeTiming();
    }
  }
  ticks.insert(ticks.end(), c->ticks().begin(), c->ticks().end());
  std::vector<double> wall, cpu, iterations;
  int overruns = 0;
  for (const MpcTick& t : ticks) {
    wall.push_back(1e3 * t.seconds);
    cpu.push_back(1e3 * t.cpu_seconds);
    iterations.push_back(t.iterations);
    overruns += t.overrun;
  }
  state.counters["iterations"] = quantile(iterations, 0.5);
  state.counters["iterations_p95"] = quantile(iterations, 0.95);
  state.counters["ms_median"] = quantile(wall, 0.5);
  state.counters["ms_p95"] = quantile(wall, 0.95);
  state.counters["ms_max"] = quantile(wall, 1.0);
  state.counters["cpu_ms_p95"] = quantile(cpu, 0.95);
  state.counters["overruns"] = overruns;
}
BENCHMARK(BM_MpcTickSU1)->Unit(benchmark::kMillisecond);

}  // namespace
