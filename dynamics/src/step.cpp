#include "armopt/dynamics/step.hpp"

#include "armopt/core/differences.hpp"
#include "armopt/core/io.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/limits.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_derivatives.hpp"

#include <ceres/jet.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace armopt::dynamics {

using Jet = ceres::Jet<double, DifferentiableStep::kJetLanes>;

namespace {

template <class S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;

// Evaluation buffers of one scalar type: the dynamics workspace and RK4 stages.
template <class S>
struct Evaluator {
  DataTpl<S> data;
  VecX<S> x, u, p, out;        // inputs (x, u, p) and the output
  VecX<S> k1, k2, k3, k4, xs;  // RK4 stages
  VecX<S> densities, friction;

  Evaluator(const Model& model, int nk)
      : data(model),
        x(VecX<S>::Zero(2 * model.nq())),
        u(VecX<S>::Zero(model.nq())),
        p(VecX<S>::Zero(model.nq() + nk)),
        out(VecX<S>::Zero(2 * model.nq())),
        k1(out), k2(out), k3(out), k4(out), xs(out),
        densities(VecX<S>::Zero(model.nq())),
        friction(VecX<S>::Zero(nk)) {}

  void applyParameters(const Model& model) {
    const int n = model.nq();
    densities = p.head(n);
    friction = p.tail(p.size() - n);
    setParameters(model, data, densities, friction);
  }

  // xdot = f(xin, u) with the current parameters.
  void rhs(const Model& model, DynamicsPath path, const VecX<S>& xin, VecX<S>& xdot) {
    const int n = model.nq();
    const auto q = xin.head(n);
    const auto qd = xin.tail(n);
    if (path == DynamicsPath::Reduced)
      aba(model, data, q, qd, u);
    else
      constraintDynamics(model, data, q, qd, u);
    xdot.head(n) = qd;
    xdot.tail(n) = data.qdd;
  }

  // out = f(x, u) or Phi(x, u, h), parameters from p.
  void evaluate(const Model& model, DynamicsPath path, bool rk4, double h) {
    applyParameters(model);
    if (!rk4) {
      rhs(model, path, x, out);
      return;
    }
    const S hh(h);
    rhs(model, path, x, k1);
    xs = x + (S(0.5) * hh) * k1;
    rhs(model, path, xs, k2);
    xs = x + (S(0.5) * hh) * k2;
    rhs(model, path, xs, k3);
    xs = x + hh * k3;
    rhs(model, path, xs, k4);
    out = x + (hh / S(6)) * (k1 + S(2) * k2 + S(2) * k3 + k4);
  }
};

[[noreturn]] void throwNotPositiveDefinite(const Eigen::MatrixXd& M, Eigen::Index j, double pivot) {
  throw std::domain_error("DifferentiableStep: the mass matrix is not positive definite (Cholesky pivot " +
                          std::to_string(j + 1) + " of " + std::to_string(M.rows()) + " is " +
                          core::formatNumber(pivot) + ", M(1,1) = " + core::formatNumber(M(0, 0)) +
                          "): the parameters or the state are not physical (a density <= 0, or values that overflow)");
}

// M = L L^T, Linv = L^-1 and Minv = L^-T L^-1 for a symmetric positive definite M (only its
// lower triangle is read). Plain loops: at an arm's few joints they cost a fraction of Eigen's
// dynamic-size LLT and triangular-solve kernels, and they work for any n.
void invertSpd(const Eigen::MatrixXd& M, Eigen::MatrixXd& Linv, Eigen::MatrixXd& Minv) {
  const Eigen::Index n = M.rows();
  Eigen::MatrixXd& L = Minv;  // the factor lives in Minv's lower triangle until the last step
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = M(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    // Not > 0 (or NaN): M is not positive definite, and every derivative below would be NaN.
    if (!(d > 0.0 && std::isfinite(d))) throwNotPositiveDefinite(M, j, d);
    L(j, j) = std::sqrt(d);
    const double inv = 1.0 / L(j, j);
    Linv(j, j) = inv;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double a = M(i, j);
      for (Eigen::Index k = 0; k < j; ++k) a -= L(i, k) * L(j, k);
      L(i, j) = a * inv;
    }
  }
  // Linv by forward substitution, column by column.
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double a = 0.0;
      for (Eigen::Index k = j; k < i; ++k) a -= L(i, k) * Linv(k, j);
      Linv(i, j) = a * Linv(i, i);
    }
  // Minv(i, j) = sum over k >= max(i, j) of Linv(k, i) Linv(k, j): reads Linv only, so it may
  // overwrite L.
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j; i < n; ++i) {
      double a = 0.0;
      for (Eigen::Index k = i; k < n; ++k) a += Linv(k, i) * Linv(k, j);
      Minv(i, j) = a;
      Minv(j, i) = a;
    }
}

// The Jet recursion at x = (q, qd) and constant accelerations, out of line: the exact method and
// InverseDynamicsDerivatives share one compiled copy (inlined into each, it doubled the compile).
[[gnu::noinline]] void jetInverseDynamics(const Model& model, DataTpl<Jet>& data, const VecX<Jet>& x,
                                          const Eigen::Ref<const Eigen::VectorXd>& qdd) {
  const int n = model.nq();
  inverseDynamics(model, data, x.head(n), x.tail(n), qdd);
}

}  // namespace

struct DifferentiableStep::Workspace {
  Evaluator<double> plain;      // values, at the current parameters
  Evaluator<double> perturbed;  // finite differences
  Evaluator<Jet> jet;           // JetDirect, and the Jet RNEA of the exact method
  Eigen::VectorXd z0;           // (x, u, p) at the evaluation point
  Eigen::VectorXd fa, fb;
  Eigen::MatrixXd D;            // nx x nz: columns of d(output)/dz
  // Exact method: mass matrix, its Cholesky factor's inverse, M^-1, and the RK4 chain rule.
  Eigen::MatrixXd M, Linv, Minv;
  // Whether jet.data holds the current p with no derivative lanes (the exact method's usual case).
  bool jet_parameters_current = false;
  Eigen::MatrixXd Fz, K1, K2, K3, K4, X;
  Eigen::VectorXd xs, xv, k1, k2, k3, k4;
  Eigen::VectorXd zero_qdd;  // n zeros: the bias b(q, qd) is the RNEA at qdd = 0
  Workspace(const Model& model, int nk) : plain(model, nk), perturbed(model, nk), jet(model, nk) {}
};

DerivativeMethod derivativeMethodFromString(const std::string& name) {
  if (name == "central") return DerivativeMethod::Central;
  if (name == "forward") return DerivativeMethod::Forward;
  if (name == "jet") return DerivativeMethod::Jet;
  if (name == "jet-direct") return DerivativeMethod::JetDirect;
  throw std::invalid_argument("unknown derivative method '" + name +
                              "' (expected central, forward, jet or jet-direct)");
}

DifferentiableStep::DifferentiableStep(const Model& model, const StepOptions& options)
    : model_(&model), options_(options), nq_(model.nq()) {
  model.validate();
  nk_ = options.friction_per_joint ? nq_ : static_cast<int>(model.friction.size());
  p_ = nominalParameters();
  ws_ = std::make_unique<Workspace>(model, nk_);
  const int nz = nx() + nu() + np();
  auto& w = *ws_;
  w.z0 = Eigen::VectorXd::Zero(nz);
  w.fa = w.fb = w.xs = w.xv = w.k1 = w.k2 = w.k3 = w.k4 = Eigen::VectorXd::Zero(nx());
  w.D = w.Fz = w.K1 = w.K2 = w.K3 = w.K4 = w.X = Eigen::MatrixXd::Zero(nx(), nz);
  w.M = w.Linv = w.Minv = Eigen::MatrixXd::Zero(nq_, nq_);
  w.zero_qdd = Eigen::VectorXd::Zero(nq_);
  setParameters(p_);
}

DifferentiableStep::~DifferentiableStep() = default;
DifferentiableStep::DifferentiableStep(DifferentiableStep&&) noexcept = default;
DifferentiableStep& DifferentiableStep::operator=(DifferentiableStep&&) noexcept = default;

Eigen::VectorXd DifferentiableStep::nominalParameters() const {
  Eigen::VectorXd p(nq_ + nk_);
  for (int i = 0; i < nq_; ++i) p[i] = model_->links[i].density;
  for (int k = 0; k < nk_; ++k) p[nq_ + k] = nk_ == 1 ? model_->friction[0] : model_->frictionOf(k);
  return p;
}

void DifferentiableStep::setParameters(const Eigen::Ref<const Eigen::VectorXd>& p) {
  if (p.size() != np())
    throw std::invalid_argument("DifferentiableStep::setParameters: expected " + std::to_string(np()) +
                                " parameters (densities, friction), got " + std::to_string(p.size()));
  requirePhysicalParameters(p.head(nq_), p.tail(nk_), "DifferentiableStep::setParameters");
  p_ = p;
  ws_->plain.p = p_;
  ws_->plain.applyParameters(*model_);
  ws_->jet_parameters_current = false;
}

double DifferentiableStep::differenceStep(double z, DerivativeMethod method) {
  return core::differenceStep(z, method == DerivativeMethod::Forward ? core::DifferenceKind::Forward
                                                                     : core::DifferenceKind::Central);
}

void DifferentiableStep::requireSizes(const Eigen::Ref<const Eigen::VectorXd>& x,
                                      const Eigen::Ref<const Eigen::VectorXd>& u) const {
  if (x.size() != nx() || u.size() != nu())
    throw std::invalid_argument("DifferentiableStep: x needs " + std::to_string(nx()) + " entries and u " +
                                std::to_string(nu()) + ", got " + std::to_string(x.size()) + " and " +
                                std::to_string(u.size()));
}

void DifferentiableStep::dynamics(const Eigen::Ref<const Eigen::VectorXd>& x,
                                  const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::Ref<Eigen::VectorXd> xdot) {
  requireSizes(x, u);
  auto& e = ws_->plain;
  e.x = x;
  e.u = u;
  e.rhs(*model_, options_.path, e.x, e.out);
  xdot = e.out;
}

void DifferentiableStep::step(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& u,
                              double h, Eigen::Ref<Eigen::VectorXd> x_next) {
  requireSizes(x, u);
  auto& e = ws_->plain;
  e.x = x;
  e.u = u;
  e.p = p_;
  e.evaluate(*model_, options_.path, true, h);
  x_next = e.out;
}

void DifferentiableStep::exactContinuous(const Eigen::Ref<const Eigen::VectorXd>& x,
                                         const Eigen::Ref<const Eigen::VectorXd>& u, bool with_p,
                                         Eigen::VectorXd& value, Eigen::MatrixXd& Dz) {
  const int n = nq_, nx_ = nx(), nu_ = nu(), np_ = np();
  auto& w = *ws_;
  // Joint-space inertia and its inverse.
  auto& e = w.plain;
  massMatrix(*model_, e.data, x.head(n), w.M);
  invertSpd(w.M, w.Linv, w.Minv);
  // The value: on the reduced path qdd = M^-1 (u - b(q, qd)) with the bias b from one RNEA at
  // qdd = 0 (the same accelerations as aba, from the inverse needed anyway); on the constraint
  // path, by the constraint formulation.
  value.head(n) = x.tail(n);
  if (options_.path == DynamicsPath::Reduced) {
    inverseDynamics(*model_, e.data, x.head(n), x.tail(n), w.zero_qdd);
    for (int r = 0; r < n; ++r) {
      double acc = 0.0;
      for (int k = 0; k < n; ++k) acc += w.Minv(r, k) * (u[k] - e.data.tau[k]);
      value[n + r] = acc;
    }
  } else {
    value.tail(n) = constraintDynamics(*model_, e.data, x.head(n), x.tail(n), u);
  }
  // f = (qd, qdd): dqd/dqd = I; dqdd/du = M^-1; dqdd/dz = -M^-1 dtau/dz for z in (q, qd[, p]),
  // dtau/dz by Jets through the RNEA at the solution's qdd (passed as doubles: a constant).
  Dz.setZero();
  for (int r = 0; r < n; ++r) Dz(r, n + r) = 1.0;
  for (int c = 0; c < nu_; ++c)
    for (int r = 0; r < n; ++r) Dz(n + r, nx_ + c) = w.Minv(r, c);
  auto& j = w.jet;
  const int lanes_total = nx_ + (with_p ? np_ : 0);
  for (int c0 = 0; c0 < lanes_total; c0 += kJetLanes) {
    const int lanes = std::min(kJetLanes, lanes_total - c0);
    auto seed = [&](int lane_index, double a) {
      Jet v(a);
      const int l = lane_index - c0;
      if (l >= 0 && l < lanes) v.v[l] = 1.0;
      return v;
    };
    for (int k = 0; k < nx_; ++k) j.x[k] = seed(k, x[k]);
    // Masses and inertias as Jets: recomputed only when they carry lanes or p has changed.
    if (with_p || !w.jet_parameters_current) {
      for (int k = 0; k < np_; ++k) j.p[k] = with_p ? seed(nx_ + k, p_[k]) : Jet(p_[k]);
      j.applyParameters(*model_);
      w.jet_parameters_current = !with_p;
    }
    jetInverseDynamics(*model_, j.data, j.x, value.tail(n));
    for (int l = 0; l < lanes; ++l) {
      const int lane = c0 + l;
      const int col = lane < nx_ ? lane : nu_ + lane;  // skip the u columns of z
      for (int r = 0; r < n; ++r) {
        double acc = 0.0;
        for (int k = 0; k < n; ++k) acc -= w.Minv(r, k) * j.data.tau[k].v[l];
        Dz(n + r, col) = acc;
      }
    }
  }
}

void DifferentiableStep::derivatives(Output output, const Eigen::Ref<const Eigen::VectorXd>& x,
                                     const Eigen::Ref<const Eigen::VectorXd>& u, double h, int first, int count,
                                     Eigen::Ref<Eigen::VectorXd> value) {
  requireSizes(x, u);
  const bool rk4 = output == Output::Step;
  const int nx_ = nx(), nu_ = nu();
  auto& w = *ws_;
  Eigen::MatrixXd& D = w.D;
  const bool with_p = first + count > nx_ + nu_;

  if (options_.method == DerivativeMethod::Jet) {
    w.xv = x;
    if (!rk4) {
      exactContinuous(w.xv, u, with_p, w.fa, D);
      value = w.fa;
      return;
    }
    // RK4 by the chain rule through its stages: K_j = f_x(x_j) X_j + [0, f_u, f_p](x_j),
    // X_1 = E, X_2 = E + h/2 K_1, X_3 = E + h/2 K_2, X_4 = E + h K_3, with E = dx/dz = [I 0 0];
    // dPhi/dz = E + h/6 (K_1 + 2 K_2 + 2 K_3 + K_4).
    // The products by plain loops that use the structure of f = (qd, qdd): the qd rows of Fz are
    // [0 I 0 0], so K's top rows are X's qd rows (Eigen's dynamic-size GEMM took ~3k instructions
    // per stage for these few-row products).
    auto stage = [&](const Eigen::VectorXd& xs, Eigen::VectorXd& k, Eigen::MatrixXd& K) {
      exactContinuous(xs, u, with_p, k, w.Fz);
      const int n = nq_;
      for (Eigen::Index c = 0; c < K.cols(); ++c) {
        for (int r = 0; r < n; ++r) K(r, c) = w.X(n + r, c);
        for (int r = n; r < nx_; ++r) {
          double a = c >= nx_ ? w.Fz(r, c) : 0.0;
          for (int i = 0; i < nx_; ++i) a += w.Fz(r, i) * w.X(i, c);
          K(r, c) = a;
        }
      }
    };
    auto setX = [&](double factor, const Eigen::MatrixXd* K) {
      if (K)
        w.X = factor * *K;
      else
        w.X.setZero();
      w.X.leftCols(nx_).diagonal().array() += 1.0;
    };
    setX(0.0, nullptr);
    stage(w.xv, w.k1, w.K1);
    w.xs = w.xv + 0.5 * h * w.k1;
    setX(0.5 * h, &w.K1);
    stage(w.xs, w.k2, w.K2);
    w.xs = w.xv + 0.5 * h * w.k2;
    setX(0.5 * h, &w.K2);
    stage(w.xs, w.k3, w.K3);
    w.xs = w.xv + h * w.k3;
    setX(h, &w.K3);
    stage(w.xs, w.k4, w.K4);
    value = w.xv + (h / 6.0) * (w.k1 + 2.0 * w.k2 + 2.0 * w.k3 + w.k4);
    D = (h / 6.0) * (w.K1 + 2.0 * w.K2 + 2.0 * w.K3 + w.K4);
    D.leftCols(nx_).diagonal().array() += 1.0;
    return;
  }

  auto& z0 = w.z0;
  z0.head(nx_) = x;
  z0.segment(nx_, nu_) = u;
  z0.tail(np()) = p_;
  auto load = [&](auto& e, const Eigen::VectorXd& z) {
    e.x = z.head(nx_);
    e.u = z.segment(nx_, nu_);
    e.p = z.tail(np());
  };

  if (options_.method == DerivativeMethod::JetDirect) {
    auto& e = w.jet;
    w.jet_parameters_current = false;  // evaluate() seeds p lanes into the same Jet workspace
    for (int c0 = 0; c0 < count; c0 += kJetLanes) {
      const int lanes = std::min(kJetLanes, count - c0);
      for (int k = 0; k < z0.size(); ++k) {
        Jet zj(z0[k]);
        const int lane = k - (first + c0);
        if (lane >= 0 && lane < lanes) zj.v[lane] = 1.0;
        if (k < nx_)
          e.x[k] = zj;
        else if (k < nx_ + nu_)
          e.u[k - nx_] = zj;
        else
          e.p[k - nx_ - nu_] = zj;
      }
      e.evaluate(*model_, options_.path, rk4, h);
      for (int r = 0; r < nx_; ++r) {
        if (c0 == 0) value[r] = e.out[r].a;
        for (int l = 0; l < lanes; ++l) D(r, first + c0 + l) = e.out[r].v[l];
      }
    }
    return;
  }

  auto& e = w.perturbed;
  load(e, z0);
  e.evaluate(*model_, options_.path, rk4, h);
  value = e.out;
  const bool central = options_.method == DerivativeMethod::Central;
  for (int c = 0; c < count; ++c) {
    const int k = first + c;
    const double hk = differenceStep(z0[k], options_.method);
    load(e, z0);
    auto coord = [&](double zk) {
      if (k < nx_)
        e.x[k] = zk;
      else if (k < nx_ + nu_)
        e.u[k - nx_] = zk;
      else
        e.p[k - nx_ - nu_] = zk;
    };
    coord(z0[k] + hk);
    e.evaluate(*model_, options_.path, rk4, h);
    w.fa = e.out;
    if (central) {
      coord(z0[k] - hk);
      e.evaluate(*model_, options_.path, rk4, h);
      w.fb = e.out;
      D.col(k) = (w.fa - w.fb) / (2.0 * hk);
    } else {
      D.col(k) = (w.fa - value) / hk;
    }
  }
}

void DifferentiableStep::jacobian(const Eigen::Ref<const Eigen::VectorXd>& x,
                                  const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::Ref<Eigen::VectorXd> xdot,
                                  Eigen::Ref<Eigen::MatrixXd> A, Eigen::Ref<Eigen::MatrixXd> B) {
  if (A.rows() != nx() || A.cols() != nx() || B.rows() != nx() || B.cols() != nu())
    throw std::invalid_argument("DifferentiableStep::jacobian: A must be nx x nx and B nx x nu");
  derivatives(Output::Dynamics, x, u, 0.0, 0, nx() + nu(), xdot);  // one Jet pass for the 3-link arm
  A = ws_->D.leftCols(nx());
  B = ws_->D.middleCols(nx(), nu());
}

void DifferentiableStep::parameterJacobian(const Eigen::Ref<const Eigen::VectorXd>& x,
                                           const Eigen::Ref<const Eigen::VectorXd>& u,
                                           Eigen::Ref<Eigen::VectorXd> xdot, Eigen::Ref<Eigen::MatrixXd> P) {
  if (P.rows() != nx() || P.cols() != np())
    throw std::invalid_argument("DifferentiableStep::parameterJacobian: P must be nx x np");
  derivatives(Output::Dynamics, x, u, 0.0, nx() + nu(), np(), xdot);
  P = ws_->D.rightCols(np());
}

void DifferentiableStep::stepJacobian(const Eigen::Ref<const Eigen::VectorXd>& x,
                                      const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                                      Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> Phi_x,
                                      Eigen::Ref<Eigen::MatrixXd> Phi_u) {
  if (Phi_x.rows() != nx() || Phi_x.cols() != nx() || Phi_u.rows() != nx() || Phi_u.cols() != nu())
    throw std::invalid_argument("DifferentiableStep::stepJacobian: Phi_x must be nx x nx and Phi_u nx x nu");
  derivatives(Output::Step, x, u, h, 0, nx() + nu(), x_next);
  Phi_x = ws_->D.leftCols(nx());
  Phi_u = ws_->D.middleCols(nx(), nu());
}

void DifferentiableStep::stepJacobian(const Eigen::Ref<const Eigen::VectorXd>& x,
                                      const Eigen::Ref<const Eigen::VectorXd>& u, double h,
                                      Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> Phi_x,
                                      Eigen::Ref<Eigen::MatrixXd> Phi_u, Eigen::Ref<Eigen::MatrixXd> Phi_p) {
  if (Phi_x.rows() != nx() || Phi_x.cols() != nx() || Phi_u.rows() != nx() || Phi_u.cols() != nu() ||
      Phi_p.rows() != nx() || Phi_p.cols() != np())
    throw std::invalid_argument(
        "DifferentiableStep::stepJacobian: Phi_x, Phi_u, Phi_p must be nx x nx, nx x nu, nx x np");
  derivatives(Output::Step, x, u, h, 0, nx() + nu() + np(), x_next);
  Phi_x = ws_->D.leftCols(nx());
  Phi_u = ws_->D.middleCols(nx(), nu());
  Phi_p = ws_->D.rightCols(np());
}

// ---- InverseDynamicsDerivatives (rnea_derivatives.hpp) ----

struct InverseDynamicsDerivatives::Workspace {
  DataTpl<Jet> data;  // nominal parameters, constants
  VecX<Jet> x;
  Eigen::VectorXd qdd;
  explicit Workspace(const Model& model) : data(model), x(2 * model.nq()), qdd(model.nq()) {}
};

InverseDynamicsDerivatives::InverseDynamicsDerivatives(const Model& model)
    : model_(&model), ws_(std::make_unique<Workspace>(model)) {
  model.validate();
}
InverseDynamicsDerivatives::~InverseDynamicsDerivatives() = default;
InverseDynamicsDerivatives::InverseDynamicsDerivatives(InverseDynamicsDerivatives&&) noexcept = default;
InverseDynamicsDerivatives& InverseDynamicsDerivatives::operator=(InverseDynamicsDerivatives&&) noexcept = default;

void InverseDynamicsDerivatives::compute(const Eigen::Ref<const Eigen::VectorXd>& x,
                                         const Eigen::Ref<const Eigen::VectorXd>& qdd, Eigen::MatrixXd& dtau) {
  const int n = model_->nq(), nx = 2 * n;
  if (x.size() != nx || qdd.size() != n)
    throw std::invalid_argument("InverseDynamicsDerivatives: x needs " + std::to_string(nx) + " entries and qdd " +
                                std::to_string(n));
  auto& w = *ws_;
  if (dtau.rows() != n || dtau.cols() != nx) dtau.resize(n, nx);
  w.qdd = qdd;
  for (int c0 = 0; c0 < nx; c0 += DifferentiableStep::kJetLanes) {
    const int lanes = std::min(DifferentiableStep::kJetLanes, nx - c0);
    for (int k = 0; k < nx; ++k) {
      w.x[k] = Jet(x[k]);
      if (k >= c0 && k < c0 + lanes) w.x[k].v[k - c0] = 1.0;
    }
    jetInverseDynamics(*model_, w.data, w.x, w.qdd);
    for (int l = 0; l < lanes; ++l)
      for (int r = 0; r < n; ++r) dtau(r, c0 + l) = w.data.tau[r].v[l];
  }
}

}  // namespace armopt::dynamics
