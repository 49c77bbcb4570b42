// The Kalman filter of kalman.hpp: the gains (time-varying and steady state), and the
// estimating controller's per-tick predict and correct.
#include "armopt/control/kalman.hpp"

#include "armopt/arm_optimal_control/arm_dynamics.hpp"

#include <Eigen/Cholesky>

#include <cmath>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace {

// M = P C' (C P C' + V)^-1 and the Joseph-form update of P (symmetric and positive semi-definite
// by construction, also for a gain rounded away from the optimum).
void correctCovariance(const Eigen::MatrixXd& P_prior, const Eigen::Ref<const Eigen::MatrixXd>& C,
                       const Eigen::Ref<const Eigen::MatrixXd>& V, Eigen::MatrixXd& M, Eigen::MatrixXd& P) {
  const Eigen::MatrixXd PCt = P_prior * C.transpose();
  const Eigen::MatrixXd S = C * PCt + V;
  M = S.llt().solve(PCt.transpose()).transpose();
  const Eigen::Index nx = P_prior.rows();
  const Eigen::MatrixXd IMC = Eigen::MatrixXd::Identity(nx, nx) - M * C;
  const Eigen::MatrixXd J = IMC * P_prior * IMC.transpose() + M * V * M.transpose();
  P = 0.5 * (J + J.transpose());
}

void requireSquare(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::Index n, const std::string& what,
                   const std::string& who) {
  if (M.rows() != n || M.cols() != n)
    throw std::invalid_argument(who + ": " + what + " must be " + std::to_string(n) + " x " + std::to_string(n));
}

void requirePositive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string("KalmanOptions: ") + name + " must be positive and finite (got " +
                                std::to_string(v) + ")");
}

Eigen::MatrixXd processCovariance(const Eigen::Ref<const Eigen::MatrixXd>& B, const KalmanOptions& o) {
  const Eigen::Index nx = B.rows(), n = nx / 2;
  Eigen::VectorXd state(nx);
  state << Eigen::VectorXd::Constant(n, o.sigma_process_q * o.sigma_process_q),
      Eigen::VectorXd::Constant(nx - n, o.sigma_process_qd * o.sigma_process_qd);
  Eigen::MatrixXd W = o.sigma_u * o.sigma_u * B * B.transpose();
  W.diagonal() += state;
  return 0.5 * (W + W.transpose());
}

}  // namespace

KalmanGains timeVaryingKalmanFilter(const std::vector<Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                                    const std::vector<Eigen::MatrixXd>& W, const Eigen::Ref<const Eigen::MatrixXd>& V,
                                    const Eigen::Ref<const Eigen::MatrixXd>& P0) {
  const std::string who = "timeVaryingKalmanFilter";
  const Eigen::Index nx = C.cols(), ny = C.rows();
  requireSquare(P0, nx, "P0", who);
  requireSquare(V, ny, "V (one row per measurement, as C)", who);
  if (A.size() != W.size()) throw std::invalid_argument(who + ": one W_k per A_k");
  for (std::size_t k = 0; k < A.size(); ++k) {
    requireSquare(A[k], nx, "A_" + std::to_string(k) + " (C gives the state size)", who);
    requireSquare(W[k], nx, "W_" + std::to_string(k), who);
  }
  if (Eigen::LLT<Eigen::MatrixXd>(V).info() != Eigen::Success)
    throw std::invalid_argument(who + ": V must be positive definite (every measurement is noisy)");
  const std::size_t N = A.size();
  KalmanGains g;
  g.M.resize(N + 1);
  g.P_prior.resize(N + 1);
  g.P.resize(N + 1);
  g.P_prior[0] = 0.5 * (P0 + P0.transpose());
  for (std::size_t k = 0;; ++k) {
    correctCovariance(g.P_prior[k], C, V, g.M[k], g.P[k]);
    if (k == N) break;
    const Eigen::MatrixXd next = A[k] * g.P[k] * A[k].transpose() + W[k];
    g.P_prior[k + 1] = 0.5 * (next + next.transpose());
  }
  return g;
}

SteadyStateKalman discreteKalmanFilter(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                       const Eigen::Ref<const Eigen::MatrixXd>& C,
                                       const Eigen::Ref<const Eigen::MatrixXd>& W,
                                       const Eigen::Ref<const Eigen::MatrixXd>& V, const DareOptions& options) {
  const std::string who = "discreteKalmanFilter";
  requireSquare(A, C.cols(), "A (C gives the state size)", who);
  requireSquare(W, C.cols(), "W", who);
  requireSquare(V, C.rows(), "V (one row per measurement, as C)", who);
  // The filter's Riccati equation is the regulator's for the dual pair (A', C'): (A, C) must be
  // detectable and (A, W) stabilizable, which the solver's PBH checks refuse by name.
  SteadyStateKalman f;
  const RiccatiSolution dual = discreteAlgebraicRiccatiEquation(A.transpose(), C.transpose(), W, V, options);
  f.P = dual.S;
  f.riccati_residual = dual.relative_residual;
  correctCovariance(f.P, C, V, f.M, f.Z);
  f.L = A * f.M;
  f.estimator_eigenvalues = sortedEigenvalues(A - f.L * C);
  return f;
}

const Eigen::MatrixXd& ReferenceKalman::gain(int k) const {
  return k <= ticks() ? along.M[static_cast<std::size_t>(k)] : hold.M;
}

ReferenceKalman designReferenceKalman(const Tvlqr& gains, const Eigen::Ref<const Eigen::MatrixXd>& A_hold,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B_hold, const KalmanOptions& o) {
  requirePositive(o.sigma_q, "sigma_q (the filter's angle noise, rad)");
  requirePositive(o.sigma_u, "sigma_u (the filter's torque noise, N m)");
  requirePositive(o.sigma_process_q, "sigma_process_q (rad)");
  requirePositive(o.sigma_process_qd, "sigma_process_qd (rad/s)");
  requirePositive(o.initial_sigma_q, "initial_sigma_q (rad)");
  requirePositive(o.initial_sigma_qd, "initial_sigma_qd (rad/s)");
  o.prediction.validate();
  const Eigen::Index nx = gains.x_ref.rows(), nu = gains.u_ff.rows(), n = nx / 2;
  if (nx != 2 * nu || gains.x_ref.cols() < 1)
    throw std::invalid_argument("designReferenceKalman: the gains must be an arm's (2n states, n torques) along a reference");
  if (A_hold.rows() != nx || A_hold.cols() != nx || B_hold.rows() != nx || B_hold.cols() != nu)
    throw std::invalid_argument("designReferenceKalman: the hold's A must be " + std::to_string(nx) + " x " +
                                std::to_string(nx) + " and B " + std::to_string(nx) + " x " + std::to_string(nu));
  ReferenceKalman f;
  f.period = gains.period;
  f.options = o;
  f.C = Eigen::MatrixXd::Zero(n, nx);
  f.C.leftCols(n).setIdentity();
  f.x0 = gains.x_ref.col(0);
  f.W.reserve(gains.B.size());
  for (const Eigen::MatrixXd& B : gains.B) f.W.push_back(processCovariance(B, o));
  f.W_hold = processCovariance(B_hold, o);
  const Eigen::MatrixXd V = o.sigma_q * o.sigma_q * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd p0(nx);
  p0 << Eigen::VectorXd::Constant(n, o.initial_sigma_q * o.initial_sigma_q),
      Eigen::VectorXd::Constant(nx - n, o.initial_sigma_qd * o.initial_sigma_qd);
  f.along = timeVaryingKalmanFilter(gains.A, f.C, f.W, V, p0.asDiagonal().toDenseMatrix());
  f.hold = discreteKalmanFilter(A_hold, f.C, f.W_hold, V, o.dare);
  return f;
}

ReferenceKalman designReferenceKalman(const Tvlqr& gains, const KalmanOptions& options) {
  if (gains.hold.A_d.size() == 0)
    throw std::invalid_argument(
        "designReferenceKalman: the gains have no hold (design them with the arm's designTvlqr, or give the hold's "
        "A and B)");
  return designReferenceKalman(gains, gains.hold.A_d, gains.hold.B_d, options);
}

KalmanController::KalmanController(std::shared_ptr<const TrackingReference> reference,
                                   std::shared_ptr<const ReferenceKalman> filter, std::unique_ptr<Controller> inner,
                                   int delay, PredictionModelFactory model)
    : reference_(std::move(reference)),
      filter_(std::move(filter)),
      inner_(std::move(inner)),
      delay_(delay),
      factory_(std::move(model)) {
  const std::string who = "KalmanController: ";
  if (!reference_ || !filter_ || !inner_) throw std::invalid_argument(who + "needs a reference, a filter and a controller");
  if (inner_->period() <= 0.0)
    throw std::invalid_argument(who + "the " + inner_->name() +
                                " controller is continuous and measures nothing: an estimate needs a sampled controller");
  const int nx = reference_->nx(), n = reference_->nu();
  if (inner_->nx() != nx || inner_->nu() != n || filter_->C.cols() != nx || filter_->C.rows() != n)
    throw std::invalid_argument(who + "the reference, the filter and the controller must be for the same arm");
  if (std::abs(filter_->period - reference_->period()) > 1e-12 * reference_->period() ||
      filter_->ticks() != reference_->ticks())
    throw std::invalid_argument(who + "the filter was designed along another reference (period or ticks differ)");
  if (delay_ < 0) throw std::invalid_argument(who + "delay must be >= 0 (whole periods)");
  if (!factory_) {
    std::shared_ptr<const dynamics::Model> planning = reference_->model();
    if (!planning)
      throw std::invalid_argument(who + "the reference has no arm model: give the prediction model's factory");
    factory_ = [planning] {
      // The model is kept alive by the lambda, which every clone copies.
      return std::unique_ptr<optimal_control::ContinuousDynamics>(
          std::make_unique<arm_optimal_control::ArmDynamics>(*planning));
    };
  }
  model_ = factory_();
  if (!model_ || model_->nx() != nx || model_->nu() != n)
    throw std::invalid_argument(who + "the prediction model must have the reference's sizes");
  map_ = predictionMap();
  x_hat_ = filter_->x0;
  x_prior_.resize(nx);
  innovation_.resize(n);
  applied_.resize(n);
  lo_ = reference_->uLower();
  hi_ = reference_->uUpper();
  pending_ = Eigen::MatrixXd::Zero(n, delay_ + 1);
}

KalmanController::KalmanController(const KalmanController& o)
    : Controller(o),
      reference_(o.reference_),
      filter_(o.filter_),
      inner_(o.inner_->clone()),
      delay_(o.delay_),
      factory_(o.factory_),
      model_(o.factory_()),
      last_k_(o.last_k_),
      x_hat_(o.x_hat_),
      x_prior_(o.x_prior_),
      innovation_(o.innovation_),
      applied_(o.applied_),
      lo_(o.lo_),
      hi_(o.hi_),
      pending_(o.pending_) {
  map_ = predictionMap();
}

std::unique_ptr<PeriodMap> KalmanController::predictionMap() const {
  PeriodMapOptions po;
  po.integrator = filter_->options.prediction;
  return std::make_unique<PeriodMap>(*model_, po);
}

KalmanController::~KalmanController() = default;

void KalmanController::reset() {
  inner_->reset();
  last_k_ = -1;
  x_hat_ = filter_->x0;
  pending_.setZero();
}

void KalmanController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> u) {
  const int n = reference_->nu(), nx = reference_->nx();
  if (y.size() != nx || u.size() != n)
    throw std::invalid_argument("KalmanController: y needs " + std::to_string(nx) + " entries (the angles first) and u " +
                                std::to_string(n));
  const int k = reference_->tickIndex(t);
  if (last_k_ < 0) {
    if (k != 0)
      throw std::invalid_argument("KalmanController: the first tick after reset() must be t = 0 (got tick " +
                                  std::to_string(k) + ")");
    x_prior_ = filter_->x0;
  } else {
    if (k != last_k_ + 1)
      throw std::invalid_argument("KalmanController: ticks must come in order, one call each (tick " +
                                  std::to_string(k) + " after " + std::to_string(last_k_) + "): call reset() first");
    map_->map(x_hat_, applied_, filter_->period, x_prior_);
  }
  innovation_ = y.head(n) - x_prior_.head(n);
  x_hat_ = x_prior_;
  x_hat_.noalias() += filter_->gain(k) * innovation_;
  last_k_ = k;
  inner_->control(t, x_hat_, u);
  // The torque the plant receives over this period (closed_loop.hpp): the command of tick k - K
  // clamped, or the feed-forward while the first command is on its way.
  pending_.col(k % (delay_ + 1)) = u;
  if (k < delay_ && k < reference_->ticks()) {
    applied_ = reference_->feedForward().col(k);
  } else if (k < delay_) {
    applied_ = reference_->holdTorque();
  } else {
    applied_ = pending_.col((k - delay_) % (delay_ + 1));
  }
  applied_ = applied_.cwiseMax(lo_).cwiseMin(hi_);
}

std::unique_ptr<KalmanController> makeKalmanController(std::shared_ptr<const TrackingReference> reference,
                                                       const Tvlqr& gains, std::unique_ptr<Controller> inner,
                                                       int delay, const KalmanOptions& options) {
  auto filter = std::make_shared<const ReferenceKalman>(designReferenceKalman(gains, options));
  return std::make_unique<KalmanController>(std::move(reference), std::move(filter), std::move(inner), delay);
}

}  // namespace armopt::control
