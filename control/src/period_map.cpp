// The period map by extrapolation or DOPRI5 on the state and its variational equations, and the
// arm's fused variational right-hand side (arm_variational.hpp).
#include "armopt/control/period_map.hpp"

#include "armopt/control/arm_variational.hpp"

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_derivatives.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace armopt::control {

// ---- ArmVariationalRhs ----

struct ArmVariationalRhs::Workspace {
  dynamics::Data data;
  dynamics::RneaDerivativeWorkspace<double> derivatives;
  Eigen::MatrixXd M, L;        // mass matrix, its Cholesky factor (lower)
  Eigen::VectorXd inv_diag;    // 1 / L(i, i)
  Eigen::MatrixXd dtau;        // n x 2n: dtau_ID / d(q, qd) at qdd
  Eigen::VectorXd zero, qdd, g;
  explicit Workspace(const dynamics::Model& model)
      : data(model), derivatives(model), M(model.nq(), model.nq()), L(model.nq(), model.nq()),
        inv_diag(model.nq()), dtau(model.nq(), 2 * model.nq()), zero(Eigen::VectorXd::Zero(model.nq())),
        qdd(model.nq()), g(model.nq()) {}
  // g <- M^-1 g by the two triangular solves.
  void solve(int n) {
    for (int i = 0; i < n; ++i) {
      double a = g[i];
      for (int k = 0; k < i; ++k) a -= L(i, k) * g[k];
      g[i] = a * inv_diag[i];
    }
    for (int i = n - 1; i >= 0; --i) {
      double a = g[i];
      for (int k = i + 1; k < n; ++k) a -= L(k, i) * g[k];
      g[i] = a * inv_diag[i];
    }
  }
};

namespace {
// Column c of [Phi_x Phi_u] starts at nx + c nx in z (both blocks column-major, consecutive):
// dPhi_top = Phi_bottom, dPhi_bottom = M^-1 (e_u - dtau Phi) with e_u the unit column of a u
// column. N: the joints at compile time (0: n at run time).
template <int N, class W>
void sensitivityColumns(int n_runtime, const double* z, double* zdot, W& w) {
  const int n = N > 0 ? N : n_runtime, nx = 2 * n, ncol = nx + n;
  const double* dtau = w.dtau.data();  // column-major n x 2n
  const double* L = w.L.data();        // column-major n x n, lower
  for (int c = 0; c < ncol; ++c) {
    const double* P = z + nx + c * nx;
    double* dP = zdot + nx + c * nx;
    for (int r = 0; r < n; ++r) dP[r] = P[n + r];
    double local[N > 0 ? N : 1];
    double* g = N > 0 ? local : w.g.data();
    for (int r = 0; r < n; ++r) {
      double a = c - nx == r ? 1.0 : 0.0;
      for (int k = 0; k < nx; ++k) a -= dtau[r + k * n] * P[k];
      g[r] = a;
    }
    for (int i = 0; i < n; ++i) {
      double a = g[i];
      for (int k = 0; k < i; ++k) a -= L[i + k * n] * g[k];
      g[i] = a * w.inv_diag[i];
    }
    for (int i = n - 1; i >= 0; --i) {
      double a = g[i];
      for (int k = i + 1; k < n; ++k) a -= L[k + i * n] * g[k];
      g[i] = a * w.inv_diag[i];
    }
    for (int r = 0; r < n; ++r) dP[n + r] = g[r];
  }
}
}  // namespace

ArmVariationalRhs::ArmVariationalRhs(const dynamics::Model& model)
    : model_(&model), n_(model.nq()), ws_(std::make_unique<Workspace>(model)) {
  model.validate();
}
ArmVariationalRhs::~ArmVariationalRhs() = default;
ArmVariationalRhs::ArmVariationalRhs(ArmVariationalRhs&&) noexcept = default;
ArmVariationalRhs& ArmVariationalRhs::operator=(ArmVariationalRhs&&) noexcept = default;

void ArmVariationalRhs::evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, const Eigen::Ref<const Eigen::VectorXd>& u,
                                 Eigen::Ref<Eigen::VectorXd> zdot) {
  const int n = n_;
  if (z.size() != size() || zdot.size() != size() || u.size() != n)
    throw std::invalid_argument("ArmVariationalRhs: z and zdot need " + std::to_string(size()) + " entries and u " +
                                std::to_string(n));
  Workspace& w = *ws_;
  const auto q = z.head(n), qd = z.segment(n, n);
  // M = L L^T (plain loops: a few joints).
  dynamics::massMatrix(*model_, w.data, q, w.M);
  for (int j = 0; j < n; ++j) {
    double d = w.M(j, j);
    for (int k = 0; k < j; ++k) d -= w.L(j, k) * w.L(j, k);
    if (!(d > 0.0 && std::isfinite(d)))
      throw std::domain_error("ArmVariationalRhs: the mass matrix is not positive definite (Cholesky pivot " +
                              std::to_string(j + 1) + " is " + core::formatNumber(d) +
                              "): the model or the state is not physical");
    w.L(j, j) = std::sqrt(d);
    w.inv_diag[j] = 1.0 / w.L(j, j);
    for (int i = j + 1; i < n; ++i) {
      double a = w.M(i, j);
      for (int k = 0; k < j; ++k) a -= w.L(i, k) * w.L(j, k);
      w.L(i, j) = a * w.inv_diag[j];
    }
  }
  // qdd = M^-1 (u - b(q, qd)), the bias from the RNEA at qdd = 0 (friction included).
  const Eigen::VectorXd& b = dynamics::inverseDynamics(*model_, w.data, q, qd, w.zero);
  w.g = u - b;
  w.solve(n);
  w.qdd = w.g;
  // dtau_ID/d(q, qd) at the solution's qdd (a constant), by the analytic recursion, from the bias
  // RNEA still in w.data (its rotations and velocities).
  dynamics::inverseDynamicsDerivativesFromBias(*model_, w.data, w.derivatives, qd, w.qdd, w.dtau);
  zdot.head(n) = qd;
  zdot.segment(n, n) = w.qdd;
  // The sensitivity columns with n known at compile time for the usual arms (unrolled loops).
  switch (n) {
    case 1: return sensitivityColumns<1>(n, z.data(), zdot.data(), w);
    case 2: return sensitivityColumns<2>(n, z.data(), zdot.data(), w);
    case 3: return sensitivityColumns<3>(n, z.data(), zdot.data(), w);
    case 4: return sensitivityColumns<4>(n, z.data(), zdot.data(), w);
    default: return sensitivityColumns<0>(n, z.data(), zdot.data(), w);
  }
}

// ---- PeriodMap ----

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
      given_initial_step_(options.integrator.initial_step),
      u_(dynamics.nu()),
      x_(dynamics.nx()),
      z_(dynamics.nx() * (1 + dynamics.nx() + dynamics.nu())),
      xdot_(dynamics.nx()),
      Fx_(dynamics.nx(), dynamics.nx()),
      Fu_(dynamics.nx(), dynamics.nu()) {
  options.integrator.validate();
}

PeriodMap::PeriodMap(const dynamics::Model& model, const PeriodMapOptions& options)
    : PeriodMap(std::make_unique<const arm_optimal_control::ArmDynamics>(model), options) {
  arm_ = std::make_unique<ArmVariationalRhs>(model);
}

PeriodMap::PeriodMap(std::unique_ptr<const arm_optimal_control::ArmDynamics> owned, const PeriodMapOptions& options)
    : PeriodMap(*owned, options) {
  owned_ = std::move(owned);
}

PeriodMap::~PeriodMap() = default;
PeriodMap::PeriodMap(PeriodMap&&) noexcept = default;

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
  auto generic = [this, n, m](double, const Eigen::VectorXd& z, Eigen::VectorXd& zdot) {
    f_->jacobian(z.head(n), u_, xdot_, Fx_, Fu_);
    zdot.head(n) = xdot_;
    const Eigen::Map<const Eigen::MatrixXd> Px(z.data() + n, n, n), Pu(z.data() + n + n * n, n, m);
    Eigen::Map<Eigen::MatrixXd> dPx(zdot.data() + n, n, n), dPu(zdot.data() + n + n * n, n, m);
    dPx.noalias() = Fx_.lazyProduct(Px);
    dPu.noalias() = Fx_.lazyProduct(Pu);
    dPu += Fu_;
  };
  auto fused = [this](double, const Eigen::VectorXd& z, Eigen::VectorXd& zdot) { arm_->evaluate(z, u_, zdot); };
  if (arm_)
    integrateVariational(fused, h);
  else
    integrateVariational(generic, h);
  x_next = z_.head(n);
  A = Eigen::Map<const Eigen::MatrixXd>(z_.data() + n, n, n);
  B = Eigen::Map<const Eigen::MatrixXd>(z_.data() + n + n * n, n, m);
}

template <class Rhs>
void PeriodMap::integrateVariational(Rhs& rhs, double h) {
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
}

void PeriodMap::resetStepProposal() {
  carried_step_ = 0.0;
  variational_options_.initial_step = given_initial_step_;
  variational_integrator_.setOptions(variational_options_);
  extrapolation_.resetStep();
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
