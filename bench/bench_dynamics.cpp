// Speed of the dynamics on the default arm, over many varying states (so branch predictors and
// caches see what an optimizer sees). Run in Release:
//   build/release/bench/armopt_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// and quote medians (the machine is shared).
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/step.hpp"

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

namespace {

using namespace armopt::dynamics;

struct States {
  std::vector<Eigen::VectorXd> q, qd, u, x;
  explicit States(int n, int count = 1024) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> angle(-3.14159, 3.14159), rate(-5.0, 5.0), torque(-20.0, 20.0);
    for (int k = 0; k < count; ++k) {
      Eigen::VectorXd a(n), b(n), c(n);
      for (int i = 0; i < n; ++i) {
        a[i] = angle(rng);
        b[i] = rate(rng);
        c[i] = torque(rng);
      }
      q.push_back(a);
      qd.push_back(b);
      u.push_back(c);
      x.push_back((Eigen::VectorXd(2 * n) << a, b).finished());
    }
  }
  std::size_t size() const { return q.size(); }
};

const Model& arm() {
  static const Model model = defaultArm();
  return model;
}

void BM_ForwardReduced(benchmark::State& state) {
  Data data(arm());
  const States s(arm().nq());
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(aba(arm(), data, s.q[k], s.qd[k], s.u[k]).data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ForwardReduced);

void BM_ForwardConstraint(benchmark::State& state) {
  Data data(arm());
  const States s(arm().nq());
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(constraintDynamics(arm(), data, s.q[k], s.qd[k], s.u[k]).data());
    benchmark::DoNotOptimize(data.f.data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ForwardConstraint);

void BM_InverseDynamics(benchmark::State& state) {
  Data data(arm());
  const States s(arm().nq());
  std::size_t k = 0;
  for (auto _ : state) {
    // The "accelerations" are the torques of another sample: any values do.
    benchmark::DoNotOptimize(inverseDynamics(arm(), data, s.q[k], s.qd[k], s.u[k]).data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_InverseDynamics);

void jacobianBench(benchmark::State& state, DerivativeMethod method) {
  DifferentiableStep step(arm(), {method});
  const States s(arm().nq());
  Eigen::VectorXd xdot(6);
  Eigen::MatrixXd A(6, 6), B(6, 3);
  std::size_t k = 0;
  for (auto _ : state) {
    step.jacobian(s.x[k], s.u[k], xdot, A, B);
    benchmark::DoNotOptimize(A.data());
    benchmark::DoNotOptimize(B.data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
void BM_JacobianCentralFD(benchmark::State& state) { jacobianBench(state, DerivativeMethod::Central); }
void BM_JacobianForwardFD(benchmark::State& state) { jacobianBench(state, DerivativeMethod::Forward); }
void BM_JacobianJet(benchmark::State& state) { jacobianBench(state, DerivativeMethod::Jet); }
BENCHMARK(BM_JacobianCentralFD);
BENCHMARK(BM_JacobianForwardFD);
BENCHMARK(BM_JacobianJet);

void BM_StepRK4(benchmark::State& state) {
  DifferentiableStep step(arm());
  const States s(arm().nq());
  Eigen::VectorXd xn(6);
  std::size_t k = 0;
  for (auto _ : state) {
    step.step(s.x[k], s.u[k], 0.01, xn);
    benchmark::DoNotOptimize(xn.data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_StepRK4);

void BM_StepJacobianJet(benchmark::State& state) {
  DifferentiableStep step(arm(), {DerivativeMethod::Jet});
  const States s(arm().nq());
  Eigen::VectorXd xn(6);
  Eigen::MatrixXd Px(6, 6), Pu(6, 3), Pp(6, 4);
  std::size_t k = 0;
  for (auto _ : state) {
    step.stepJacobian(s.x[k], s.u[k], 0.01, xn, Px, Pu, Pp);
    benchmark::DoNotOptimize(Px.data());
    benchmark::ClobberMemory();
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_StepJacobianJet);

}  // namespace
