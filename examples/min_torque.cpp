// Minimum-effort motion of the default 3-link arm (MT-1), set up in code instead of a problem file:
// x(0) = (0, -pi/2, 0, 0, 0, 0) to x(2 s) = (pi/2, 0, pi/2, 0, 0, 0), |u_i| <= 50 N m,
// |qd_i| <= 6 rad/s, Hermite-Simpson on 50 intervals; then the same with mesh refinement to a
// local error of 1e-5 (examples/problems/min_torque.json is the same problem as a file).
//
//   build/<dir>/examples/min_torque [trajectory.csv]
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

#include "armopt/arm_optimal_control.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/dynamics/model.hpp"

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "min_torque_trajectory.csv";
  try {
    const double pi = std::numbers::pi;
    armopt::arm_optimal_control::ArmProblem p;
    p.source = "min_torque.cpp";
    p.model = armopt::dynamics::loadModel(ARMOPT_EXAMPLES_DIR "/models/arm3.json");
    p.model_source = ARMOPT_EXAMPLES_DIR "/models/arm3.json";
    p.problem.initial_state = (Eigen::VectorXd(6) << 0, -pi / 2, 0, 0, 0, 0).finished();
    p.problem.final_state = (Eigen::VectorXd(6) << pi / 2, 0, pi / 2, 0, 0, 0).finished();
    p.problem.duration = 2.0;
    const double inf = std::numeric_limits<double>::infinity();
    p.problem.u_lower = Eigen::VectorXd::Constant(3, -50);
    p.problem.u_upper = Eigen::VectorXd::Constant(3, 50);
    p.problem.x_lower = (Eigen::VectorXd(6) << -inf, -inf, -inf, -6, -6, -6).finished();
    p.problem.x_upper = (Eigen::VectorXd(6) << inf, inf, inf, 6, 6, 6).finished();
    p.problem.cost = {1.0, 0.0, 0.0};  // effort only
    p.joint_force_limit = p.joint_torque_limit = Eigen::VectorXd::Constant(3, inf);  // no load limits
    p.transcription.method = armopt::optimal_control::Transcription::Method::HermiteSimpson;
    p.transcription.intervals = 50;

    const armopt::arm_optimal_control::OptimizeReport r = armopt::arm_optimal_control::optimize(p);
    std::printf("N = 50:   %s, J = %.9f, %d iterations, local error %.2e, %.3f s\n", r.result.status.c_str(),
                r.result.cost, r.iterations, r.local_error, r.solve_seconds);
    armopt::arm_optimal_control::writeTrajectory(out, r.result.trajectory, 3);

    p.transcription.tolerance = 1e-5;
    armopt::arm_optimal_control::OptimizeOptions o;
    o.progress = [](const std::string& line) { std::printf("    %s\n", line.c_str()); };
    const armopt::arm_optimal_control::OptimizeReport refined = armopt::arm_optimal_control::optimize(p, o);
    std::printf("refined: %s, J = %.9f on %d intervals, %d iterations in all, local error %.2e, %.3f s\n",
                refined.result.status.c_str(), refined.result.cost, refined.intervals, refined.iterations,
                refined.local_error, refined.solve_seconds);
    return r.result.success && refined.result.success ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "min_torque: %s\n", e.what());
    return 1;
  }
}
