// Your own optimizer around armopt's dynamics: a plain NLopt loop (nlopt::opt, LD_SLSQP) that
// embeds the arm's differentiable RK4 step directly, with no collocation and no armopt solver.
//
// Single shooting: the controls are piecewise-constant torques on kSegments equal segments of
// [0, T] (3 joints x kSegments numbers); x(T) comes from RK4 steps x+ = Phi(x, u, h); the gradient
// of x(T) with respect to the controls comes from the step Jacobians by the chain rule (forward
// sensitivities S = dx/dtheta):
//     S_0 = 0,   S_(k+1) = dPhi/dx S_k + dPhi/du E_s(k)
// with E_s the columns of the segment in force at step k. The task: move the default arm from
// hanging at rest, x(0) = (0, -pi/2, 0, 0, 0, 0), to the pose (pi/2, -pi/4, 0) at rest at T = 2 s
// with the least effort sum_s |u_s|^2 dt_s, |u| <= (20, 40, 15) N m. The final state is 6 equality
// constraints for SLSQP.
//
//   build/<dir>/examples/custom_optimizer [trajectory.csv]
//
// Prints the gradient check (chain rule against central differences), the solution, and how far
// the RK4 grid's answer is from the accurate adaptive integrator; writes the trajectory (default
// custom_optimizer.csv: t, q, qd, u on the RK4 grid) for `armopt plot --traj ... --out DIR`.
#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/dynamics/step.hpp"

#include <nlopt.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

namespace {

namespace ad = armopt::dynamics;

constexpr int kSegments = 8;          // torque segments
constexpr int kStepsPerSegment = 25;  // RK4 steps per segment
constexpr double kDuration = 2.0;     // s

// The shooting problem: parameters theta (segment-major: u of segment s is theta[3s .. 3s+2]) to
// x(T) and, when asked, dx(T)/dtheta.
class Shooting {
 public:
  explicit Shooting(const ad::Model& model)
      : step_(model, {ad::DerivativeMethod::Jet}),  // exact Jacobians (central differences also work)
        nx_(model.nx()),
        nu_(model.nq()),
        x0_(model.nx()),
        target_(model.nx()) {
    x0_ << 0.0, -M_PI / 2, 0.0, 0.0, 0.0, 0.0;
    target_ << M_PI / 2, -M_PI / 4, 0.0, 0.0, 0.0, 0.0;
  }

  int parameters() const { return kSegments * nu_; }
  double h() const { return kDuration / (kSegments * kStepsPerSegment); }
  const Eigen::VectorXd& target() const { return target_; }
  const Eigen::VectorXd& x0() const { return x0_; }

  // x(T) for controls theta; with S non-null also S = dx(T)/dtheta (nx x parameters). `states`,
  // when given, receives every state on the grid (columns).
  Eigen::VectorXd finalState(const double* theta, Eigen::MatrixXd* S, Eigen::MatrixXd* states = nullptr) {
    Eigen::VectorXd x = x0_, x_next(nx_);
    Eigen::MatrixXd Phi_x(nx_, nx_), Phi_u(nx_, nu_);
    if (S) S->setZero(nx_, parameters());
    if (states) states->resize(nx_, kSegments * kStepsPerSegment + 1), states->col(0) = x;
    int k = 0;
    for (int s = 0; s < kSegments; ++s) {
      const Eigen::Map<const Eigen::VectorXd> u(theta + s * nu_, nu_);
      for (int j = 0; j < kStepsPerSegment; ++j, ++k) {
        if (S) {
          step_.stepJacobian(x, u, h(), x_next, Phi_x, Phi_u);
          *S = Phi_x * *S;                          // the earlier segments' influence, carried on
          S->middleCols(s * nu_, nu_) += Phi_u;     // this segment's torque acts during this step
        } else {
          step_.step(x, u, h(), x_next);
        }
        x = x_next;
        if (states) states->col(k + 1) = x;
      }
    }
    return x;
  }

  int evaluations = 0;

 private:
  ad::DifferentiableStep step_;
  int nx_, nu_;
  Eigen::VectorXd x0_, target_;
};

// NLopt callbacks. Objective: effort sum_s |u_s|^2 (T / kSegments), exact gradient.
double effort(const std::vector<double>& theta, std::vector<double>& grad, void*) {
  const double dt = kDuration / kSegments;
  double J = 0.0;
  for (std::size_t i = 0; i < theta.size(); ++i) {
    J += theta[i] * theta[i] * dt;
    if (!grad.empty()) grad[i] = 2.0 * theta[i] * dt;
  }
  return J;
}

// Equality constraints c = x(T) - target (6 of them); NLopt wants grad row-major, m x n.
void terminal(unsigned m, double* c, unsigned n, const double* theta, double* grad, void* data) {
  auto& shooting = *static_cast<Shooting*>(data);
  ++shooting.evaluations;
  Eigen::MatrixXd S;
  const Eigen::VectorXd xT = shooting.finalState(theta, grad ? &S : nullptr);
  Eigen::Map<Eigen::VectorXd>(c, m) = xT - shooting.target();
  if (grad) Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(grad, m, n) = S;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "custom_optimizer.csv";
  try {
    const ad::Model model = ad::defaultArm();
    Shooting shooting(model);
    const int np = shooting.parameters();

    // 1. The chain-rule gradient against central differences of the whole shooting map, once, at a
    //    point with some motion in it.
    std::vector<double> theta(np);
    for (int i = 0; i < np; ++i) theta[i] = 3.0 * std::sin(1.0 + 0.7 * i);
    Eigen::MatrixXd S;
    shooting.finalState(theta.data(), &S);
    Eigen::MatrixXd S_fd(model.nx(), np);
    for (int i = 0; i < np; ++i) {
      const double d = 1e-6 * std::max(1.0, std::abs(theta[i]));
      std::vector<double> plus = theta, minus = theta;
      plus[i] += d;
      minus[i] -= d;
      S_fd.col(i) = (shooting.finalState(plus.data(), nullptr) - shooting.finalState(minus.data(), nullptr)) / (2 * d);
    }
    const double gradient_error = (S - S_fd).cwiseAbs().maxCoeff() / S.cwiseAbs().maxCoeff();
    std::printf("gradient check: dx(T)/dtheta (%d x %d) by the chain rule through dPhi/dx, dPhi/du vs central "
                "differences: max difference %.1e relative to its largest entry\n",
                model.nx(), np, gradient_error);

    // 2. The optimization: SLSQP with the 6 terminal equalities, torque bounds, zero initial torques.
    nlopt::opt opt(nlopt::LD_SLSQP, np);
    std::vector<double> lo(np), hi(np);
    const double limit[3] = {20.0, 40.0, 15.0};
    for (int i = 0; i < np; ++i) lo[i] = -(hi[i] = limit[i % 3]);
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_min_objective(effort, nullptr);
    opt.add_equality_mconstraint(terminal, &shooting, std::vector<double>(model.nx(), 1e-8));
    opt.set_xtol_rel(1e-10);
    opt.set_ftol_rel(1e-12);
    opt.set_maxeval(5000);
    std::vector<double> u(np, 0.0);
    double J = 0.0;
    const auto start = std::chrono::steady_clock::now();
    const nlopt::result result = opt.optimize(u, J);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    Eigen::MatrixXd states;
    const Eigen::VectorXd xT = shooting.finalState(u.data(), nullptr, &states);
    const double miss = (xT - shooting.target()).cwiseAbs().maxCoeff();
    std::printf("SLSQP: %s, %d shooting evaluations, %.2f s\n",
                nlopt_result_to_string(static_cast<nlopt_result>(result)), shooting.evaluations, seconds);
    std::printf("  effort J = %.6f N^2 m^2 s, |x(T) - target|_max = %.1e (rad, rad/s)\n", J, miss);
    std::printf("  torques per %.2f s segment (N m):\n", kDuration / kSegments);
    for (int s = 0; s < kSegments; ++s)
      std::printf("    [%4.2f, %4.2f)  u = (%8.3f, %8.3f, %8.3f)\n", s * kDuration / kSegments,
                  (s + 1) * kDuration / kSegments, u[3 * s], u[3 * s + 1], u[3 * s + 2]);

    // 3. Is the answer physical? Replay the torques through the accurate adaptive integrator
    //    (DOPRI5, rtol 1e-10): the RK4 grid's own error shows as the difference at T.
    Eigen::VectorXd times(kSegments);
    Eigen::MatrixXd values(kSegments, 3);
    for (int s = 0; s < kSegments; ++s) {
      times[s] = s * kDuration / kSegments;
      values.row(s) = Eigen::Map<const Eigen::RowVector3d>(u.data() + 3 * s);
    }
    const ad::SimulationLog log =
        ad::simulate(model, shooting.x0(), ad::Input::zeroOrderHold(times, values), kDuration, 1.0 / kDuration);
    Eigen::VectorXd x_accurate(model.nx());
    x_accurate << log.q.bottomRows(1).transpose(), log.qd.bottomRows(1).transpose();
    std::printf("  accurate replay (DOPRI5, rtol 1e-10): |x(T) - x_RK4(T)|_max = %.1e\n",
                (x_accurate - xT).cwiseAbs().maxCoeff());

    // 4. The trajectory on the RK4 grid, for `armopt plot`.
    const int rows = static_cast<int>(states.cols());
    armopt::core::JointLog trajectory;
    trajectory.t.resize(rows);
    for (Eigen::MatrixXd* m : {&trajectory.q, &trajectory.qd, &trajectory.u}) m->resize(rows, 3);
    for (int k = 0; k < rows; ++k) {
      const int s = std::min(k / kStepsPerSegment, kSegments - 1);
      trajectory.t(k) = k * shooting.h();
      trajectory.q.row(k) = states.col(k).head(3).transpose();
      trajectory.qd.row(k) = states.col(k).tail(3).transpose();
      trajectory.u.row(k) = Eigen::Map<const Eigen::RowVector3d>(u.data() + 3 * s);
    }
    armopt::core::writeCsv(out, trajectory.toTable(out));
    std::printf("  trajectory written to %s (armopt plot --traj %s --out DIR draws it)\n", out.c_str(), out.c_str());

    const bool ok = result > 0 && miss < 1e-6 && gradient_error < 1e-6;
    if (!ok) std::fprintf(stderr, "custom_optimizer: did not converge to the target\n");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_optimizer: %s\n", e.what());
    return 1;
  }
}
