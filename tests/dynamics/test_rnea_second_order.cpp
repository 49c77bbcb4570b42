// The second-order RNEA (rnea_second_order.hpp) against an independent route: central differences
// of exact first derivatives, the first-order Jets of ceres::Jet<double, 12> through the RNEA of
// rnea.hpp and jointReactions. The difference step h = eps^(1/3) max(1, |y|) (core::differenceStep)
// leaves a truncation error ~ h^2 |g'''| / 6 and a round-off ~ eps |g'| / h, both ~1e-10 of the
// derivatives' scale; the bound 1e-7 of the entries' scale leaves three orders of margin for the
// ratio of third to second derivatives. Swept over random chains of 1 to 4 links (every axis kind,
// pins moved along the axis) with the parameters held in Data changed from the model's: the
// second-order pass must read Data, not the Model.
#include "armopt/core/differences.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/rnea_second_order.hpp"
#include "dynamics/factory.hpp"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace {

namespace ad = armopt::dynamics;
using armopt::test::randomModel;

constexpr double kRelativeTolerance = 1e-7;

// One Jet type for every chain (3n <= 12 lanes used, the rest stay zero): the RNEA and the joint
// reactions are instantiated once instead of once per chain length.
constexpr int kLanes = 12;
using JetL = ceres::Jet<double, kLanes>;

// The first derivatives in y = (q, qd, qdd) of mu' tau_ID and of every weighted squared load, by
// one Jet pass: gradient of mu' tau (N) and rows' gradients (rows x N).
template <int n>
struct FirstOrder {
  static constexpr int N = 3 * n;
  static_assert(N <= kLanes);
  const ad::Model& m;
  ad::DataTpl<JetL> jet;
  FirstOrder(const ad::Model& model, const Eigen::VectorXd& rho) : m(model), jet(model) {
    Eigen::Matrix<JetL, Eigen::Dynamic, 1> r(n), k(1);
    for (int i = 0; i < n; ++i) r[i] = JetL(rho[i]);
    k[0] = JetL(0.3);
    ad::setParameters(m, jet, r, k);
  }
  void evaluate(const Eigen::VectorXd& y, const Eigen::VectorXd& mu, const std::vector<ad::SquaredLoad>& rows,
                Eigen::VectorXd& grad_tau, Eigen::MatrixXd& grad_rows) {
    Eigen::Matrix<JetL, Eigen::Dynamic, 1> q(n), qd(n), a(n);
    for (int i = 0; i < n; ++i) {
      q[i] = JetL(y[i], i);
      qd[i] = JetL(y[n + i], n + i);
      a[i] = JetL(y[2 * n + i], 2 * n + i);
    }
    ad::inverseDynamics(m, jet, q, qd, a);
    JetL g(0.0);
    for (int i = 0; i < n; ++i) g += mu[i] * jet.tau[i];
    grad_tau = g.v.head(N);
    ad::jointReactions(m, jet);
    grad_rows.resize(static_cast<Eigen::Index>(rows.size()), N);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const auto j = static_cast<std::size_t>(rows[r].joint);
      const JetL v = rows[r].weight * (rows[r].torque ? jet.r[j].squaredNorm() : jet.f[j].squaredNorm());
      grad_rows.row(static_cast<Eigen::Index>(r)) = v.v.head(N).transpose();
    }
  }
};

template <int n>
void checkChains(unsigned seed_value) {
  constexpr int N = 3 * n;
  std::mt19937 rng(seed_value);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const ad::Model m = randomModel(n, rng);
    Eigen::VectorXd rho(n);
    for (int i = 0; i < n; ++i) rho[i] = m.links[i].density * (1.0 + 0.5 * U(rng));
    ad::Data data(m);
    const Eigen::VectorXd k = Eigen::VectorXd::Constant(1, 0.3);
    ad::setParameters(m, data, rho, k);
    FirstOrder<n> first(m, rho);

    Eigen::VectorXd y(N), mu(n);
    for (int i = 0; i < n; ++i) {
      y[i] = 3.0 * U(rng);
      y[n + i] = 3.0 * U(rng);
      y[2 * n + i] = 10.0 * U(rng);
      mu[i] = U(rng);
    }
    std::vector<ad::SquaredLoad> rows;
    for (int j = 0; j < n; ++j)
      for (bool torque : {false, true}) rows.push_back({j, torque, 1.0 + 0.5 * U(rng)});
    Eigen::VectorXd lambda(static_cast<Eigen::Index>(rows.size()));
    for (Eigen::Index r = 0; r < lambda.size(); ++r) lambda[r] = U(rng);

    // The reference: exact gradients at y, and their central differences.
    Eigen::VectorXd g0, gp, gm;
    Eigen::MatrixXd G0, Gp, Gm;
    first.evaluate(y, mu, rows, g0, G0);
    Eigen::MatrixXd W_ref(N, N), WG_ref(N, N);
    for (int i = 0; i < N; ++i) {
      const double h = armopt::core::differenceStep(y[i]);
      Eigen::VectorXd yp = y, ym = y;
      yp[i] += h;
      ym[i] -= h;
      first.evaluate(yp, mu, rows, gp, Gp);
      first.evaluate(ym, mu, rows, gm, Gm);
      W_ref.col(i) = (gp - gm) / (2.0 * h);
      WG_ref.col(i) = (Gp - Gm).transpose() * lambda / (2.0 * h);
    }

    const Eigen::VectorXd x = y.head(2 * n), qdd = y.tail(n);
    Eigen::MatrixXd W, Gy, WG;
    Eigen::VectorXd dG_dqdd;
    ad::inverseDynamicsHessian(m, data, x, qdd, mu, W);
    ad::squaredLoadGradient(m, data, rows, x, qdd, Gy);
    ad::squaredLoadHessian(m, data, rows, x, qdd, lambda, WG, dG_dqdd);

    const double w_scale = std::max(1.0, W_ref.cwiseAbs().maxCoeff());
    EXPECT_LE((W - W_ref).cwiseAbs().maxCoeff(), kRelativeTolerance * w_scale) << n << " links, trial " << trial;
    EXPECT_LE((W - W.transpose()).cwiseAbs().maxCoeff(), 1e-12 * w_scale);
    // The first derivatives are exact on both routes: equal to rounding.
    const double g_scale = std::max(1.0, G0.cwiseAbs().maxCoeff());
    EXPECT_LE((Gy - G0).cwiseAbs().maxCoeff(), 1e-12 * g_scale) << n << " links, trial " << trial;
    const Eigen::VectorXd dG_ref = (G0.transpose() * lambda).tail(n);
    EXPECT_LE((dG_dqdd - dG_ref).cwiseAbs().maxCoeff(), 1e-12 * g_scale * lambda.cwiseAbs().sum());
    const double h_scale = std::max(1.0, WG_ref.cwiseAbs().maxCoeff());
    EXPECT_LE((WG - WG_ref).cwiseAbs().maxCoeff(), kRelativeTolerance * h_scale) << n << " links, trial " << trial;
  }
}

TEST(RneaSecondOrder, MatchesDifferencesOfExactGradientsOneLink) { checkChains<1>(11); }
TEST(RneaSecondOrder, MatchesDifferencesOfExactGradientsTwoLinks) { checkChains<2>(12); }
TEST(RneaSecondOrder, MatchesDifferencesOfExactGradientsThreeLinks) { checkChains<3>(13); }
TEST(RneaSecondOrder, MatchesDifferencesOfExactGradientsFourLinks) { checkChains<4>(14); }

TEST(RneaSecondOrder, RefusesChainsBeyondTheCompiledRange) {
  std::mt19937 rng(3);
  const ad::Model m = randomModel(ad::kSecondOrderMaxLinks + 1, rng);
  const ad::Data data(m);
  Eigen::MatrixXd W;
  const Eigen::VectorXd x = Eigen::VectorXd::Zero(m.nx()), a = Eigen::VectorXd::Zero(m.nq());
  EXPECT_THROW(ad::inverseDynamicsHessian(m, data, x, a, a, W), std::invalid_argument);
}

}  // namespace
