// Speed of the identification (a 10 s, 100 Hz log, 4 parameters plus the initial state, in well
// under 2 s), and its scaling in the log's length (BM_IdentifyScaling*). Run in Release:
//   build/release/bench/armopt_bench --benchmark_filter=Ident --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one line)
// and quote medians (the machine is shared). The counters give the Ceres iterations and the
// simulations with sensitivities each fit needed.
//
// BM_IdentSensitivities* compare one simulation of the log with its sensitivities to (x0, 4
// parameters) by the step's exact Jet Jacobians and by its central differences: the reason the
// estimator uses the Jet route (exact, and cheaper).
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/equation_error.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/shooting.hpp"

#include <benchmark/benchmark.h>

#include <cmath>

namespace {

namespace ad = armopt::dynamics;
namespace ai = armopt::identification;

// The default arm's "truth" (densities x1.1, x0.9, x1.1; k 0.35) under sum-of-sines torques,
// recorded at `rate` for `duration` by DOPRI5 at rtol 1e-12, with 1 mrad of angle noise (and
// 10 mrad/s on the velocities when kept).
ai::Log benchLog(bool velocities, double duration = 10.0, double rate = 100.0) {
  ad::Model truth = ad::defaultArm();
  truth.links[0].density *= 1.1;
  truth.links[1].density *= 0.9;
  truth.links[2].density *= 1.1;
  truth.friction = {0.35};
  const Eigen::VectorXd t = ad::sampleTimes(duration, rate);
  Eigen::MatrixXd u(t.size(), 3);
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    const double s = t[k];
    u(k, 0) = 6.0 * std::sin(1.3 * s) + 4.0 * std::sin(3.7 * s + 0.4) + 2.0 * std::sin(7.9 * s + 1.0);
    u(k, 1) = 8.0 * std::sin(1.9 * s + 0.3) + 5.0 * std::sin(4.3 * s + 1.1) + 3.0 * std::sin(9.1 * s);
    u(k, 2) = 3.0 * std::sin(2.3 * s + 0.7) + 2.0 * std::sin(5.3 * s + 0.2) + 1.0 * std::sin(11.3 * s);
  }
  ad::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.seed = 1;
  Eigen::VectorXd x0(6);
  x0 << 0.1, -1.2, 0.4, 0.0, 0.3, -0.2;
  return ai::logFromSimulation(ad::simulate(truth, x0, ad::Input::zeroOrderHold(t, u), duration, rate, o),
                               velocities);
}

void identifyBench(benchmark::State& state, bool velocities, int threads, double duration = 10.0,
                   double rate = 100.0) {
  const ai::Log log = benchLog(velocities, duration, rate);
  const ad::Model nominal = ad::defaultArm();
  ai::EstimatorOptions options;
  options.threads = threads;
  ai::FitResult fit;
  for (auto _ : state) {
    fit = ai::identify(nominal, log, ai::FitSpec::all(3), options);
    benchmark::DoNotOptimize(fit.estimate.data());
  }
  state.counters["iterations"] = fit.iterations;
  state.counters["ms_iterations"] = fit.iterations_multiple_shooting;
  state.counters["ss_iterations"] = fit.iterations_single_shooting;
  state.counters["sensitivity_sims"] = fit.jacobian_evaluations;
  state.counters["density_rel_std"] = fit.std[0] / fit.estimate[0];
  state.counters["friction_rel_std"] = fit.std[3] / fit.estimate[3];
}

void BM_Identify10s100HzAnglesOnly(benchmark::State& state) { identifyBench(state, false, 1); }
BENCHMARK(BM_Identify10s100HzAnglesOnly)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Identify10s100HzWithVelocities(benchmark::State& state) { identifyBench(state, true, 1); }
BENCHMARK(BM_Identify10s100HzWithVelocities)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Identify10s100HzAnglesOnly2Threads(benchmark::State& state) { identifyBench(state, false, 2); }
BENCHMARK(BM_Identify10s100HzAnglesOnly2Threads)->Unit(benchmark::kMillisecond)->Iterations(3);

// Scaling in the log's length: the same motion at 100 Hz and 1 kHz for 10 s, and 60 s at 1 kHz
// (angles only). Every stage is linear in the rows; the single-shooting stage's RK4 takes one step
// per sample at 1 kHz against five (2 ms) per sample at 100 Hz.
void BM_IdentifyScaling10s100Hz(benchmark::State& state) { identifyBench(state, false, 1, 10.0, 100.0); }
BENCHMARK(BM_IdentifyScaling10s100Hz)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_IdentifyScaling10s1kHz(benchmark::State& state) { identifyBench(state, false, 1, 10.0, 1000.0); }
BENCHMARK(BM_IdentifyScaling10s1kHz)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_IdentifyScaling60s1kHz(benchmark::State& state) { identifyBench(state, false, 1, 60.0, 1000.0); }
BENCHMARK(BM_IdentifyScaling60s1kHz)->Unit(benchmark::kMillisecond)->Iterations(1);

// The equation-error smoothing alone (stage 1), 60 s at 1 kHz: fixed-width local fits whose
// weights are reused across the evenly sampled interior.
void BM_IdentSmoothLog60s1kHz(benchmark::State& state) {
  const ai::Log log = benchLog(false, 60.0, 1000.0);
  for (auto _ : state) {
    const ai::SmoothedLog s = ai::smoothLog(log);
    benchmark::DoNotOptimize(s.qdd.data());
  }
}
BENCHMARK(BM_IdentSmoothLog60s1kHz)->Unit(benchmark::kMillisecond);

void sensitivityBench(benchmark::State& state, ad::DerivativeMethod method) {
  const ai::Log log = benchLog(false);
  const ad::Model nominal = ad::defaultArm();
  const ai::ParameterMap map(nominal, ai::FitSpec::all(3));
  ai::ShootingSimulator sim(map, ai::kDefaultMaxSubstep, method);
  Eigen::VectorXd x0(6);
  x0 << 0.1, -1.2, 0.4, 0.0, 0.3, -0.2;
  Eigen::MatrixXd X, S;
  for (auto _ : state) {
    sim.simulate(log, 0, log.samples() - 1, x0, X, S);
    benchmark::DoNotOptimize(S.data());
  }
  state.counters["rk4_steps"] = static_cast<double>(sim.lastSteps());
  // Time per RK4 step with its Jacobians (shown in s: read "4.5e-05" as 45 us).
  state.counters["per_step"] = benchmark::Counter(static_cast<double>(sim.lastSteps()),
                                                  benchmark::Counter::kIsIterationInvariantRate |
                                                      benchmark::Counter::kInvert);
}

void BM_IdentSensitivitiesJet(benchmark::State& state) { sensitivityBench(state, ad::DerivativeMethod::Jet); }
BENCHMARK(BM_IdentSensitivitiesJet)->Unit(benchmark::kMillisecond);

void BM_IdentSensitivitiesCentral(benchmark::State& state) { sensitivityBench(state, ad::DerivativeMethod::Central); }
BENCHMARK(BM_IdentSensitivitiesCentral)->Unit(benchmark::kMillisecond);

void BM_IdentValuesOnly(benchmark::State& state) {
  const ai::Log log = benchLog(false);
  const ad::Model nominal = ad::defaultArm();
  const ai::ParameterMap map(nominal, ai::FitSpec::all(3));
  ai::ShootingSimulator sim(map);
  Eigen::VectorXd x0(6);
  x0 << 0.1, -1.2, 0.4, 0.0, 0.3, -0.2;
  Eigen::MatrixXd X;
  for (auto _ : state) {
    sim.simulate(log, 0, log.samples() - 1, x0, X);
    benchmark::DoNotOptimize(X.data());
  }
}
BENCHMARK(BM_IdentValuesOnly)->Unit(benchmark::kMillisecond);

}  // namespace
