#include "armopt/optimal_control/transcription.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

namespace armopt::optimal_control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument("optimal_control: " + what); }

// An empty bound vector means unbounded; otherwise it must have n entries.
Eigen::VectorXd bound_or_inf(const Eigen::VectorXd& v, Eigen::Index n, double inf, const char* name) {
  if (v.size() == 0) return Eigen::VectorXd::Constant(n, inf);
  if (v.size() != n) fail(std::string(name) + " has " + std::to_string(v.size()) + " entries, expected " + std::to_string(n));
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isnan(v(i))) fail(std::string(name) + "[" + std::to_string(i) + "] is NaN");
  return v;
}

void check_order(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const char* name) {
  for (Eigen::Index i = 0; i < lo.size(); ++i)
    if (lo(i) > hi(i)) fail(std::string(name) + " bounds [" + std::to_string(i) + "]: lower > upper");
}

}  // namespace

Mesh::Mesh(int intervals) {
  if (intervals < 1) fail("a mesh needs at least one interval, got " + std::to_string(intervals));
  fractions.assign(static_cast<std::size_t>(intervals), 1.0 / intervals);
}

Mesh::Mesh(std::vector<double> weights) : fractions(std::move(weights)) {
  if (fractions.empty()) fail("a mesh needs at least one interval");
  double sum = 0.0;
  for (double w : fractions) {
    if (!(w > 0.0) || !std::isfinite(w)) fail("mesh interval weights must be positive and finite");
    sum += w;
  }
  for (double& w : fractions) w /= sum;
}

// Per-node values of the dynamics (and path constraint) at one z.
struct Transcription::NodeData {
  Eigen::MatrixXd f;       // nx x M
  Eigen::MatrixXd A, B;    // nx x (nx M), nx x (nu M): node j in columns [j nx, (j+1) nx)
  Eigen::MatrixXd g;       // ng x M
  Eigen::MatrixXd Gx, Gu;  // ng x (nx M), ng x (nu M)
};

Transcription::Transcription(const ContinuousDynamics& dynamics, Problem problem, Mesh mesh,
                             const PathConstraint* path, Scheme scheme)
    : dynamics_(&dynamics),
      path_(path),
      problem_(std::move(problem)),
      mesh_(std::move(mesh)),
      scheme_(std::move(scheme)),
      nx_(dynamics.nx()),
      nu_(dynamics.nu()),
      ng_(path ? path->ng() : 0),
      p_(scheme_.nodes_per_interval) {
  if (nx_ < 1 || nu_ < 0) fail("dynamics must have nx >= 1 and nu >= 0");
  Problem& P = problem_;
  if (P.initial_state.size() != nx_)
    fail("initial_state has " + std::to_string(P.initial_state.size()) + " entries, expected nx = " + std::to_string(nx_));
  if (!P.initial_state.allFinite()) fail("initial_state must be finite (it is fixed)");
  if (P.final_state.size() == 0) P.final_state = Eigen::VectorXd::Constant(nx_, kNaN);
  if (P.final_state.size() != nx_)
    fail("final_state has " + std::to_string(P.final_state.size()) + " entries, expected nx = " + std::to_string(nx_));
  for (Eigen::Index i = 0; i < nx_; ++i)
    if (std::isinf(P.final_state(i))) fail("final_state[" + std::to_string(i) + "] is infinite (use NaN for free)");
  P.x_lower = bound_or_inf(P.x_lower, nx_, -kInf, "x_lower");
  P.x_upper = bound_or_inf(P.x_upper, nx_, kInf, "x_upper");
  P.u_lower = bound_or_inf(P.u_lower, nu_, -kInf, "u_lower");
  P.u_upper = bound_or_inf(P.u_upper, nu_, kInf, "u_upper");
  check_order(P.x_lower, P.x_upper, "state");
  check_order(P.u_lower, P.u_upper, "control");
  for (Eigen::Index i = 0; i < nx_; ++i) {
    if (P.initial_state(i) < P.x_lower(i) || P.initial_state(i) > P.x_upper(i))
      fail("initial_state[" + std::to_string(i) + "] lies outside the state bounds");
    const double xf = P.final_state(i);
    if (!std::isnan(xf) && (xf < P.x_lower(i) || xf > P.x_upper(i)))
      fail("final_state[" + std::to_string(i) + "] lies outside the state bounds");
  }
  if (P.free_time) {
    FreeTime& ft = *P.free_time;
    // min > 0: the defect rows are scaled by 1/h_k = 1/(tau_k T), which T -> 0 would blow up.
    if (!(ft.min > 0.0) || !(ft.min <= ft.max) || !std::isfinite(ft.max))
      fail("free final time needs finite bounds 0 < min <= max");
    if (std::isnan(ft.guess)) ft.guess = 0.5 * (ft.min + ft.max);
    ft.guess = std::clamp(ft.guess, ft.min, ft.max);
  } else if (!(P.duration > 0.0) || !std::isfinite(P.duration)) {
    fail("duration must be positive and finite");
  }
  for (double w : {P.cost.effort, P.cost.time, P.cost.peak})
    if (!(w >= 0.0) || !std::isfinite(w)) fail("cost weights must be finite and >= 0");

  pattern_ = dynamics.jacobianPattern();
  if (pattern_.rows() != nx_ || pattern_.cols() != nx_ + nu_) fail("jacobianPattern() must be nx x (nx + nu)");
  if (path_) {
    path_lower_.resize(ng_);
    path_upper_.resize(ng_);
    path_->bounds(path_lower_, path_upper_);
    check_order(path_lower_, path_upper_, "path constraint");
  }

  const int M = nodes();
  n_ = M * (nx_ + nu_);
  if (freeTime()) time_index_ = n_++;
  if (P.cost.peak > 0.0 && nu_ > 0) peak_index_ = n_++;
  defect_rows_ = intervals() * static_cast<int>(scheme_.defects.size()) * nx_;
  path_row0_ = defect_rows_;
  peak_row0_ = path_row0_ + M * ng_;
  m_ = peak_row0_ + (hasPeak() ? 2 * nu_ * M : 0);

  // Node time fractions and cost quadrature weights (integral of L = T sum_j c_j L_j).
  node_fraction_.resize(M);
  quad_weight_ = Eigen::VectorXd::Zero(M);
  double t0 = 0.0;
  for (int k = 0; k < intervals(); ++k) {
    const double tau = mesh_.fractions[static_cast<std::size_t>(k)];
    for (int o = 0; o <= p_; ++o) quad_weight_(k * p_ + o) += tau * scheme_.quadrature[static_cast<std::size_t>(o)];
    for (int o = 0; o < p_; ++o) node_fraction_(k * p_ + o) = t0 + tau * o / p_;
    t0 += tau;
  }
  node_fraction_(M - 1) = 1.0;

  const int nnz = assembleJacobian(nullptr, 1.0, nullptr, nullptr, nullptr);
  jac_rows_.resize(static_cast<std::size_t>(nnz));
  jac_cols_.resize(static_cast<std::size_t>(nnz));
  assembleJacobian(nullptr, 1.0, jac_rows_.data(), jac_cols_.data(), nullptr);

  const int nz = nx_ + nu_;
  for (int j = 0; j < M; ++j)
    for (int r = 0; r < nz; ++r)
      for (int c = 0; c <= r; ++c) {
        hes_rows_.push_back(stateIndex(j) + r);
        hes_cols_.push_back(stateIndex(j) + c);
      }
  if (freeTime())
    for (int j = 0; j < M; ++j)
      for (int c = 0; c < nz; ++c) {
        hes_rows_.push_back(time_index_);
        hes_cols_.push_back(stateIndex(j) + c);
      }
}

double Transcription::finalTime(const ConstVectorRef& z) const {
  if (z.size() != n_) fail("decision vector has " + std::to_string(z.size()) + " entries, expected " + std::to_string(n_));
  return freeTime() ? z(time_index_) : problem_.duration;
}

Eigen::VectorXd Transcription::nodeTimes(const ConstVectorRef& z) const { return finalTime(z) * node_fraction_; }

Transcription::NodeData Transcription::evaluateNodes(const ConstVectorRef& z, bool derivatives) const {
  finalTime(z);  // checks the size
  const int M = nodes();
  NodeData d;
  d.f.resize(nx_, M);
  d.g.resize(ng_, M);
  if (derivatives) {
    d.A.resize(nx_, nx_ * M);
    d.B.resize(nx_, nu_ * M);
    d.Gx.resize(ng_, nx_ * M);
    d.Gu.resize(ng_, nu_ * M);
  }
  for (int j = 0; j < M; ++j) {
    const auto x = z.segment(stateIndex(j), nx_);
    const auto u = z.segment(controlIndex(j), nu_);
    if (derivatives) {
      dynamics_->jacobian(x, u, d.f.col(j), d.A.middleCols(j * nx_, nx_), d.B.middleCols(j * nu_, nu_));
      if (path_) path_->jacobian(x, u, d.g.col(j), d.Gx.middleCols(j * nx_, nx_), d.Gu.middleCols(j * nu_, nu_));
    } else {
      dynamics_->eval(x, u, d.f.col(j));
      if (path_) path_->eval(x, u, d.g.col(j));
    }
  }
  return d;
}

void Transcription::variableBounds(VectorRef lower, VectorRef upper) const {
  const Problem& P = problem_;
  for (int j = 0; j < nodes(); ++j) {
    lower.segment(stateIndex(j), nx_) = P.x_lower;
    upper.segment(stateIndex(j), nx_) = P.x_upper;
    lower.segment(controlIndex(j), nu_) = P.u_lower;
    upper.segment(controlIndex(j), nu_) = P.u_upper;
  }
  lower.segment(stateIndex(0), nx_) = P.initial_state;
  upper.segment(stateIndex(0), nx_) = P.initial_state;
  const int last = stateIndex(nodes() - 1);
  for (int i = 0; i < nx_; ++i)
    if (!std::isnan(P.final_state(i))) lower(last + i) = upper(last + i) = P.final_state(i);
  if (freeTime()) {
    lower(time_index_) = P.free_time->min;
    upper(time_index_) = P.free_time->max;
  }
  if (hasPeak()) {
    lower(peak_index_) = 0.0;
    upper(peak_index_) = kInf;
  }
}

void Transcription::constraintBounds(VectorRef lower, VectorRef upper) const {
  lower.head(defect_rows_).setZero();
  upper.head(defect_rows_).setZero();
  for (int j = 0; j < nodes(); ++j) {
    lower.segment(path_row0_ + j * ng_, ng_) = path_lower_;
    upper.segment(path_row0_ + j * ng_, ng_) = path_upper_;
  }
  if (hasPeak())
    for (int r = peak_row0_; r < m_; r += 2) {  // u_i - s <= 0, u_i + s >= 0
      lower(r) = -kInf;
      upper(r) = 0.0;
      lower(r + 1) = 0.0;
      upper(r + 1) = kInf;
    }
}

double Transcription::cost(const ConstVectorRef& z) const {
  const double T = finalTime(z);
  double effort = 0.0;
  for (int j = 0; j < nodes(); ++j) effort += quad_weight_(j) * z.segment(controlIndex(j), nu_).squaredNorm();
  double J = problem_.cost.effort * T * effort + problem_.cost.time * T;
  if (hasPeak()) J += problem_.cost.peak * z(peak_index_);
  if (const TrackingCost* c = trackingCost()) {
    Eigen::VectorXd dx(nx_), du(nu_);
    for (int j = 0; j < nodes(); ++j) {
      dx = z.segment(stateIndex(j), nx_) - c->x_ref.col(j);
      du = z.segment(controlIndex(j), nu_) - c->u_ref.col(j);
      J += T * quad_weight_(j) * (dx.dot(c->Q * dx) + du.dot(c->R * du));
    }
    J += dx.dot(c->Qf * dx);  // dx of the last node
  }
  return J;
}

void Transcription::costGradient(const ConstVectorRef& z, VectorRef grad) const {
  const double T = finalTime(z);
  const double we = problem_.cost.effort;
  grad.setZero();
  double effort = 0.0;
  for (int j = 0; j < nodes(); ++j) {
    const auto u = z.segment(controlIndex(j), nu_);
    grad.segment(controlIndex(j), nu_) = (2.0 * we * T * quad_weight_(j)) * u;
    effort += quad_weight_(j) * u.squaredNorm();
  }
  if (freeTime()) grad(time_index_) = we * effort + problem_.cost.time;
  if (hasPeak()) grad(peak_index_) = problem_.cost.peak;
  if (const TrackingCost* c = trackingCost()) {
    for (int j = 0; j < nodes(); ++j) {
      const double w = 2.0 * T * quad_weight_(j);
      grad.segment(stateIndex(j), nx_).noalias() += w * c->Q * (z.segment(stateIndex(j), nx_) - c->x_ref.col(j));
      grad.segment(controlIndex(j), nu_).noalias() += w * c->R * (z.segment(controlIndex(j), nu_) - c->u_ref.col(j));
    }
    const int last = nodes() - 1;
    grad.segment(stateIndex(last), nx_).noalias() += 2.0 * c->Qf * (z.segment(stateIndex(last), nx_) - c->x_ref.col(last));
  }
}

void Transcription::defects(const ConstVectorRef& z, const NodeData& d, VectorRef g) const {
  const double T = finalTime(z);
  int row = 0;
  for (int k = 0; k < intervals(); ++k) {
    const double h = T * mesh_.fractions[static_cast<std::size_t>(k)];
    for (const auto& stencil : scheme_.defects) {
      auto seg = g.segment(row, nx_);
      seg.setZero();
      for (const DefectTerm& t : stencil) {
        const int j = k * p_ + t.node_offset;
        if (t.a != 0.0) seg += t.a * z.segment(stateIndex(j), nx_);
        if (t.b != 0.0) seg += (t.b * h) * d.f.col(j);
      }
      row += nx_;
    }
  }
}

void Transcription::constraints(const ConstVectorRef& z, VectorRef g) const {
  const NodeData d = evaluateNodes(z, false);
  defects(z, d, g);
  for (int j = 0; j < nodes(); ++j) g.segment(path_row0_ + j * ng_, ng_) = d.g.col(j);
  if (hasPeak()) {
    const double s = z(peak_index_);
    for (int j = 0; j < nodes(); ++j)
      for (int i = 0; i < nu_; ++i) {
        const int r = peak_row0_ + 2 * (j * nu_ + i);
        g(r) = z(controlIndex(j) + i) - s;
        g(r + 1) = z(controlIndex(j) + i) + s;
      }
  }
}

// Walks the Jacobian's non-zeros in one fixed order: records the structure (rows, cols), the
// values (from d at final time T), or only counts them (all null). Returns the count.
int Transcription::assembleJacobian(const NodeData* d, double T, int* rows, int* cols, double* values) const {
  int e = 0;
  auto put = [&](int r, int c, double v) {
    if (rows) {
      rows[e] = r;
      cols[e] = c;
    }
    if (values) values[e] = v;
    ++e;
  };
  const auto patA = pattern_.leftCols(nx_);
  const auto patB = pattern_.rightCols(nu_);
  int row = 0;
  for (int k = 0; k < intervals(); ++k) {
    const double tau = mesh_.fractions[static_cast<std::size_t>(k)];
    const double h = T * tau;
    for (const auto& stencil : scheme_.defects) {
      for (const DefectTerm& t : stencil) {
        const int j = k * p_ + t.node_offset;
        for (int i = 0; i < nx_; ++i) {
          for (int c = 0; c < nx_; ++c)
            if ((t.a != 0.0 && i == c) || (t.b != 0.0 && patA(i, c)))
              put(row + i, stateIndex(j) + c,
                  d ? (i == c ? t.a : 0.0) + t.b * h * d->A(i, j * nx_ + c) : 0.0);
          if (t.b != 0.0)
            for (int c = 0; c < nu_; ++c)
              if (patB(i, c)) put(row + i, controlIndex(j) + c, d ? t.b * h * d->B(i, j * nu_ + c) : 0.0);
        }
      }
      if (freeTime())
        for (int i = 0; i < nx_; ++i) {
          double v = 0.0;
          if (d)
            for (const DefectTerm& t : stencil) v += t.b * tau * d->f(i, k * p_ + t.node_offset);
          put(row + i, time_index_, v);
        }
      row += nx_;
    }
  }
  for (int j = 0; j < nodes(); ++j)
    for (int i = 0; i < ng_; ++i) {
      const int r = path_row0_ + j * ng_ + i;
      for (int c = 0; c < nx_; ++c) put(r, stateIndex(j) + c, d ? d->Gx(i, j * nx_ + c) : 0.0);
      for (int c = 0; c < nu_; ++c) put(r, controlIndex(j) + c, d ? d->Gu(i, j * nu_ + c) : 0.0);
    }
  if (hasPeak())
    for (int j = 0; j < nodes(); ++j)
      for (int i = 0; i < nu_; ++i) {
        const int r = peak_row0_ + 2 * (j * nu_ + i);
        put(r, controlIndex(j) + i, 1.0);
        put(r, peak_index_, -1.0);
        put(r + 1, controlIndex(j) + i, 1.0);
        put(r + 1, peak_index_, 1.0);
      }
  return e;
}

void Transcription::jacobianValues(const ConstVectorRef& z, VectorRef values) const {
  const NodeData d = evaluateNodes(z, true);
  assembleJacobian(&d, finalTime(z), nullptr, nullptr, values.data());
}

void Transcription::hessianValues(const ConstVectorRef& z, double obj_factor, const ConstVectorRef& lambda,
                                   VectorRef values, bool constraint_curvature) const {
  const int M = nodes(), nz = nx_ + nu_;
  const double T = finalTime(z);
  if (lambda.size() != m_) fail("lambda has " + std::to_string(lambda.size()) + " entries, expected " + std::to_string(m_));
  const double we = problem_.cost.effort;
  // mu_j = sum over the defect terms at node j of b tau_k lambda_(defect): the defects contribute
  // T mu_j' f(x_j, u_j) to the Lagrangian.
  Eigen::MatrixXd mu = Eigen::MatrixXd::Zero(nx_, M);
  int row = 0;
  for (int k = 0; k < intervals(); ++k) {
    const double tau = mesh_.fractions[static_cast<std::size_t>(k)];
    for (const auto& stencil : scheme_.defects) {
      for (const DefectTerm& t : stencil)
        if (t.b != 0.0) mu.col(k * p_ + t.node_offset) += (t.b * tau) * lambda.segment(row, nx_);
      row += nx_;
    }
  }
  Eigen::MatrixXd H(nz, nz), Hg(nz, nz);
  int e = 0;
  for (int j = 0; j < M; ++j) {
    const auto x = z.segment(stateIndex(j), nx_);
    const auto u = z.segment(controlIndex(j), nu_);
    if (constraint_curvature) {
      dynamics_->hessian(x, u, mu.col(j), H);
      H *= T;
    } else {
      H.setZero();
    }
    if (path_ && constraint_curvature) {
      path_->hessian(x, u, lambda.segment(path_row0_ + j * ng_, ng_), Hg);
      H += Hg;
    }
    H.diagonal().tail(nu_).array() += obj_factor * 2.0 * we * T * quad_weight_(j);
    if (const TrackingCost* c = trackingCost()) {
      H.topLeftCorner(nx_, nx_) += (obj_factor * 2.0 * T * quad_weight_(j)) * c->Q;
      H.bottomRightCorner(nu_, nu_) += (obj_factor * 2.0 * T * quad_weight_(j)) * c->R;
      if (j == M - 1) H.topLeftCorner(nx_, nx_) += (obj_factor * 2.0) * c->Qf;
    }
    for (int r = 0; r < nz; ++r)
      for (int c = 0; c <= r; ++c) values(e++) = H(r, c);
  }
  if (freeTime()) {
    const NodeData d = evaluateNodes(z, true);
    for (int j = 0; j < M; ++j) {
      Eigen::RowVectorXd r(nz);
      r.head(nx_) = mu.col(j).transpose() * d.A.middleCols(j * nx_, nx_);
      r.tail(nu_) = mu.col(j).transpose() * d.B.middleCols(j * nu_, nu_) +
                    (obj_factor * 2.0 * we * quad_weight_(j)) * z.segment(controlIndex(j), nu_).transpose();
      for (int c = 0; c < nz; ++c) values(e++) = r(c);
    }
  }
}

void Transcription::setInitialState(const ConstVectorRef& x0) {
  if (x0.size() != nx_) fail("setInitialState: x0 has " + std::to_string(x0.size()) + " entries, expected nx = " + std::to_string(nx_));
  if (!x0.allFinite()) fail("setInitialState: x0 must be finite");
  problem_.initial_state = x0;
}

void Transcription::setTrackingCost(TrackingCost cost) {
  if (freeTime()) fail("a tracking cost needs a fixed final time (its references are given at the node times)");
  const auto check = [](const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols, const char* name) {
    if (m.rows() != rows || m.cols() != cols)
      fail(std::string("tracking cost: ") + name + " is " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
           ", expected " + std::to_string(rows) + " x " + std::to_string(cols));
    if (!m.allFinite()) fail(std::string("tracking cost: ") + name + " must be finite");
  };
  check(cost.Q, nx_, nx_, "Q");
  check(cost.R, nu_, nu_, "R");
  check(cost.Qf, nx_, nx_, "Qf");
  check(cost.x_ref, nx_, nodes(), "x_ref");
  check(cost.u_ref, nu_, nodes(), "u_ref");
  tracking_ = std::move(cost);
}

void Transcription::setTrackingReference(const Eigen::Ref<const Eigen::MatrixXd>& x_ref,
                                         const Eigen::Ref<const Eigen::MatrixXd>& u_ref) {
  if (!trackingCost()) fail("setTrackingReference: set a tracking cost first (setTrackingCost)");
  if (x_ref.rows() != nx_ || x_ref.cols() != nodes() || u_ref.rows() != nu_ || u_ref.cols() != nodes())
    fail("setTrackingReference: x_ref must be nx x nodes and u_ref nu x nodes");
  tracking_.x_ref = x_ref;
  tracking_.u_ref = u_ref;
}

void Transcription::setTerminalWeight(const Eigen::Ref<const Eigen::MatrixXd>& Qf) {
  if (!trackingCost()) fail("setTerminalWeight: set a tracking cost first (setTrackingCost)");
  if (Qf.rows() != nx_ || Qf.cols() != nx_ || !Qf.allFinite()) fail("setTerminalWeight: Qf must be a finite nx x nx matrix");
  tracking_.Qf = Qf;
}

bool Transcription::hessianIsExact() const {
  return dynamics_->hessianIsExact() && (path_ == nullptr || path_->hessianIsExact());
}

double Transcription::maxDefect(const ConstVectorRef& z) const {
  Eigen::VectorXd g(m_);
  constraints(z, g);
  return g.head(defect_rows_).cwiseAbs().maxCoeff();
}

double Transcription::maxScaledDefect(const ConstVectorRef& z) const {
  Eigen::VectorXd g(m_);
  constraints(z, g);
  const Eigen::VectorXd s = constraintScaling(z);
  return g.head(defect_rows_).cwiseProduct(s.head(defect_rows_)).cwiseAbs().maxCoeff();
}

Eigen::VectorXd Transcription::constraintScaling(const ConstVectorRef& z) const {
  const double T = finalTime(z);
  Eigen::VectorXd s = Eigen::VectorXd::Ones(m_);
  const int rows_per_interval = static_cast<int>(scheme_.defects.size()) * nx_;
  for (int k = 0; k < intervals(); ++k)
    s.segment(k * rows_per_interval, rows_per_interval).setConstant(1.0 / (T * mesh_.fractions[static_cast<std::size_t>(k)]));
  return s;
}

Eigen::VectorXd Transcription::initialGuess() const {
  const Problem& P = problem_;
  Eigen::VectorXd xT = P.final_state;
  for (int i = 0; i < nx_; ++i)
    if (std::isnan(xT(i))) xT(i) = P.initial_state(i);
  Eigen::MatrixXd x(nx_, nodes());
  for (int j = 0; j < nodes(); ++j) x.col(j) = P.initial_state + node_fraction_(j) * (xT - P.initial_state);
  Trajectory guess;
  guess.t = (freeTime() ? P.free_time->guess : P.duration) * node_fraction_;
  guess.x = x;
  guess.u = Eigen::MatrixXd::Zero(nu_, nodes());
  return initialGuess(guess);
}

Eigen::VectorXd Transcription::initialGuess(const Trajectory& guess) const {
  const Eigen::Index K = guess.t.size();
  if (K < 1 || guess.x.rows() != nx_ || guess.u.rows() != nu_ || guess.x.cols() != K || guess.u.cols() != K)
    fail("initial guess: need t (K), x (nx x K) and u (nu x K) with K >= 1");
  for (Eigen::Index i = 1; i < K; ++i)
    if (!(guess.t(i) >= guess.t(i - 1))) fail("initial guess: times must not decrease");
  const Problem& P = problem_;
  Eigen::VectorXd lower(n_), upper(n_);
  variableBounds(lower, upper);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(n_);
  const double T = freeTime() ? std::clamp(guess.t(K - 1), std::max(P.free_time->min, 1e-12), P.free_time->max)
                               : P.duration;
  if (freeTime()) z(time_index_) = T;
  double peak = 0.0;
  for (int j = 0; j < nodes(); ++j) {
    const double t = T * node_fraction_(j);
    const Eigen::Index hi = std::upper_bound(guess.t.data(), guess.t.data() + K, t) - guess.t.data();
    Eigen::VectorXd x, u;
    if (hi == 0 || hi == K) {
      x = guess.x.col(hi == 0 ? 0 : K - 1);
      u = guess.u.col(hi == 0 ? 0 : K - 1);
    } else {
      const double w = (t - guess.t(hi - 1)) / (guess.t(hi) - guess.t(hi - 1));
      x = (1.0 - w) * guess.x.col(hi - 1) + w * guess.x.col(hi);
      u = (1.0 - w) * guess.u.col(hi - 1) + w * guess.u.col(hi);
    }
    z.segment(stateIndex(j), nx_) = x;
    z.segment(controlIndex(j), nu_) = u;
    if (nu_ > 0) peak = std::max(peak, u.cwiseAbs().maxCoeff());
  }
  if (hasPeak()) z(peak_index_) = peak;
  return z.cwiseMax(lower).cwiseMin(upper);  // fixed entries take their values
}

Trajectory Transcription::trajectory(const ConstVectorRef& z) const {
  Trajectory tr;
  tr.t = nodeTimes(z);
  tr.x.resize(nx_, nodes());
  tr.u.resize(nu_, nodes());
  tr.node.resize(static_cast<std::size_t>(nodes()));
  for (int j = 0; j < nodes(); ++j) {
    tr.x.col(j) = z.segment(stateIndex(j), nx_);
    tr.u.col(j) = z.segment(controlIndex(j), nu_);
    tr.node[static_cast<std::size_t>(j)] = j % p_ == 0 ? 0 : 1;
  }
  return tr;
}

// ---- the two schemes ----

TrapezoidalCollocation::TrapezoidalCollocation(const ContinuousDynamics& dynamics, Problem problem, Mesh mesh,
                                               const PathConstraint* path)
    : Transcription(dynamics, std::move(problem), std::move(mesh), path,
                    Scheme{1, {{{0, -1.0, -0.5}, {1, 1.0, -0.5}}}, {0.5, 0.5}}) {}

void TrapezoidalCollocation::control(const ConstVectorRef& z, int interval, double sigma, VectorRef u) const {
  u = (1.0 - sigma) * z.segment(controlIndex(interval), nu()) + sigma * z.segment(controlIndex(interval + 1), nu());
}

HermiteSimpsonCollocation::HermiteSimpsonCollocation(const ContinuousDynamics& dynamics, Problem problem,
                                                     Mesh mesh, const PathConstraint* path)
    : Transcription(dynamics, std::move(problem), std::move(mesh), path,
                    Scheme{2,
                           {// Hermite (midpoint): x_m - (x_k + x_k+1)/2 - h/8 (f_k - f_k+1)
                            {{1, 1.0, 0.0}, {0, -0.5, -1.0 / 8.0}, {2, -0.5, 1.0 / 8.0}},
                            // Simpson: x_k+1 - x_k - h/6 (f_k + 4 f_m + f_k+1)
                            {{0, -1.0, -1.0 / 6.0}, {1, 0.0, -4.0 / 6.0}, {2, 1.0, -1.0 / 6.0}}},
                           {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0}}) {}

void HermiteSimpsonCollocation::control(const ConstVectorRef& z, int interval, double sigma, VectorRef u) const {
  // Lagrange basis on sigma = 0, 1/2, 1.
  const double l0 = 2.0 * (sigma - 0.5) * (sigma - 1.0);
  const double lm = -4.0 * sigma * (sigma - 1.0);
  const double l1 = 2.0 * sigma * (sigma - 0.5);
  const int k = knotNode(interval);
  u = l0 * z.segment(controlIndex(k), nu()) + lm * z.segment(controlIndex(k + 1), nu()) +
      l1 * z.segment(controlIndex(k + 2), nu());
}

std::string_view Transcription::methodName(Method method) {
  return method == Method::Trapezoidal ? "trapezoidal" : "hermite-simpson";
}

Transcription::Method Transcription::methodFromName(std::string_view name) {
  if (name == "trapezoidal") return Method::Trapezoidal;
  if (name == "hermite-simpson") return Method::HermiteSimpson;
  throw std::invalid_argument("unknown transcription method \"" + std::string(name) +
                              "\": expected \"trapezoidal\" or \"hermite-simpson\"");
}

std::unique_ptr<Transcription> makeTranscription(Transcription::Method method, const ContinuousDynamics& dynamics,
                                                 Problem problem, Mesh mesh, const PathConstraint* path) {
  if (method == Transcription::Method::Trapezoidal)
    return std::make_unique<TrapezoidalCollocation>(dynamics, std::move(problem), std::move(mesh), path);
  return std::make_unique<HermiteSimpsonCollocation>(dynamics, std::move(problem), std::move(mesh), path);
}

}  // namespace armopt::optimal_control
