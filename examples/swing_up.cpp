// Swing-up of the default 3-link arm (SU-1): from hanging down, x(0) = (0, -pi/2, 0, 0, 0, 0), to
// x(3 s) = (pi/2, pi/2, 0, 0, 0, 0) with |u| <= (20, 20, 8) N m and |qd| <= 6 rad/s, minimizing
// the effort integral of u'u, by Hermite-Simpson collocation on 100 intervals and Ipopt.
//
//   build/<dir>/examples/swing_up [problem.json] [trajectory.csv]
//
// Solves the problem file (default: examples/problems/swing_up.json), prints what the summary
// JSON of `armopt optimize` holds, then tries five initial guesses (this problem has more than
// one local optimum: 136.1025 from the linear guess, 132.6624 from a swing-back guess), then
// refines a 25-interval mesh until the local error is below 1e-4.
#include <cstdio>
#include <string>

#include "armopt/app/arm_optimal_control.hpp"
#include "armopt/app/problem_file.hpp"

int main(int argc, char** argv) {
  const std::string problem_file = argc > 1 ? argv[1] : ARMOPT_EXAMPLES_DIR "/problems/swing_up.json";
  const std::string out = argc > 2 ? argv[2] : "swing_up_trajectory.csv";
  try {
    const armopt::app::ArmProblem problem = armopt::app::loadProblem(problem_file);

    const armopt::app::OptimizeReport r = armopt::app::optimize(problem);
    std::printf("%s, %s %d intervals\n", r.result.status.c_str(), r.method.c_str(), r.intervals);
    std::printf("  cost J = %.9f (effort integral of u'u)\n", r.result.cost);
    std::printf("  %d Ipopt iterations, %.2f s, Hessian: %s\n", r.iterations, r.solve_seconds, r.hessian.c_str());
    std::printf("  local error %.2e (largest over intervals; tolerance %.0e)\n", r.local_error, r.tolerance);
    std::printf("  resimulation error %.2e (open-loop replay from x(0))\n", r.resimulation_error);
    std::printf("  peak |u| = (%.3f, %.3f, %.3f) N m\n", r.peak_u(0), r.peak_u(1), r.peak_u(2));
    armopt::app::writeTrajectory(out, r.result.trajectory, problem.joints());
    std::printf("  trajectory written to %s\n", out.c_str());

    armopt::app::OptimizeOptions several;
    several.starts = 5;
    several.progress = [](const std::string& line) { std::printf("    %s\n", line.c_str()); };
    std::printf("five initial guesses:\n");
    const armopt::app::OptimizeReport best = armopt::app::optimize(problem, several);
    std::printf("  best: start %d (%s), J = %.9f\n", best.start, best.start_description.c_str(), best.result.cost);

    armopt::app::ArmProblem coarse = problem;
    coarse.transcription.intervals = 25;
    coarse.transcription.tolerance = 1e-4;
    armopt::app::OptimizeOptions verbose;
    verbose.progress = several.progress;
    std::printf("mesh refinement from 25 intervals to a local error of 1e-4:\n");
    const armopt::app::OptimizeReport refined = armopt::app::optimize(coarse, verbose);
    std::printf("  J = %.9f on %d intervals, local error %.2e, %d iterations in all, %.2f s\n", refined.result.cost,
                refined.intervals, refined.local_error, refined.iterations, refined.solve_seconds);
    return r.result.success ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swing_up: %s\n", e.what());
    return 1;
  }
}
