// The tracking reference: ticks, states by interpolateSolution, period means of the control.
#include "armopt/control/reference.hpp"

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/optimal_control/mesh_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace oc = optimal_control;
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::VectorXd boundOr(const Eigen::VectorXd& v, int n, double fill) {
  return v.size() == 0 ? Eigen::VectorXd::Constant(n, fill) : v;
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

TrackingReference::TrackingReference(std::shared_ptr<const oc::ContinuousDynamics> dynamics,
                                     std::shared_ptr<const oc::Transcription> transcription, Eigen::VectorXd z,
                                     Eigen::VectorXd u_hold, const ReferenceOptions& options)
    : dynamics_(std::move(dynamics)), tr_(std::move(transcription)), z_(std::move(z)), u_hold_(std::move(u_hold)) {
  const std::string who = "TrackingReference: ";
  if (!dynamics_ || !tr_) throw std::invalid_argument(who + "needs a dynamics and a transcription");
  if (&tr_->dynamics() != dynamics_.get())
    throw std::invalid_argument(who + "the transcription must be built on the dynamics passed with it");
  if (!(options.rate > 0.0) || !std::isfinite(options.rate))
    throw std::invalid_argument(who + "the rate must be positive and finite (Hz), got " + num(options.rate));
  nx_ = tr_->nx();
  nu_ = tr_->nu();
  if (z_.size() != tr_->numVariables())
    throw std::invalid_argument(who + "the solution has " + std::to_string(z_.size()) +
                                " entries, its transcription " + std::to_string(tr_->numVariables()));
  if (u_hold_.size() != nu_)
    throw std::invalid_argument(who + "u_hold needs " + std::to_string(nu_) + " entries");
  h_ = 1.0 / options.rate;
  T_ = tr_->finalTime(z_);
  const Eigen::VectorXd nodes = tr_->nodeTimes(z_);
  const int K = tr_->intervals();
  knots_.resize(static_cast<std::size_t>(K) + 1);
  for (int k = 0; k <= K; ++k) knots_[static_cast<std::size_t>(k)] = nodes(tr_->knotNode(k));
  x_final_ = z_.segment(tr_->stateIndex(tr_->knotNode(K)), nx_);
  u_lower_ = boundOr(tr_->problem().u_lower, nu_, -kInf);
  u_upper_ = boundOr(tr_->problem().u_upper, nu_, kInf);

  ticks_ = std::max(1, static_cast<int>(std::ceil(T_ / h_ - 1e-9)));
  // States at the ticks: the solution interpolated onto a trapezoidal mesh whose knots are the
  // ticks (unbounded, fixed time t_N; past T interpolateSolution holds the last knot).
  const oc::Problem grid = interpolationProblem(tr_->problem(), tickTime(ticks_));
  std::vector<double> lengths(static_cast<std::size_t>(ticks_), h_);
  const oc::TrapezoidalCollocation on_ticks(*dynamics_, grid, oc::Mesh(lengths));
  const Eigen::VectorXd w = oc::interpolateSolution(*tr_, z_, on_ticks);
  x_ref_.resize(nx_, ticks_ + 1);
  for (int k = 0; k <= ticks_; ++k) x_ref_.col(k) = w.segment(on_ticks.stateIndex(k), nx_);
  // The held torque of period k: the period mean of the plan's control, then clamped to the box.
  // Since the integral of |u(t) - c|^2 over the period is that of |u - mean|^2 plus h |mean - c|^2,
  // the clamped mean is the feasible constant closest to the plan in L2 (clamping the samples
  // first would not be: it biases the mean wherever a Hermite-Simpson quadratic leaves the box).
  u_ff_.resize(nu_, ticks_);
  for (int k = 0; k < ticks_; ++k) {
    meanControl(tickTime(k), tickTime(k + 1), u_ff_.col(k));
    u_ff_.col(k) = u_ff_.col(k).cwiseMax(u_lower_).cwiseMin(u_upper_);
  }
}

int TrackingReference::tickIndex(double t) const {
  return std::max(0, static_cast<int>(std::floor(t / h_ + 1e-9)));
}

void TrackingReference::control(double t, Eigen::Ref<Eigen::VectorXd> u) const {
  if (t >= T_) {
    u = u_hold_;
    return;
  }
  const int K = static_cast<int>(knots_.size()) - 1;
  int k = static_cast<int>(std::upper_bound(knots_.begin(), knots_.end(), t) - knots_.begin()) - 1;
  k = std::clamp(k, 0, K - 1);
  const double a = knots_[static_cast<std::size_t>(k)], b = knots_[static_cast<std::size_t>(k) + 1];
  tr_->control(z_, k, std::clamp((t - a) / (b - a), 0.0, 1.0), u);
}

void TrackingReference::meanControl(double t0, double t1, Eigen::Ref<Eigen::VectorXd> u) const {
  if (!(t1 > t0)) throw std::invalid_argument("TrackingReference::meanControl: needs t1 > t0");
  u.setZero();
  Eigen::VectorXd v(nu_);
  const double g = 0.5 / std::sqrt(3.0);  // 2-point Gauss-Legendre nodes at the piece's mid +- g len
  double a = t0;
  while (a < t1 && a < T_) {
    // The piece [a, b]: up to the next knot, the period's end or T.
    const auto next = std::upper_bound(knots_.begin(), knots_.end(), a);
    const double b = std::min({t1, T_, next == knots_.end() ? T_ : *next});
    const double mid = 0.5 * (a + b), len = b - a;
    control(mid - g * len, v);
    u += 0.5 * len * v;
    control(mid + g * len, v);
    u += 0.5 * len * v;
    a = b;
  }
  if (t1 > T_) u += (t1 - std::max(t0, T_)) * u_hold_;
  u /= (t1 - t0);
}

oc::Problem interpolationProblem(const oc::Problem& problem, double duration) {
  oc::Problem grid = problem;
  grid.x_lower.resize(0);
  grid.x_upper.resize(0);
  grid.u_lower.resize(0);
  grid.u_upper.resize(0);
  grid.final_state.resize(0);
  grid.free_time.reset();
  grid.cost = oc::CostWeights{};
  grid.duration = duration;
  return grid;
}

TrackingReference armReference(const arm_optimal_control::ArmProblem& problem, const oc::Trajectory& trajectory,
                               const ReferenceOptions& options) {
  const std::string who = "armReference: ";
  const int n = problem.joints();
  const Eigen::Index cols = trajectory.t.size();
  if (trajectory.x.rows() != 2 * n || trajectory.u.rows() != n || trajectory.x.cols() != cols ||
      trajectory.u.cols() != cols)
    throw std::invalid_argument(who + "the trajectory does not fit the problem's " + std::to_string(n) +
                                "-joint arm (it needs 2n state rows, n control rows and one column per time)");
  if (cols < 2) throw std::invalid_argument(who + "the trajectory needs at least two rows");
  if (std::abs(trajectory.t(0)) > 1e-12)
    throw std::invalid_argument(who + "the trajectory must start at t = 0 (it starts at " + num(trajectory.t(0)) +
                                " s): pass an `optimize` trajectory of this problem");
  // The transcription the trajectory belongs to, from its node pattern.
  std::vector<int> node = trajectory.node;
  oc::Transcription::Method method = problem.transcription.method;
  if (node.empty()) {
    node.assign(static_cast<std::size_t>(cols), 0);
    if (method == oc::Transcription::Method::HermiteSimpson)
      for (Eigen::Index j = 1; j < cols; j += 2) node[static_cast<std::size_t>(j)] = 1;
  } else {
    method = std::find(node.begin(), node.end(), 1) != node.end() ? oc::Transcription::Method::HermiteSimpson
                                                                  : oc::Transcription::Method::Trapezoidal;
  }
  const int p = method == oc::Transcription::Method::HermiteSimpson ? 2 : 1;
  if ((cols - 1) % p != 0)
    throw std::invalid_argument(who + "a Hermite-Simpson trajectory has an odd number of rows (knot, midpoint, knot, ..)");
  for (Eigen::Index j = 0; j < cols; ++j)
    if (node[static_cast<std::size_t>(j)] != (j % p == 0 ? 0 : 1))
      throw std::invalid_argument(who + "row " + std::to_string(j + 1) +
                                  " breaks the node pattern of its transcription (" +
                                  std::string(oc::Transcription::methodName(method)) +
                                  "): the node column must alternate 0, 1, 0, .. for Hermite-Simpson, all 0 for trapezoidal");
  const double T = trajectory.t(cols - 1);
  const oc::Problem& pr = problem.problem;
  if (!pr.free_time && std::abs(T - pr.duration) > 1e-9 * std::max(1.0, pr.duration))
    throw std::invalid_argument(who + "the trajectory lasts " + num(T) + " s, the problem " + num(pr.duration) +
                                " s: pass a trajectory of this problem");
  const Eigen::VectorXd x_final = trajectory.x.col(cols - 1);
  const double qd_final = x_final.tail(n).cwiseAbs().maxCoeff();
  if (qd_final > 1e-6)
    throw std::invalid_argument(who + "the trajectory ends moving (|qd| = " + num(qd_final) +
                                " rad/s): the controller holds the final pose after the trajectory, and only a "
                                "pose at rest can be held; plan with a final state at rest (qd = 0)");
  std::vector<double> weights;
  for (Eigen::Index j = p; j < cols; j += p) {
    const double len = trajectory.t(j) - trajectory.t(j - p);
    if (!(len > 0.0)) throw std::invalid_argument(who + "the trajectory's times must increase");
    weights.push_back(len);
  }
  auto model = std::make_shared<const dynamics::Model>(problem.model);
  auto dyn = std::make_shared<const arm_optimal_control::ArmDynamics>(*model);
  std::shared_ptr<const oc::Transcription> tr = oc::makeTranscription(method, *dyn, pr, oc::Mesh(weights));
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tr->numVariables());
  for (Eigen::Index j = 0; j < cols; ++j) {
    z.segment(tr->stateIndex(static_cast<int>(j)), 2 * n) = trajectory.x.col(j);
    z.segment(tr->controlIndex(static_cast<int>(j)), n) = trajectory.u.col(j);
  }
  if (tr->freeTime()) z(tr->timeIndex()) = T;
  if (tr->hasPeak()) z(tr->peakIndex()) = trajectory.u.cwiseAbs().maxCoeff();
  TrackingReference ref(dyn, tr, std::move(z), holdingTorque(*model, x_final.head(n)), options);
  ref.model_ = model;
  ref.x_final_.tail(n).setZero();  // at rest to the check above: the pose the hold keeps
  ref.force_limit_ = problem.joint_force_limit;
  ref.torque_limit_ = problem.joint_torque_limit;
  return ref;
}

}  // namespace armopt::control
