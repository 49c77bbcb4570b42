// A linear system xdot = A x + B u behind optimal_control's ContinuousDynamics, for the control
// tests that compare the time-varying designs with closed forms.
#pragma once

#include "armopt/optimal_control/dynamics_interface.hpp"

#include <Eigen/Core>

namespace armopt::control::test {

class LinearSystem : public optimal_control::ContinuousDynamics {
 public:
  LinearSystem(Eigen::MatrixXd A, Eigen::MatrixXd B) : A_(std::move(A)), B_(std::move(B)) {}
  int nx() const override { return static_cast<int>(A_.rows()); }
  int nu() const override { return static_cast<int>(B_.cols()); }
  void eval(const optimal_control::ConstVectorRef& x, const optimal_control::ConstVectorRef& u,
            optimal_control::VectorRef xdot) const override {
    xdot.noalias() = A_ * x;
    xdot.noalias() += B_ * u;
  }
  void jacobian(const optimal_control::ConstVectorRef& x, const optimal_control::ConstVectorRef& u,
                optimal_control::VectorRef xdot, optimal_control::MatrixRef A,
                optimal_control::MatrixRef B) const override {
    eval(x, u, xdot);
    A = A_;
    B = B_;
  }

 private:
  Eigen::MatrixXd A_, B_;
};

}  // namespace armopt::control::test
