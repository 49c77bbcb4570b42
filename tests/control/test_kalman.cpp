// The Kalman filter of --sense q: its gains against an independent recursion (the information
// form, which shares none of the Joseph form's algebra) and against the dual DARE's regulator
// gain; the estimating controller on a linear system against the textbook filter run beside it;
// and the bars on SU-1 with the angles alone measured.
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/kalman.hpp"
#include "armopt/control/lqr.hpp"

#include "control/helpers.hpp"
#include "control/linear_system.hpp"
#include "control/su1.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

namespace {

using namespace armopt::control;
namespace oc = armopt::optimal_control;
using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd kalmanRandomCovariance(int n, double floor, std::mt19937& rng) {
  const MatrixXd G = test::gaussian(n, n, rng);
  return G * G.transpose() + floor * MatrixXd::Identity(n, n);
}

// P_k = (P_k^-^-1 + C' V^-1 C)^-1, M_k = P_k C' V^-1 (Anderson and Moore §3.1, the information
// form), P_(k+1)^- = A_k P_k A_k' + W_k.
struct KalmanRecursion {
  std::vector<MatrixXd> M, P;
};
KalmanRecursion kalmanInformationForm(const std::vector<MatrixXd>& A, const MatrixXd& C, const std::vector<MatrixXd>& W,
                          const MatrixXd& V, const MatrixXd& P0, std::size_t steps) {
  KalmanRecursion r;
  MatrixXd prior = P0;
  const MatrixXd Vi = V.inverse();
  for (std::size_t k = 0; k < steps; ++k) {
    const MatrixXd P = (prior.inverse() + C.transpose() * Vi * C).inverse();
    r.P.push_back(P);
    r.M.push_back(P * C.transpose() * Vi);
    const std::size_t j = std::min(k, A.size() - 1);
    prior = A[j] * P * A[j].transpose() + W[j];
  }
  return r;
}

TEST(Kalman, TimeVaryingGainsAreTheInformationFormRecursion) {
  std::mt19937 rng(5);
  const int nx = 4, ny = 2, N = 40;
  std::vector<MatrixXd> A, W;
  for (int k = 0; k < N; ++k) {
    A.push_back(MatrixXd::Identity(nx, nx) + 0.2 * test::gaussian(nx, nx, rng));
    W.push_back(0.01 * kalmanRandomCovariance(nx, 0.1, rng));
  }
  const MatrixXd C = test::gaussian(ny, nx, rng), V = 1e-2 * kalmanRandomCovariance(ny, 0.5, rng);
  const MatrixXd P0 = kalmanRandomCovariance(nx, 0.5, rng);
  const KalmanGains g = timeVaryingKalmanFilter(A, C, W, V, P0);
  ASSERT_EQ(g.M.size(), static_cast<std::size_t>(N + 1));
  const KalmanRecursion r = kalmanInformationForm(A, C, W, V, P0, N + 1);
  double worst_M = 0.0, worst_P = 0.0;
  for (int k = 0; k <= N; ++k) {
    worst_M = std::max(worst_M, test::relative(g.M[static_cast<std::size_t>(k)], r.M[static_cast<std::size_t>(k)]));
    worst_P = std::max(worst_P, test::relative(g.P[static_cast<std::size_t>(k)], r.P[static_cast<std::size_t>(k)]));
  }
  std::printf("time-varying filter vs information form over %d ticks: M %.2e, P %.2e (relative)\n", N, worst_M, worst_P);
  EXPECT_LT(worst_M, 1e-10);
  EXPECT_LT(worst_P, 1e-10);
  EXPECT_EQ(g.P_prior[0], P0);
}

TEST(Kalman, SteadyStateGainIsTheDualRegulatorsAndTheRecursionsLimit) {
  std::mt19937 rng(8);
  const int nx = 4, ny = 2;
  const MatrixXd A = 1.05 * MatrixXd::Identity(nx, nx) + 0.3 * test::gaussian(nx, nx, rng);  // unstable
  const MatrixXd C = test::gaussian(ny, nx, rng), W = 0.05 * kalmanRandomCovariance(nx, 0.2, rng);
  const MatrixXd V = 1e-2 * kalmanRandomCovariance(ny, 0.5, rng);
  const SteadyStateKalman f = discreteKalmanFilter(A, C, W, V);
  // The regulator of the dual pair (A', C') by the other DARE method: its gain is L'.
  DareOptions newton;
  newton.method = DareMethod::Newton;
  const RiccatiSolution dual = discreteAlgebraicRiccatiEquation(A.transpose(), C.transpose(), W, V, newton);
  const MatrixXd K_dual = (V + C * dual.S * C.transpose()).ldlt().solve(C * dual.S * A.transpose());
  const double dL = test::relative(f.L, K_dual.transpose()), dP = test::relative(f.P, dual.S);
  // The time-varying recursion with these A, W converges to the same filter gain.
  const KalmanRecursion r = kalmanInformationForm({A}, C, {W}, V, MatrixXd::Identity(nx, nx), 3000);
  const double dM = test::relative(f.M, r.M.back());
  std::printf("steady-state filter: L vs the dual regulator %.2e, P vs Newton's DARE %.2e, M vs 3000 ticks of the "
              "recursion %.2e; |z| <= %.4f, residual %.1e\n",
              dL, dP, dM, f.estimator_eigenvalues.cwiseAbs().maxCoeff(), f.riccati_residual);
  EXPECT_LT(dL, 1e-10);
  EXPECT_LT(dP, 1e-10);
  EXPECT_LT(dM, 1e-10);
  EXPECT_LT(f.estimator_eigenvalues.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT(test::relative(f.Z, (MatrixXd::Identity(nx, nx) - f.M * C) * f.P), 1e-12);
  // Undetectable: an unstable mode the measurement cannot see, refused by name.
  MatrixXd Au = MatrixXd::Identity(2, 2) * 0.5;
  Au(1, 1) = 1.2;
  const MatrixXd Cu = (MatrixXd(1, 2) << 1.0, 0.0).finished();
  EXPECT_THROW(discreteKalmanFilter(Au, Cu, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)), std::invalid_argument);
}

// The estimating controller on a linear plant x_(k+1) = A_d x_k + B_d u_k + w_k, y_k = q_k + v_k,
// its prediction by the period map of the continuous system (integrated at rtol 1e-13), delay 1,
// against the filter written out here with the exact zero-order hold, through the trajectory and
// 30 ticks of the hold (the steady-state gain).
TEST(Kalman, EstimatingControllerIsTheTextbookFilterOnALinearSystem) {
  std::mt19937 rng(11);
  const int n = 2, nx = 4;
  MatrixXd Ac = MatrixXd::Zero(nx, nx);
  Ac.topRightCorner(n, n).setIdentity();
  Ac.bottomRows(n) = test::gaussian(n, nx, rng);
  const MatrixXd Bc = (MatrixXd(nx, n) << 0, 0, 0, 0, 1.0, 0.2, -0.1, 0.8).finished();
  auto sys = std::make_shared<const test::LinearSystem>(Ac, Bc);
  oc::Problem problem;
  problem.initial_state = VectorXd::Zero(nx);
  problem.duration = 0.5;
  auto tr = std::make_shared<const oc::HermiteSimpsonCollocation>(*sys, problem, oc::Mesh(7));
  const VectorXd z = 0.1 * test::gaussian(tr->numVariables(), 1, rng);
  auto ref = std::make_shared<const TrackingReference>(sys, tr, z, VectorXd::Zero(n));
  const int N = ref->ticks(), ticks = N + 30, delay = 1;
  const Tvlqr g = designTvlqr(*sys, *ref, MatrixXd::Identity(nx, nx), MatrixXd::Identity(n, n),
                              MatrixXd::Identity(nx, nx));
  const ZeroOrderHold zoh = zeroOrderHold(Ac, Bc, ref->period());
  KalmanOptions ko;
  ko.sigma_q = 2e-3;
  ko.sigma_u = 0.5;
  ko.prediction.rtol = 1e-13;
  ko.prediction.atol = 1e-15;
  auto filter = std::make_shared<const ReferenceKalman>(designReferenceKalman(g, zoh.A, zoh.B, ko));
  const MatrixXd F = 0.5 * test::gaussian(n, nx, rng);  // any feedback on the estimate
  std::vector<VectorXd> seen;
  auto inner = std::make_unique<CallbackController>(
      [&](double, const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> u) {
        seen.push_back(x);
        u = -F * x;
      },
      ref->period(), nx, n);
  KalmanController kc(ref, filter, std::move(inner), delay,
                      [&] { return std::unique_ptr<oc::ContinuousDynamics>(std::make_unique<test::LinearSystem>(Ac, Bc)); });
  kc.reset();

  // The plant and the textbook filter.
  const MatrixXd C = filter->C, V = ko.sigma_q * ko.sigma_q * MatrixXd::Identity(n, n);
  MatrixXd W = ko.sigma_u * ko.sigma_u * zoh.B * zoh.B.transpose();
  W.diagonal().head(n).array() += ko.sigma_process_q * ko.sigma_process_q;
  W.diagonal().tail(n).array() += ko.sigma_process_qd * ko.sigma_process_qd;
  const KalmanRecursion steady = kalmanInformationForm({zoh.A}, C, {W}, V, MatrixXd::Identity(nx, nx), 5000);
  std::normal_distribution<double> normal(0.0, 1.0);
  VectorXd x = 0.05 * test::gaussian(nx, 1, rng), x_hat = filter->x0, applied(n), y(nx), u(n);
  MatrixXd prior = filter->along.P_prior[0];
  std::vector<VectorXd> commands;
  double worst_x = 0.0, worst_M = 0.0;
  for (int k = 0; k <= ticks; ++k) {
    y.setZero();
    for (int i = 0; i < n; ++i) y(i) = x(i) + ko.sigma_q * normal(rng);
    VectorXd x_prior = x_hat;
    if (k > 0) {
      x_prior = zoh.A * x_hat + zoh.B * applied;
      prior = zoh.A * prior * zoh.A.transpose() + W;
    }
    MatrixXd M = (prior.inverse() + C.transpose() * V.inverse() * C).inverse() * C.transpose() * V.inverse();
    if (k > N) M = steady.M.back();
    const MatrixXd P = (prior.inverse() + C.transpose() * V.inverse() * C).inverse();
    x_hat = x_prior + M * (y.head(n) - C * x_prior);
    kc.control(ref->tickTime(k), y, u);
    ASSERT_EQ(seen.size(), static_cast<std::size_t>(k + 1));
    worst_x = std::max(worst_x, (seen.back() - x_hat).cwiseAbs().maxCoeff());
    worst_M = std::max(worst_M, test::relative(filter->gain(k), M));
    ASSERT_NE(kc.stateEstimate(), nullptr);
    EXPECT_EQ(*kc.stateEstimate(), seen.back());
    commands.push_back(u);
    applied = k < delay ? VectorXd(ref->feedForward().col(k)) : commands[static_cast<std::size_t>(k - delay)];
    prior = P;
    x = zoh.A * x + zoh.B * applied + 0.05 * ko.sigma_u * zoh.B * test::gaussian(n, 1, rng);
  }
  std::printf("estimating controller vs textbook filter over %d ticks: estimate %.2e, gain %.2e (relative)\n", ticks,
              worst_x, worst_M);
  EXPECT_LT(worst_x, 1e-10);
  EXPECT_LT(worst_M, 1e-10);
  // Ticks out of order are refused; reset() starts again from tick 0.
  EXPECT_THROW(kc.control(ref->tickTime(ticks + 5), y, u), std::invalid_argument);
  kc.reset();
  EXPECT_THROW(kc.control(ref->tickTime(3), y, u), std::invalid_argument);
  EXPECT_NO_THROW(kc.control(0.0, y, u));
}

void printKalmanRun(const char* what, const ClosedLoopResult& r) {
  std::printf("%-36s end %.3e  final %.3e (qd %.2e)  max track %.3e  sat %.3f  %.3f s\n", what,
              r.trajectory_end_error, r.final_error, r.final_error_qd, r.max_tracking_error, r.saturated_fraction,
              r.seconds);
}

// The bars for TVLQR with the defaults, now from the angles alone.
TEST(KalmanSu1, AnglesOnlyMeetTheBarsOnTheExactPlantAndTheCorners) {
  const auto ref = test::su1Reference();
  auto tvlqr = makeTvlqrController(ref);
  const Tvlqr& gains = tvlqr->gains();
  {
    auto c = makeKalmanController(ref, gains, tvlqr->clone(), 0);
    const ClosedLoopResult r = simulateClosedLoop(*ref->model(), *ref, *c);
    printKalmanRun("tvlqr --sense q, exact plant", r);
    EXPECT_LE(r.final_error, 0.05);
    EXPECT_LE(r.max_tracking_error, 0.5);
    EXPECT_TRUE(r.success);
  }
  ClosedLoopOptions o;
  o.sigma_q = 1e-3;
  o.delay = 1;
  o.seed = 1;
  auto c = makeKalmanController(ref, gains, tvlqr->clone(), o.delay);
  double worst_final = 0.0, worst_track = 0.0;
  for (const test::Corner& corner : test::kCorners) {
    const auto plant = test::plant(corner.density, corner.friction);
    const ClosedLoopResult r = simulateClosedLoop(plant, *ref, *c, o);
    char what[80];
    std::snprintf(what, sizeof what, "q only, rho x(%.2f %.2f %.2f) k x%.1f", corner.density[0], corner.density[1],
                  corner.density[2], corner.friction);
    printKalmanRun(what, r);
    EXPECT_LE(r.final_error, 0.05);
    EXPECT_LE(r.max_tracking_error, 0.5);
    worst_final = std::max(worst_final, r.final_error);
    worst_track = std::max(worst_track, r.max_tracking_error);
    // The log's qd_meas is the estimate: within a fraction of the swing's speed of the truth.
    EXPECT_LT((r.log.qd_meas - r.log.qd).cwiseAbs().maxCoeff(), 1.0);
  }
  std::printf("corners, q only: final error <= %.3e rad, max tracking error <= %.3e rad\n", worst_final, worst_track);
}

}  // namespace
