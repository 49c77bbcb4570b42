// Linear-quadratic regulators: for a linear system (A, B), and at an equilibrium of the arm.
//
// Continuous time (Drake's LinearQuadraticRegulator, MATLAB lqr): xdot = A x + B u,
//   J = int_0^inf x'Q x + u'R u dt,  u = -K x,  K = R^-1 B'S,  S from the CARE.
// Discrete time (Drake's DiscreteTimeLinearQuadraticRegulator, MATLAB dlqr, not lqrd):
//   x_(k+1) = A x_k + B u_k,  J = sum_k x_k'Q x_k + u_k'R u_k,  K = (R + B'S B)^-1 B'S A,  S from
//   the DARE. Q and R weigh each step as given; nothing is rescaled by the period.
//
// At an equilibrium of the arm (x* = (q*, 0), u*): u* is the holding torque from the inverse
// dynamics at qd = qdd = 0 (the recursive Newton-Euler algorithm) unless given; a given u* must
// make x* an equilibrium (||f(x*, u*)||_inf <= 1e-9) and any x* with qd != 0 is refused, since with
// viscous friction no motion is an equilibrium. A = df/dx, B = df/du come exactly from the
// differentiable step's Jet method. The continuous controller is u = u* - K (x - x*). The discrete
// one samples x every `period` seconds and holds u = u* - K (x_k - x*) until the next sample; its
// (A_d, B_d) is the exact zero-order-hold discretization of the linearization,
//   [A_d B_d; 0 I] = expm([A B; 0 0] h)
// (C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans. Autom.
// Control 23 (1978) 395-404), by Eigen's scaling-and-squaring Pade exponential (N. J. Higham,
// SIAM J. Matrix Anal. Appl. 26 (2005) 1179-1193).
//
// Every result holds K, S and the closed-loop eigenvalues of A - B K (s-plane) or A_d - B_d K
// (z-plane), sorted by (real part, imaginary part). Errors: std::invalid_argument with what to
// change (the Riccati refusals of riccati.hpp included).
#pragma once

#include "armopt/control/riccati.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <optional>

namespace armopt::control {

struct LinearQuadraticRegulatorResult {
  Eigen::MatrixXd K;                         // u = -K x (nu x nx)
  Eigen::MatrixXd S;                         // optimal cost x0'S x0 (nx x nx)
  Eigen::VectorXcd closed_loop_eigenvalues;  // of A - B K, sorted by (re, im)
  double riccati_residual = 0.0;             // relative residual of S in its Riccati equation
  int riccati_iterations = 0;
};

LinearQuadraticRegulatorResult linearQuadraticRegulator(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                        const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                        const CareOptions& options = {});

LinearQuadraticRegulatorResult discreteTimeLinearQuadraticRegulator(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                                    const DareOptions& options = {});

// Exact zero-order hold of xdot = A x + B u over `period` seconds: x_(k+1) = A_d x_k + B_d u_k.
struct ZeroOrderHold {
  Eigen::MatrixXd A;  // expm(A h)
  Eigen::MatrixXd B;  // int_0^h expm(A s) ds B
};
ZeroOrderHold zeroOrderHold(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                            double period);

// The joint torques that hold the arm still at q: the inverse dynamics at qd = qdd = 0.
Eigen::VectorXd holdingTorque(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& q);

struct EquilibriumLqrOptions {
  // u* at x*; none = the holding torque (the only u that makes a resting x* an equilibrium).
  std::optional<Eigen::VectorXd> u_equilibrium;
  // A given u* is refused when ||f(x*, u*)||_inf exceeds this (rad/s^2): 1e-9 is far above the
  // ~1e-13 rounding of the dynamics at the holding torque and far below any torque error that
  // matters (the arm drifts 1e-9 rad in 1 s under it).
  double equilibrium_tolerance = 1e-9;
  // The Riccati solvers' options (continuous and discrete designs).
  CareOptions care;
  DareOptions dare;
};

struct EquilibriumLqr {
  Eigen::VectorXd x_equilibrium;             // (q*, 0)
  Eigen::VectorXd u_equilibrium;             // u*
  double period = 0.0;                       // controller period h (s); 0 for the continuous design
  Eigen::MatrixXd A, B;                      // df/dx, df/du at (x*, u*) (exact, Jet)
  Eigen::MatrixXd A_d, B_d;                  // their zero-order hold over `period` (discrete design only)
  Eigen::MatrixXd K;                         // gain: u = u* - K (x - x*)
  Eigen::MatrixXd S;                         // Riccati solution
  Eigen::VectorXcd closed_loop_eigenvalues;  // s-plane (continuous) or z-plane (discrete), sorted
  double riccati_residual = 0.0;

  bool discrete() const { return period > 0.0; }
  // u* - K (x - x*), unsaturated.
  Eigen::VectorXd control(const Eigen::Ref<const Eigen::VectorXd>& x) const;
};

// Continuous LQR about the equilibrium x* of the arm (J = int x'Qx + u'Ru dt on the deviations).
EquilibriumLqr linearQuadraticRegulator(const dynamics::Model& model,
                                        const Eigen::Ref<const Eigen::VectorXd>& x_equilibrium,
                                        const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                        const Eigen::Ref<const Eigen::MatrixXd>& R,
                                        const EquilibriumLqrOptions& options = {});

// Discrete LQR at controller period h about x* (J = sum x_k'Qx_k + u_k'Ru_k per step on the
// deviations, the plant's exact zero-order hold).
EquilibriumLqr discreteTimeLinearQuadraticRegulator(const dynamics::Model& model,
                                                    const Eigen::Ref<const Eigen::VectorXd>& x_equilibrium,
                                                    double period, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                    const EquilibriumLqrOptions& options = {});

}  // namespace armopt::control
