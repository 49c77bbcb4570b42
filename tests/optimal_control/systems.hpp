#pragma once
// Small systems for the optimal_control tests: a double integrator, Kelly's cart-pole, and a
// nonlinear toy with exact second derivatives (plus a path constraint).

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "armopt/optimal_control/dynamics_interface.hpp"
#include "armopt/optimal_control/problem.hpp"

namespace armopt::optimal_control::testing {

/// Rest to rest from 0 to 1 in T = 1 (x = (position, velocity)); with the cost integral u^2 on the
/// double integrator, u* = 6 - 12 t, J* = 12.
inline Problem restToRest() {
  Problem p;
  p.initial_state = Eigen::Vector2d(0.0, 0.0);
  p.final_state = Eigen::Vector2d(1.0, 0.0);
  p.duration = 1.0;
  return p;
}

/// x = (position, velocity), xdot = (v, u).
class DoubleIntegrator : public ContinuousDynamics {
 public:
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot) const override {
    xdot << x(1), u(0);
  }
  void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot, MatrixRef A,
                MatrixRef B) const override {
    eval(x, u, xdot);
    A << 0, 1, 0, 0;
    B << 0, 1;
  }
  void hessian(const ConstVectorRef&, const ConstVectorRef&, const ConstVectorRef&, MatrixRef H) const override {
    H.setZero();
  }
  bool hessianIsExact() const override { return true; }
  BoolMatrix jacobianPattern() const override {
    BoolMatrix p(2, 3);
    p << false, true, false, false, false, true;
    return p;
  }
};

/// Kelly (SIAM Review 59(4), 2017), appendix E, eqs. (E.1)-(E.2): x = (q1, q2, q1d, q2d), cart
/// position q1, pole angle q2 (0 = hanging down), force u on the cart. Analytic Jacobian; second
/// derivatives by the interface's default central differences.
class CartPole : public ContinuousDynamics {
 public:
  double m1 = 1.0, m2 = 0.3, l = 0.5, g = 9.81;

  int nx() const override { return 4; }
  int nu() const override { return 1; }

  void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot) const override {
    const double s = std::sin(x(1)), c = std::cos(x(1)), w = x(3);
    const double D = m1 + m2 * (1.0 - c * c);
    xdot(0) = x(2);
    xdot(1) = x(3);
    xdot(2) = (l * m2 * s * w * w + u(0) + m2 * g * c * s) / D;
    xdot(3) = -(l * m2 * c * s * w * w + u(0) * c + (m1 + m2) * g * s) / (l * D);
  }

  void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot, MatrixRef A,
                MatrixRef B) const override {
    eval(x, u, xdot);
    const double s = std::sin(x(1)), c = std::cos(x(1)), w = x(3), f = u(0);
    const double D = m1 + m2 * s * s, dD = 2.0 * m2 * s * c;
    const double n1 = l * m2 * s * w * w + f + m2 * g * c * s;
    const double dn1 = l * m2 * c * w * w + m2 * g * (c * c - s * s);
    const double n2 = l * m2 * c * s * w * w + f * c + (m1 + m2) * g * s;
    const double dn2 = l * m2 * (c * c - s * s) * w * w - f * s + (m1 + m2) * g * c;
    A.setZero();
    A(0, 2) = 1.0;
    A(1, 3) = 1.0;
    A(2, 1) = (dn1 * D - n1 * dD) / (D * D);
    A(2, 3) = 2.0 * l * m2 * s * w / D;
    A(3, 1) = -(dn2 * D - n2 * dD) / (l * D * D);
    A(3, 3) = -2.0 * l * m2 * c * s * w / (l * D);
    B(0, 0) = 0.0;
    B(1, 0) = 0.0;
    B(2, 0) = 1.0 / D;
    B(3, 0) = -c / (l * D);
  }

  BoolMatrix jacobianPattern() const override {
    BoolMatrix p = BoolMatrix::Constant(4, 5, false);
    p(0, 2) = p(1, 3) = true;
    p(2, 1) = p(2, 3) = p(2, 4) = true;
    p(3, 1) = p(3, 3) = p(3, 4) = true;
    return p;
  }
};

/// f1 = x2 + 0.1 x1 u, f2 = -sin x1 + u cos x1 + 0.2 u^2 x2: nonlinear in x and u, with exact
/// second derivatives when `exact` (else the interface's central differences).
class Toy : public ContinuousDynamics {
 public:
  explicit Toy(bool exact = true) : exact_(exact) {}
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot) const override {
    xdot(0) = x(1) + 0.1 * x(0) * u(0);
    xdot(1) = -std::sin(x(0)) + u(0) * std::cos(x(0)) + 0.2 * u(0) * u(0) * x(1);
  }
  void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot, MatrixRef A,
                MatrixRef B) const override {
    eval(x, u, xdot);
    A << 0.1 * u(0), 1.0, -std::cos(x(0)) - u(0) * std::sin(x(0)), 0.2 * u(0) * u(0);
    B << 0.1 * x(0), std::cos(x(0)) + 0.4 * u(0) * x(1);
  }
  void hessian(const ConstVectorRef& x, const ConstVectorRef& u, const ConstVectorRef& lambda,
               MatrixRef H) const override {
    if (!exact_) return ContinuousDynamics::hessian(x, u, lambda, H);
    Eigen::Matrix3d H1 = Eigen::Matrix3d::Zero(), H2 = Eigen::Matrix3d::Zero();
    H1(0, 2) = H1(2, 0) = 0.1;
    H2(0, 0) = std::sin(x(0)) - u(0) * std::cos(x(0));
    H2(0, 2) = H2(2, 0) = -std::sin(x(0));
    H2(1, 2) = H2(2, 1) = 0.4 * u(0);
    H2(2, 2) = 0.4 * x(1);
    H = lambda(0) * H1 + lambda(1) * H2;
  }
  bool hessianIsExact() const override { return exact_; }

 private:
  bool exact_;
};

/// g = (x1^2 + u^2, sin(x2) u) with -1 <= g1 <= 4, g2 <= 0.5; FD second derivatives.
class ToyPath : public PathConstraint {
 public:
  int ng() const override { return 2; }
  void bounds(VectorRef lower, VectorRef upper) const override {
    lower << -1.0, -std::numeric_limits<double>::infinity();
    upper << 4.0, 0.5;
  }
  void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef g) const override {
    g << x(0) * x(0) + u(0) * u(0), std::sin(x(1)) * u(0);
  }
  void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef g, MatrixRef Gx,
                MatrixRef Gu) const override {
    eval(x, u, g);
    Gx << 2.0 * x(0), 0.0, 0.0, std::cos(x(1)) * u(0);
    Gu << 2.0 * u(0), std::sin(x(1));
  }
};

}  // namespace armopt::optimal_control::testing
