// local_error and resimulation_error (docs/formats.md, "Summary JSON"): a trajectory whose knots come
// (and Hermite-Simpson midpoints) come from an accurate simulation under the scheme's own control
// interpolant has a local error at the integrator's tolerance; a trajectory that does not obey the dynamics has a large one; and the
// per-interval errors single out the bad interval.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"

namespace {

namespace ad = armopt::dynamics;
namespace oc = armopt::optimal_control;
using armopt::arm_optimal_control::ArmDynamics;

ad::Model arm3() { return ad::loadModel(std::string(ARMOPT_SOURCE_DIR) + "/examples/models/arm3.json"); }

oc::Problem freeProblem(double T) {
  oc::Problem p;
  p.initial_state = Eigen::VectorXd(6);
  p.initial_state << 0.1, -1.2, 0.4, 0.0, 0.5, -0.3;
  p.duration = T;  // final state free, no bounds
  return p;
}

// Controls u(t) at every node, smooth but not polynomial; knot states from simulating the true
// dynamics (simulate(), Dopri5 at rtol 1e-12) under the transcription's control interpolant.
Eigen::VectorXd simulatedSolution(const oc::Transcription& tr, const ad::Model& model, double T) {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr.numVariables());
  const Eigen::VectorXd t = tr.nodeTimes(z);
  for (int j = 0; j < tr.nodes(); ++j)
    z.segment(tr.controlIndex(j), 3) = Eigen::Vector3d(2 * std::sin(3 * t(j)), 5 * std::cos(2 * t(j)), std::sin(t(j)));
  const int N = tr.intervals();
  const double h = T / N;
  const ad::Input input = ad::Input::callback([&](double time, const Eigen::VectorXd&, Eigen::VectorXd& u) {
    const int k = std::clamp(static_cast<int>(std::floor(time / h)), 0, N - 1);
    tr.control(z, k, (time - t(tr.knotNode(k))) / h, u);
  });
  ad::SimulateOptions so;
  so.rtol = 1e-12;
  so.atol = 1e-14;
  // Sampled at every knot and every interval's middle: the states of both kinds of node.
  const ad::SimulationLog log = ad::simulate(model, tr.problem().initial_state, input, T, 2 * N / T, so);
  EXPECT_EQ(log.samples(), 2 * N + 1);
  for (int k = 0; k <= N; ++k) {
    z.segment(tr.stateIndex(tr.knotNode(k)), 3) = log.q.row(2 * k).transpose();
    z.segment(tr.stateIndex(tr.knotNode(k)) + 3, 3) = log.qd.row(2 * k).transpose();
    if (k < N && tr.nodesPerInterval() == 2) {
      z.segment(tr.stateIndex(tr.knotNode(k) + 1), 3) = log.q.row(2 * k + 1).transpose();
      z.segment(tr.stateIndex(tr.knotNode(k) + 1) + 3, 3) = log.qd.row(2 * k + 1).transpose();
    }
  }
  return z;
}

void checkScheme(const oc::Transcription& tr, const ad::Model& model, double T) {
  const Eigen::VectorXd z = simulatedSolution(tr, model, T);
  const armopt::optimal_control::LocalError le = armopt::optimal_control::localError(tr, z);
  ASSERT_EQ(le.per_interval.size(), tr.intervals());
  EXPECT_LT(le.max, 1e-8) << tr.name();
  EXPECT_EQ(le.max, le.per_interval.maxCoeff());
  EXPECT_LT(armopt::optimal_control::resimulationError(tr, z), 1e-8) << tr.name();

  // Break interval 3: move knot 4's velocity by 0.01. Interval 3 (ending there) sees it; the
  // intervals before it do not.
  Eigen::VectorXd bad = z;
  bad(tr.stateIndex(tr.knotNode(4)) + 4) += 0.01;
  const armopt::optimal_control::LocalError lb = armopt::optimal_control::localError(tr, bad);
  EXPECT_NEAR(lb.per_interval(3), 0.01, 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_LT(lb.per_interval(k), 1e-8);
  EXPECT_GT(lb.per_interval(4), 1e-4);  // starts from the moved state
  // Open-loop replay is untouched by a knot in the middle only through the last knot.
  EXPECT_LT(armopt::optimal_control::resimulationError(tr, bad), 1e-8);

  // Hermite-Simpson: the midpoint state is compared too (where path constraints are imposed).
  if (tr.nodesPerInterval() == 2) {
    Eigen::VectorXd mid = z;
    mid(tr.stateIndex(tr.knotNode(5) + 1) + 1) += 0.02;
    const armopt::optimal_control::LocalError lm = armopt::optimal_control::localError(tr, mid);
    EXPECT_NEAR(lm.per_interval(5), 0.02, 1e-6);
    for (int k = 0; k < tr.intervals(); ++k)
      if (k != 5) {
        EXPECT_LT(lm.per_interval(k), 1e-8) << k;
      }
    // Betts' relative form scales each component by 1 + its largest magnitude.
    EXPECT_LT(lm.max_relative, lm.max);
    EXPECT_GT(lm.max_relative, 0.02 / (1.0 + mid.cwiseAbs().maxCoeff()) * 0.999);
  }

  // The linear guess does not obey the dynamics at all.
  const Eigen::VectorXd guess = tr.initialGuess();
  EXPECT_GT(armopt::optimal_control::localError(tr, guess).max, 1e-2);
  EXPECT_THROW(armopt::optimal_control::localError(tr, z, 1e-9), std::invalid_argument);  // rtol must be <= 1e-10
}

TEST(LocalError, HermiteSimpsonSimulatedKnotsHaveIntegratorSizedError) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::HermiteSimpsonCollocation tr(dyn, freeProblem(1.0), 10);
  checkScheme(tr, model, 1.0);
}

TEST(LocalError, TrapezoidalSimulatedKnotsHaveIntegratorSizedError) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::TrapezoidalCollocation tr(dyn, freeProblem(1.0), 10);
  checkScheme(tr, model, 1.0);
}

// The local error uses the scheme's own interpolant: knots simulated under the quadratic
// (Hermite-Simpson) interpolant are not consistent with the linear (trapezoidal) one.
TEST(LocalError, DependsOnTheControlInterpolant) {
  const ad::Model model = arm3();
  const ArmDynamics dyn(model);
  const oc::HermiteSimpsonCollocation hs(dyn, freeProblem(1.0), 10);
  const Eigen::VectorXd z = simulatedSolution(hs, model, 1.0);
  // Drop the midpoints: the same knots and knot controls on the trapezoidal layout.
  const oc::TrapezoidalCollocation trap(dyn, freeProblem(1.0), 10);
  Eigen::VectorXd zt(trap.numVariables());
  for (int k = 0; k <= 10; ++k) zt.segment(trap.stateIndex(k), 9) = z.segment(hs.stateIndex(2 * k), 9);
  EXPECT_LT(armopt::optimal_control::localError(hs, z).max, 1e-8);
  EXPECT_GT(armopt::optimal_control::localError(trap, zt).max, 1e-6);
}

}  // namespace
