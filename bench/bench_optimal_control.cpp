// Speed of trajectory optimization (issue 3's bars: SU-1 Hermite-Simpson N = 100 and MT-1 N = 50
// in less wall time than CasADi + Ipopt: 5.92 s and 0.33 s on this 2-core machine). Run in
// Release:
//   build/release/bench/armopt_bench --benchmark_filter=Optimize --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true
// and quote medians with the machine's load (`uptime`): the machine is shared.
//
// BM_Optimize*: the whole of `armopt optimize`'s solve (optimize(): set-up, Ipopt from the linear
// guess, local and resimulation errors; no file I/O), one solve per benchmark iteration. The
// counters: Ipopt iterations, and the time per Ipopt iteration split into the NLP's callbacks
// (cost, constraints, Jacobian, Hessian: transcription and arm dynamics) and Ipopt's own work
// (MUMPS, line search, ...), both measured inside the solve (oc::Result::function_seconds,
// solver_seconds); "other" is set-up plus the local-error replay.
//
// BM_Callbacks*: one evaluation of each callback Ipopt calls per iteration, at MT-1's optimum:
// where the function time goes.
#include <string>

#include <benchmark/benchmark.h>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"

namespace {

using namespace armopt::arm_optimal_control;
namespace oc = armopt::optimal_control;

ArmProblem problem(const std::string& name, int intervals,
                   oc::Transcription::Method method = oc::Transcription::Method::HermiteSimpson) {
  ArmProblem p = loadProblem(std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/" + name + ".json");
  p.transcription.intervals = intervals;
  p.transcription.method = method;
  return p;
}

void optimizeBench(benchmark::State& state, const ArmProblem& p) {
  double iterations = 0, function = 0, solver = 0, total = 0, cost = 0, local_error = 0;
  for (auto _ : state) {
    const OptimizeReport r = optimize(p);
    if (!r.result.success) state.SkipWithError(("solve failed: " + r.result.status).c_str());
    iterations += r.iterations;
    function += r.function_seconds;
    solver += r.solver_seconds;
    total += r.solve_seconds;
    cost = r.result.cost;
    local_error = r.local_error;
  }
  using benchmark::Counter;
  const double n = static_cast<double>(state.iterations());
  state.counters["ipopt_iter"] = iterations / n;
  state.counters["ms_per_iter"] = 1e3 * total / iterations;
  state.counters["fn_ms_per_iter"] = 1e3 * function / iterations;
  state.counters["ipopt_ms_per_iter"] = 1e3 * solver / iterations;
  state.counters["other_ms"] = 1e3 * (total - function - solver) / n;
  state.counters["cost"] = cost;
  state.counters["local_error"] = local_error;
}

void BM_OptimizeSU1_HS100(benchmark::State& state) { optimizeBench(state, problem("swing_up", 100)); }
void BM_OptimizeMT1_HS50(benchmark::State& state) { optimizeBench(state, problem("min_torque", 50)); }
void BM_OptimizeSU1_HS200(benchmark::State& state) { optimizeBench(state, problem("swing_up", 200)); }
void BM_OptimizeSU1_Trap100(benchmark::State& state) {
  optimizeBench(state, problem("swing_up", 100, oc::Transcription::Method::Trapezoidal));
}
void BM_OptimizeMT1_HS100(benchmark::State& state) { optimizeBench(state, problem("min_torque", 100)); }
void BM_OptimizeSU1_Refine1e4(benchmark::State& state) {
  ArmProblem p = problem("swing_up", 25);
  p.transcription.tolerance = 1e-4;
  optimizeBench(state, p);
}

// Seconds-long solves: one per benchmark iteration (use --benchmark_repetitions for spread).
BENCHMARK(BM_OptimizeSU1_HS100)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_OptimizeMT1_HS50)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_OptimizeSU1_HS200)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_OptimizeSU1_Trap100)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_OptimizeMT1_HS100)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_OptimizeSU1_Refine1e4)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The callbacks at MT-1's optimum (HS N = 50): 0 constraints, 1 Jacobian, 2 Hessian of the
// Lagrangian (with the optimum's multipliers), 3 cost and gradient.
void BM_CallbacksMT1_HS50(benchmark::State& state) {
  static const OptimizeReport solved = optimize(problem("min_torque", 50));
  const ArmProblem p = problem("min_torque", 50);
  const ArmDynamics dyn(p.model);
  const oc::HermiteSimpsonCollocation tr(dyn, p.problem, 50);
  const Eigen::VectorXd& z = solved.result.z;
  const Eigen::VectorXd& lambda = solved.result.lambda;
  Eigen::VectorXd g(tr.numConstraints()), jac(static_cast<Eigen::Index>(tr.jacobianRows().size())),
      hes(static_cast<Eigen::Index>(tr.hessianRows().size())), grad(tr.numVariables());
  const int which = static_cast<int>(state.range(0));
  for (auto _ : state) {
    switch (which) {
      case 0: tr.constraints(z, g); break;
      case 1: tr.jacobianValues(z, jac); break;
      case 2: tr.hessianValues(z, 1.0, lambda, hes); break;
      default:
        benchmark::DoNotOptimize(tr.cost(z));
        tr.costGradient(z, grad);
    }
    benchmark::ClobberMemory();
  }
  state.SetLabel(which == 0 ? "constraints" : which == 1 ? "jacobian" : which == 2 ? "hessian" : "cost+gradient");
}
BENCHMARK(BM_CallbacksMT1_HS50)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

}  // namespace
