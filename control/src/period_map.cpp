// The period map by DOPRI5 on the state and its variational equations.
#include "armopt/control/period_map.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace armopt::control {

PeriodMap::PeriodMap(const optimal_control::ContinuousDynamics& dynamics, const PeriodMapOptions& options)
    : f_(&dynamics),
      nx_(dynamics.nx()),
      nu_(dynamics.nu()),
      state_integrator_(dynamics.nx(), options.integrator),
      variational_integrator_(dynamics.nx() * (1 + dynamics.nx() + dynamics.nu()), options.integrator),
      extrapolation_(dynamics.nx() * (1 + dynamics.nx() + dynamics.nu()), options.integrator.rtol,
                     options.integrator.atol),
      method_(options.method),
      variational_options_(options.integrator),
      u_(dynamics.nu()),
      x_(dynamics.nx()),
      z_(dynamics.nx() * (1 + dynamics.nx() + dynamics.nu())),
      xdot_(dynamics.nx()),
      Fx_(dynamics.nx(), dynamics.nx()),
      Fu_(dynamics.nx(), dynamics.nu()) {
  options.integrator.validate();
}

void PeriodMap::check(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                      double h) const {
  if (x.size() != nx_ || u.size() != nu_)
    throw std::invalid_argument("PeriodMap: x needs " + std::to_string(nx_) + " entries and u " +
                                std::to_string(nu_) + " (got " + std::to_string(x.size()) + " and " +
                                std::to_string(u.size()) + ")");
  if (!(h > 0.0) || !std::isfinite(h))
    throw std::invalid_argument("PeriodMap: the period h must be positive and finite (got " + std::to_string(h) + ")");
  if (!x.allFinite() || !u.allFinite()) throw std::invalid_argument("PeriodMap: x and u must be finite");
}

void PeriodMap::map(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                    Eigen::Ref<Eigen::VectorXd> x_next) {
  check(x, u, h);
  u_ = u;
  x_ = x;
  auto rhs = [this](double, const Eigen::VectorXd& xs, Eigen::VectorXd& xdot) { f_->eval(xs, u_, xdot); };
  state_integrator_.integrate(rhs, 0.0, h, x_);
  x_next = x_;
}

void PeriodMap::jacobians(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                          double h, Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> A,
                          Eigen::Ref<Eigen::MatrixXd> B) {
  check(x, u, h);
  if (A.rows() != nx_ || A.cols() != nx_ || B.rows() != nx_ || B.cols() != nu_)
    throw std::invalid_argument("PeriodMap::jacobians: A must be " + std::to_string(nx_) + " x " +
                                std::to_string(nx_) + " and B " + std::to_string(nx_) + " x " + std::to_string(nu_));
  const int n = nx_, m = nu_;
  u_ = u;
  // z = (x, vec(Phi_x), vec(Phi_u)), column-major.
  z_.head(n) = x;
  Eigen::Map<Eigen::MatrixXd>(z_.data() + n, n, n).setIdentity();
  Eigen::Map<Eigen::MatrixXd>(z_.data() + n + n * n, n, m).setZero();
  auto rhs = [this, n, m](double, const Eigen::VectorXd& z, Eigen::VectorXd& zdot) {
    f_->jacobian(z.head(n), u_, xdot_, Fx_, Fu_);
    zdot.head(n) = xdot_;
    const Eigen::Map<const Eigen::MatrixXd> Px(z.data() + n, n, n), Pu(z.data() + n + n * n, n, m);
    Eigen::Map<Eigen::MatrixXd> dPx(zdot.data() + n, n, n), dPu(zdot.data() + n + n * n, n, m);
    dPx.noalias() = Fx_.lazyProduct(Px);
    dPu.noalias() = Fx_.lazyProduct(Pu);
    dPu += Fu_;
  };
  if (method_ == PeriodMapMethod::Extrapolation) {
    extrapolation_.integrate(rhs, 0.0, h, z_);
  } else {
    // Start from the step the previous call ended on (calls along a trajectory see similar
    // motion): hinit and the 10x-per-step growth from its cautious guess cost more than the period.
    if (carried_step_ > 0.0) {
      variational_options_.initial_step = carried_step_;
      variational_integrator_.setOptions(variational_options_);
    }
    variational_integrator_.integrate(rhs, 0.0, h, z_);
    carried_step_ = variational_integrator_.proposedStep();
  }
  x_next = z_.head(n);
  A = Eigen::Map<const Eigen::MatrixXd>(z_.data() + n, n, n);
  B = Eigen::Map<const Eigen::MatrixXd>(z_.data() + n + n * n, n, m);
}

core::IntegratorStats PeriodMap::stats() const {
  core::IntegratorStats s = state_integrator_.stats();
  const core::IntegratorStats& v = variational_integrator_.stats();
  s.steps += v.steps;
  s.accepted += v.accepted;
  s.rejected += v.rejected;
  s.evaluations += v.evaluations + extrapolation_.evaluations();
  s.steps += extrapolation_.steps();
  s.accepted += extrapolation_.steps();
  return s;
}

}  // namespace armopt::control
