// SU-1 tracked by the defaults: the bars on the exact plant and on the corners of the
// plant box with sensor noise and one period of delay, and the open loop on the same plants.
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/tvlqr.hpp"

#include "control/su1.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace {

using namespace armopt::control;
using test::kCorners;

void print(const char* what, const ClosedLoopResult& r) {
  std::printf("%-34s end %.3e  final %.3e (qd %.2e)  max track %.3e  sat %.3f  effort %.2f  %.3f s\n", what,
              r.trajectory_end_error, r.final_error, r.final_error_qd, r.max_tracking_error, r.saturated_fraction,
              r.effort, r.seconds);
}

TEST(TvlqrSu1, ExactPlantEndsOnTheTrajectory) {
  const auto ref = test::su1Reference();
  auto c = makeTvlqrController(ref);
  std::printf("design: %.2f ms, %ld evaluations; hold defect max %.2e\n", c->gains().design_seconds * 1e3,
              c->gains().integrator_evaluations, c->gains().hold_defect.maxCoeff());
  const ClosedLoopResult r = simulateClosedLoop(*ref->model(), *ref, *c);
  print("tvlqr, exact plant", r);
  EXPECT_LE(r.trajectory_end_error, 2e-3);
  EXPECT_TRUE(r.success);
}

TEST(TvlqrSu1, CornersOfThePlantBoxWithNoiseAndDelay) {
  const auto ref = test::su1Reference();
  auto c = makeTvlqrController(ref);
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  o.delay = 1;
  o.seed = 1;
  for (const test::Corner& corner : kCorners) {
    const auto plant = test::plant(corner.density, corner.friction);
    const ClosedLoopResult r = simulateClosedLoop(plant, *ref, *c, o);
    char what[80];
    std::snprintf(what, sizeof what, "tvlqr rho x(%.2f %.2f %.2f) k x%.1f", corner.density[0], corner.density[1],
                  corner.density[2], corner.friction);
    print(what, r);
    EXPECT_LE(r.final_error, 0.05);
    EXPECT_LE(r.max_tracking_error, 0.5);
    OpenLoopController open(ref);
    const ClosedLoopResult ol = simulateClosedLoop(plant, *ref, open, o);
    print("  open loop", ol);
    EXPECT_GT(ol.final_error, 1.0);
  }
}

}  // namespace
