// local_error and resimulation_error (design.md, "Summary JSON"): a trajectory whose knots come
// from an accurate simulation under the scheme's own control interpolant has a local error at the
// integrator's tolerance; a trajectory that does not obey the dynamics has a large one; and the
// per-interval errors single out the bad interval.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "armopt/app/arm_optimal_control.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"

namespace {

namespace ad = armopt::dynamics;
namespace oc = armopt::optimal_control;
using armopt::app::ArmDynamics;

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
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr.num_variables());
  const Eigen::VectorXd t = tr.node_times(z);
  for (int j = 0; j < tr.nodes(); ++j)
    z.segment(tr.control_index(j), 3) = Eigen::Vector3d(2 * std::sin(3 * t(j)), 5 * std::cos(2 * t(j)), std::sin(t(j)));
  const int N = tr.intervals();
  const double h = T / N;
  const ad::Input input = ad::Input::callback([&](double time, const Eigen::VectorXd&, Eigen::VectorXd& u) {
    const int k = std::clamp(static_cast<int>(std::floor(time / h)), 0, N - 1);
    tr.control(z, k, (time - t(tr.knot_node(k))) / h, u);
  });
  ad::SimulateOptions so;
  so.rtol = 1e-12;
  so.atol = 1e-14;
  const ad::SimulationLog log = ad::simulate(model, tr.problem().initial_state, input, T, N / T, so);
  EXPECT_EQ(log.samples(), N + 1);
  for (int k = 0; k <= N; ++k) {
    z.segment(tr.state_index(tr.knot_node(k)), 3) = log.q.row(k).transpose();
    z.segment(tr.state_index(tr.knot_node(k)) + 3, 3) = log.qd.row(k).transpose();
  }
  // Hermite-Simpson midpoints (not used by the local error): the average of their knots.
  for (int j = 1; j < tr.nodes(); j += tr.nodes_per_interval())
    if (tr.nodes_per_interval() == 2)
      z.segment(tr.state_index(j), 6) = 0.5 * (z.segment(tr.state_index(j - 1), 6) + z.segment(tr.state_index(j + 1), 6));
  return z;
}

void checkScheme(const oc::Transcription& tr, const ad::Model& model, double T) {
  const Eigen::VectorXd z = simulatedSolution(tr, model, T);
  const armopt::app::LocalError le = armopt::app::localError(tr, z);
  ASSERT_EQ(le.per_interval.size(), tr.intervals());
  EXPECT_LT(le.max, 1e-8) << tr.name();
  EXPECT_EQ(le.max, le.per_interval.maxCoeff());
  EXPECT_LT(armopt::app::resimulationError(tr, z), 1e-8) << tr.name();

  // Break interval 3: move knot 4's velocity by 0.01. Interval 3 (ending there) sees it; the
  // intervals before it do not.
  Eigen::VectorXd bad = z;
  bad(tr.state_index(tr.knot_node(4)) + 4) += 0.01;
  const armopt::app::LocalError lb = armopt::app::localError(tr, bad);
  EXPECT_NEAR(lb.per_interval(3), 0.01, 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_LT(lb.per_interval(k), 1e-8);
  EXPECT_GT(lb.per_interval(4), 1e-4);  // starts from the moved state
  // Open-loop replay is untouched by a knot in the middle only through the last knot.
  EXPECT_LT(armopt::app::resimulationError(tr, bad), 1e-8);

  // The linear guess does not obey the dynamics at all.
  const Eigen::VectorXd guess = tr.initial_guess();
  EXPECT_GT(armopt::app::localError(tr, guess).max, 1e-2);
  EXPECT_THROW(armopt::app::localError(tr, z, 1e-9), std::invalid_argument);  // rtol must be <= 1e-10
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
  Eigen::VectorXd zt(trap.num_variables());
  for (int k = 0; k <= 10; ++k) zt.segment(trap.state_index(k), 9) = z.segment(hs.state_index(2 * k), 9);
  EXPECT_LT(armopt::app::localError(hs, z).max, 1e-8);
  EXPECT_GT(armopt::app::localError(trap, zt).max, 1e-6);
}

}  // namespace
