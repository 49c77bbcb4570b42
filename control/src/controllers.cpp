// The controllers of controller.hpp. Every control() works in preallocated vectors only.
#include "armopt/control/controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace armopt::control {

ReferenceController::ReferenceController(std::shared_ptr<const TrackingReference> reference)
    : reference_(std::move(reference)) {
  if (!reference_) throw std::invalid_argument("controller: needs a reference");
  dx_.resize(reference_->nx());
}

int ReferenceController::referenceAt(double t, const double*& x_ref, const double*& u_ff) const {
  const TrackingReference& r = *reference_;
  const int k = r.tickIndex(t);
  if (k >= r.ticks()) {
    x_ref = r.finalState().data();
    u_ff = r.holdTorque().data();
    return r.ticks();
  }
  x_ref = r.states().col(k).data();
  u_ff = r.feedForward().col(k).data();
  return k;
}

namespace {
using ConstMap = Eigen::Map<const Eigen::VectorXd>;
void requireSize(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<Eigen::VectorXd>& u, int nx, int nu,
                 const char* who) {
  if (x.size() != nx || u.size() != nu)
    throw std::invalid_argument(std::string(who) + ": x needs " + std::to_string(nx) + " entries and u " +
                                std::to_string(nu));
}
}  // namespace

void OpenLoopController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
  requireSize(x, u, nx(), nu(), "OpenLoopController");
  reference_->control(t, u);
}

LqrController::LqrController(std::shared_ptr<const TrackingReference> reference, Eigen::MatrixXd K)
    : ReferenceController(std::move(reference)), K_(std::move(K)) {
  if (K_.rows() != nu() || K_.cols() != nx())
    throw std::invalid_argument("LqrController: K must be " + std::to_string(nu()) + " x " + std::to_string(nx()));
}

void LqrController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
  requireSize(x, u, nx(), nu(), "LqrController");
  const double *x_ref, *u_ff;
  referenceAt(t, x_ref, u_ff);
  dx_ = x - ConstMap(x_ref, nx());
  u = ConstMap(u_ff, nu());
  u.noalias() -= K_ * dx_;
}

LqrController makeLqrController(std::shared_ptr<const TrackingReference> reference, const Eigen::MatrixXd& Q,
                                const Eigen::MatrixXd& R) {
  if (!reference || !reference->model())
    throw std::invalid_argument("makeLqrController: needs an arm reference (armReference) for the final state's LQR");
  const int n = reference->model()->nq();
  EquilibriumLqrOptions o;
  o.u_equilibrium = reference->holdTorque();
  const EquilibriumLqr hold = discreteTimeLinearQuadraticRegulator(
      *reference->model(), reference->finalState(), reference->period(), Q.size() ? Q : defaultTrackingQ(n),
      R.size() ? R : defaultTrackingR(n), o);
  return LqrController(std::move(reference), hold.K);
}

TvlqrController::TvlqrController(std::shared_ptr<const TrackingReference> reference, std::shared_ptr<const Tvlqr> gains)
    : ReferenceController(std::move(reference)), gains_(std::move(gains)) {
  if (!gains_) throw std::invalid_argument("TvlqrController: needs gains");
  if (gains_->ticks() != reference_->ticks() || std::abs(gains_->period - reference_->period()) > 1e-15 ||
      gains_->x_ref.rows() != nx() || gains_->u_ff.rows() != nu())
    throw std::invalid_argument("TvlqrController: the gains were designed along another reference (ticks, period or "
                                "sizes differ): design them with designTvlqr(reference)");
  if (gains_->hold.K.rows() != nu() || gains_->hold.K.cols() != nx())
    throw std::invalid_argument("TvlqrController: the gains have no hold (design them with the arm's designTvlqr)");
}

void TvlqrController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
  requireSize(x, u, nx(), nu(), "TvlqrController");
  const double *x_ref, *u_ff;
  const int k = referenceAt(t, x_ref, u_ff);
  const Eigen::MatrixXd& K = k < gains_->ticks() ? gains_->K[static_cast<std::size_t>(k)] : gains_->hold.K;
  dx_ = x - ConstMap(x_ref, nx());
  u = ConstMap(u_ff, nu());
  u.noalias() -= K * dx_;
}

JointPdController::JointPdController(std::shared_ptr<const TrackingReference> reference, Eigen::VectorXd kp,
                                     Eigen::VectorXd kd)
    : ReferenceController(std::move(reference)), kp_(std::move(kp)), kd_(std::move(kd)) {
  const int n = nu();
  if (kp_.size() != n || kd_.size() != n || nx() != 2 * n)
    throw std::invalid_argument("JointPdController: kp and kd need one entry per joint (" + std::to_string(n) + ")");
  if ((kp_.array() < 0).any() || (kd_.array() < 0).any() || !kp_.allFinite() || !kd_.allFinite())
    throw std::invalid_argument("JointPdController: kp and kd must be finite and >= 0");
}

void JointPdController::control(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
  requireSize(x, u, nx(), nu(), "JointPdController");
  const double *x_ref, *u_ff;
  referenceAt(t, x_ref, u_ff);
  const int n = nu();
  dx_ = ConstMap(x_ref, nx()) - x;
  u = ConstMap(u_ff, n) + kp_.cwiseProduct(dx_.head(n)) + kd_.cwiseProduct(dx_.tail(n));
}

CallbackController::CallbackController(Function f, double period, int nx, int nu)
    : f_(std::move(f)), period_(period), nx_(nx), nu_(nu) {
  if (!f_) throw std::invalid_argument("CallbackController: needs a function");
  if (!(period > 0.0) || !std::isfinite(period))
    throw std::invalid_argument("CallbackController: the period must be positive and finite (s)");
  if (nx < 1 || nu < 1) throw std::invalid_argument("CallbackController: nx and nu must be positive");
}

std::unique_ptr<TvlqrController> makeTvlqrController(std::shared_ptr<const TrackingReference> reference,
                                                     const TvlqrOptions& options) {
  if (!reference) throw std::invalid_argument("makeTvlqrController: needs a reference");
  auto gains = std::make_shared<const Tvlqr>(designTvlqr(*reference, options));
  return std::make_unique<TvlqrController>(std::move(reference), std::move(gains));
}

}  // namespace armopt::control
