// The Gragg-Bulirsch-Stoer extrapolation method (E. Hairer, S. P. Norsett, G. Wanner, Solving
// Ordinary Differential Equations I, 2nd ed., Springer 1993, §II.9): over a step H, the explicit
// midpoint rule with n_j = 2j substeps (Deuflhard's sequence, Euler start, no smoothing) gives
// T_j1, whose error expands in even powers of H / n_j (Gragg's theorem, ibid. Thm 9.2); the
// Aitken-Neville table
//   T_(j,k+1) = T_(j,k) + (T_(j,k) - T_(j-1,k)) / ((n_j / n_(j-k))^2 - 1)
// gives T_jj of order 2j. The order is chosen from the error estimate: the step is accepted at the
// first j >= 3 whose |T_jj - T_(j,j-1)| (the error of T_(j,j-1), an upper bound for T_jj's, the
// local extrapolation of DOPRI5 and of ODEX) has Hairer's norm (II.4.11) with the given atol and
// rtol below 1; a step that reaches j = kmax unconverged is halved and redone, and the next call starts from
// the last accepted step (doubled when it converged by j = kmax / 2). Reaching order 2j
// costs 1 + j^2 evaluations of f.
//
// Why here: the period map's variational equations (period_map.hpp) are smooth over a 10 ms
// period, where a high order in one step beats DOPRI5's ~9 error-controlled steps of order 5.
// Returns z(t1) in place; allocation-free after construction (workspaces sized once).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armopt::control {

class ExtrapolationIntegrator {
 public:
  static constexpr int kMaxColumns = 8;  // n up to 16: order 16, 65 evaluations per attempt

  // n: the state's size; rtol, atol: as core::Dopri5Options'.
  ExtrapolationIntegrator(int n, double rtol, double atol)
      : rtol_(rtol), atol_(atol), z0_(n), f0_(n), a_(n), b_(n), f_(n), prev_(n, kMaxColumns), cur_(n, kMaxColumns) {}

  long evaluations() const { return evaluations_; }
  long steps() const { return steps_; }
  // The order 2j of the last accepted step.
  int lastOrder() const { return 2 * last_j_; }
  // Forgets the step carried from the last call: the next one starts from the whole interval, as
  // the first did.
  void resetStep() { carried_ = 0.0; }

  // z(t1) from z(t0) in place; rhs(t, z, zdot) with Eigen::VectorXd arguments.
  template <class Rhs>
  void integrate(Rhs&& rhs, double t0, double t1, Eigen::VectorXd& z) {
    // The first step: the last accepted one (doubled after an early convergence), else the interval.
    double t = t0, H = carried_ > 0.0 ? std::min(carried_, t1 - t0) : t1 - t0;
    int halvings = 0;
    while (t < t1) {
      const bool last = H >= t1 - t;  // land on t1 exactly (no ulp-sized last step)
      if (last) H = t1 - t;
      if (step(rhs, t, H, z)) {
        t = last ? t1 : t + H;
        ++steps_;
        carried_ = last_j_ <= kMaxColumns / 2 ? 2.0 * H : H;
      } else {
        H *= 0.5;
        if (++halvings > 40) throw std::runtime_error("ExtrapolationIntegrator: the step size underflowed");
      }
    }
  }

 private:
  template <class Rhs>
  bool step(Rhs& rhs, double t, double H, Eigen::VectorXd& z) {
    z0_ = z;
    rhs(t, z0_, f0_);
    ++evaluations_;
    for (int j = 1; j <= kMaxColumns; ++j) {
      const int n = 2 * j;
      const double h = H / n;
      // Midpoint rule: a = z_(i-1), b = z_i.
      a_ = z0_;
      b_ = z0_ + h * f0_;
      for (int i = 1; i < n; ++i) {
        rhs(t + i * h, b_, f_);
        ++evaluations_;
        a_ += 2.0 * h * f_;
        a_.swap(b_);
      }
      cur_.col(0) = b_;
      for (int k = 1; k < j; ++k) {
        const double ratio = static_cast<double>(n) / static_cast<double>(2 * (j - k));
        cur_.col(k) = cur_.col(k - 1) + (cur_.col(k - 1) - prev_.col(k - 1)) / (ratio * ratio - 1.0);
      }
      if (j >= 3) {
        double sum = 0.0;
        for (Eigen::Index i = 0; i < z0_.size(); ++i) {
          const double scale = atol_ + rtol_ * std::max(std::abs(z0_(i)), std::abs(cur_(i, j - 1)));
          const double e = (cur_(i, j - 1) - cur_(i, j - 2)) / scale;
          sum += e * e;
        }
        if (std::sqrt(sum / static_cast<double>(z0_.size())) <= 1.0) {
          z = cur_.col(j - 1);
          last_j_ = j;
          return true;
        }
      }
      prev_.swap(cur_);
    }
    return false;
  }

  double rtol_, atol_;
  Eigen::VectorXd z0_, f0_, a_, b_, f_;
  Eigen::MatrixXd prev_, cur_;  // rows T_(j-1, .) and T_(j, .) of the table, one column per k
  long evaluations_ = 0, steps_ = 0;
  double carried_ = 0.0;  // the next first step (0: none yet)
  int last_j_ = 0;
};

}  // namespace armopt::control
