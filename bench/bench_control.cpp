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
