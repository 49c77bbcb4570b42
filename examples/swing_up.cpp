// Swing-up of the default 3-link arm with a joint-load limit, from C++ through the installed
// package: the arm's trajectory optimization as `armopt optimize` runs it.
//
//   swing_up [problem.json] [trajectory.csv]
//
// The default problem (problems/swing_up_load_limit.json) is SU-1 — from hanging down,
// x(0) = (0, -pi/2, 0, 0, 0, 0), to x(3 s) = (pi/2, pi/2, 0, 0, 0, 0) with |u| <= (20, 20, 8) N m
// and |qd| <= 6 rad/s, minimizing the effort integral of u'u by Hermite-Simpson collocation and
// Ipopt — with the constraint torque of joint 2 limited to |r_2| <= 7 N m and the mesh refined
// towards a local error of 1e-4. The program's goal is the verdict, not a given accuracy: whether
// the optimum is physical, i.e. its local error against the tolerance (and, if refinement stopped
// short of it, why), and the joint loads replayed between the nodes (where the NLP does not
// impose the limit) against the limits. On this problem refinement stops after one pass with the
// tolerance not met: where a bound switches on or off (qd3 reaching -6 rad/s near 0.5 s, u3
// leaving +8 N m near 2.04 s) splitting does not halve the error, since the solution has a corner
// there that the scheme's polynomials cannot follow at their order; the program says so, as
// `armopt optimize` does.
//
// Exit status, as `armopt optimize`'s: 0 when the solve succeeded and the verdict was printed
// (its warnings on stderr: a tolerance not met is a finding about the problem, not a failure of
// the program); 1 when the solve failed or the input is bad.
#include <cmath>
#include <cstdio>
#include <string>

#include "armopt/arm_optimal_control.hpp"

namespace aoc = armopt::arm_optimal_control;

int main(int argc, char** argv) {
  const std::string problem_file = argc > 1 ? argv[1] : ARMOPT_EXAMPLES_DIR "/problems/swing_up_load_limit.json";
  const std::string out = argc > 2 ? argv[2] : "swing_up_trajectory.csv";
  try {
    const aoc::ArmProblem problem = aoc::loadProblem(problem_file);
    aoc::OptimizeOptions options;
    options.progress = [](const std::string& line) { std::printf("  %s\n", line.c_str()); };
    const aoc::OptimizeReport r = aoc::optimize(problem, options);

    std::printf("status: %s\n", r.result.status.c_str());
    std::printf("cost: %.12g\n", r.result.cost);
    std::printf("intervals: %d (%s, %d refinements)\n", r.intervals,
                std::string(armopt::optimal_control::Transcription::methodName(r.method)).c_str(), r.refinements);
    std::printf("local error: %.3g (tolerance %.3g: %s)\n", r.local_error, r.tolerance,
                r.tolerance_met ? "met" : "NOT met");
    for (int i = 0; i < problem.joints(); ++i) {
      const double limit = problem.joint_torque_limit(i);
      if (!std::isfinite(limit)) continue;
      const double replayed = r.replayed_peak_joint_torque(i);
      std::printf("joint %d constraint torque |r|: limit %.6g, peak at the nodes %.6g, replayed %.6g (%+.2f %%)\n",
                  i + 1, limit, r.peak_joint_torque(i), replayed, 100.0 * (replayed / limit - 1.0));
    }
    for (const std::string& w : aoc::optimizeWarnings(problem, r)) std::fprintf(stderr, "swing_up: warning: %s\n", w.c_str());
    aoc::writeTrajectory(out, r.result.trajectory, problem.joints());
    std::printf("trajectory written to %s\n", out.c_str());
    return r.result.success ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swing_up: %s\n", e.what());
    return 1;
  }
}
