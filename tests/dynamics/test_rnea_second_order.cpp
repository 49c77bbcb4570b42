// The second-order RNEA (rnea_second_order.hpp) against an independent exact route: nested Jets,
// ceres::Jet<ceres::Jet<double, 1>, 1> with one pass per pair of variables, through the
// first-order RNEA of rnea.hpp and jointReactions; the innermost part of each result is an exact
// second derivative. Both routes are exact but for rounding, so they must agree to round-off: each
// entry is a sum of a few hundred products (a 4-link chain: ~10 spatial transforms per link, each
// entry of the Hessian built up through all of them), each rounded to eps = 2.2e-16 relative to the
// terms it adds, and the terms can exceed the result by the cancellations of the inertial forces
// (|qd|^2 |J| against the gravity terms, ~10x here); a few hundred eps times that is ~1e-13 to
// 1e-12 of the entries' scale, so the bound is 1e-12 of max(1, the largest entry). Swept over
// random chains of 1 to 4 links (every axis kind, pins moved along the axis) with the parameters
// held in Data changed from the model's: the second-order pass must read Data, not the Model.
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

constexpr double kRelativeTolerance = 1e-12;

// The reference is nested forward mode, ceres::Jet<ceres::Jet<double, 1>, 1>: one pass seeds
// the inner lane in y_j and the outer lane in y_i, and its innermost part is d2/dy_i dy_j, exact
// to rounding. One lane each keeps the instantiation small (a 12 x 12 nested Jet through the RNEA
// compiles for minutes); N^2 passes of a 4-link chain take well under a millisecond each.
// The inner Jet gets an implicit constructor from double: the RNEA writes S(0), S(mass) and
// S * double, which ceres::Jet<ceres::Jet<double, 1>, 1> refuses (the inner Jet's constructor
// from a double is explicit, and ceres' mixed operators take only the Jet's own scalar).
struct Inner : ceres::Jet<double, 1> {
  using Base = ceres::Jet<double, 1>;
  Inner() = default;
  Inner(double value) : Base(value) {}  // NOLINT(google-explicit-constructor): the point of the type
  Inner(const Base& b) : Base(b) {}     // NOLINT(google-explicit-constructor)
};
using Nested = ceres::Jet<Inner, 1>;

// Found by argument-dependent lookup (Inner's namespace), so Eigen's kernels see them too.
inline Nested operator*(const Nested& f, double s) { return f * Inner(s); }
inline Nested operator*(double s, const Nested& f) { return Inner(s) * f; }
inline Nested operator+(const Nested& f, double s) { return f + Inner(s); }
inline Nested operator+(double s, const Nested& f) { return Inner(s) + f; }
inline Nested operator-(const Nested& f, double s) { return f - Inner(s); }
inline Nested operator-(double s, const Nested& f) { return Inner(s) - f; }
inline Nested operator/(const Nested& f, double s) { return f / Inner(s); }

}  // namespace

// double x Nested in Eigen expressions (Vector3d * S, s.dot(force)).
template <typename Op>
struct Eigen::ScalarBinaryOpTraits<double, Nested, Op> {
  using ReturnType = Nested;
};
template <typename Op>
struct Eigen::ScalarBinaryOpTraits<Nested, double, Op> {
  using ReturnType = Nested;
};

namespace {

using VecN = Eigen::Matrix<Nested, Eigen::Dynamic, 1>;

// y_k seeded for the pass (i, j): the inner lane carries d/dy_j, the outer lane d/dy_i (whose
// own inner part, d2 y_k / dy_i dy_j, is zero).
Nested variable(double value, int k, int i, int j) {
  Inner inner(value);
  if (k == j) inner.v[0] = 1.0;
  Nested x(inner);
  if (k == i) x.v[0] = Inner(1.0);
  return x;
}

struct Exact {
  Eigen::MatrixXd W;        // Hessian of mu' tau
  Eigen::MatrixXd Gy;       // rows x N: every row's gradient
  Eigen::MatrixXd WG;       // Hessian of sum_r lambda_r g_r
  Eigen::VectorXd dG_dqdd;  // gradient of that sum in qdd
};

// Nested passes through inverseDynamics and jointReactions at y = (q, qd, qdd) with the
// parameters rho (densities) and friction 0.3 held in a DataTpl<Nested>, one per (i, j).
Exact nestedJets(const ad::Model& m, const Eigen::VectorXd& rho, const Eigen::VectorXd& y, const Eigen::VectorXd& mu,
                 const std::vector<ad::SquaredLoad>& rows, const Eigen::VectorXd& lambda) {
  const int n = m.nq(), N = 3 * n;
  const auto R = static_cast<Eigen::Index>(rows.size());
  ad::DataTpl<Nested> data(m);
  VecN r(n), k(1);
  for (int i = 0; i < n; ++i) r[i] = Nested(rho[i]);
  k[0] = Nested(0.3);
  ad::setParameters(m, data, r, k);
  Exact e;
  e.W.resize(N, N);
  e.WG.resize(N, N);
  e.Gy.resize(R, N);
  e.dG_dqdd.resize(n);
  VecN q(n), qd(n), a(n);
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) {
      for (int l = 0; l < n; ++l) {
        q[l] = variable(y[l], l, i, j);
        qd[l] = variable(y[n + l], n + l, i, j);
        a[l] = variable(y[2 * n + l], 2 * n + l, i, j);
      }
      ad::inverseDynamics(m, data, q, qd, a);
      Nested g(0.0);
      for (int l = 0; l < n; ++l) g += mu[l] * data.tau[l];
      e.W(i, j) = g.v[0].v[0];
      ad::jointReactions(m, data);
      Nested G(0.0);
      for (Eigen::Index s = 0; s < R; ++s) {
        const ad::SquaredLoad& row = rows[static_cast<std::size_t>(s)];
        const auto joint = static_cast<std::size_t>(row.joint);
        const Nested v = row.weight * (row.torque ? data.r[joint].squaredNorm() : data.f[joint].squaredNorm());
        if (j == 0) e.Gy(s, i) = v.v[0].a;
        G += lambda[s] * v;
      }
      e.WG(i, j) = G.v[0].v[0];
      if (j == 0 && i >= 2 * n) e.dG_dqdd[i - 2 * n] = G.v[0].a;
    }
  }
  return e;
}

void checkChains(int n, unsigned seed_value) {
  const int N = 3 * n;
  std::mt19937 rng(seed_value);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const ad::Model m = randomModel(n, rng);
    Eigen::VectorXd rho(n);
    for (int i = 0; i < n; ++i) rho[i] = m.links[i].density * (1.0 + 0.5 * U(rng));
    ad::Data data(m);
    const Eigen::VectorXd k = Eigen::VectorXd::Constant(1, 0.3);
    ad::setParameters(m, data, rho, k);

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

    const Exact ref = nestedJets(m, rho, y, mu, rows, lambda);
    const Eigen::VectorXd x = y.head(2 * n), qdd = y.tail(n);
    Eigen::MatrixXd W, Gy, WG;
    Eigen::VectorXd dG_dqdd;
    ad::inverseDynamicsHessian(m, data, x, qdd, mu, W);
    ad::squaredLoadGradient(m, data, rows, x, qdd, Gy);
    ad::squaredLoadHessian(m, data, rows, x, qdd, lambda, WG, dG_dqdd);

    const double w_scale = std::max(1.0, ref.W.cwiseAbs().maxCoeff());
    EXPECT_LE((W - ref.W).cwiseAbs().maxCoeff(), kRelativeTolerance * w_scale) << n << " links, trial " << trial;
    EXPECT_LE((W - W.transpose()).cwiseAbs().maxCoeff(), kRelativeTolerance * w_scale);
    const double g_scale = std::max(1.0, ref.Gy.cwiseAbs().maxCoeff());
    EXPECT_LE((Gy - ref.Gy).cwiseAbs().maxCoeff(), kRelativeTolerance * g_scale) << n << " links, trial " << trial;
    const double d_scale = std::max(1.0, ref.dG_dqdd.cwiseAbs().maxCoeff());
    EXPECT_LE((dG_dqdd - ref.dG_dqdd).cwiseAbs().maxCoeff(), kRelativeTolerance * d_scale) << n << " links, trial " << trial;
    const double h_scale = std::max(1.0, ref.WG.cwiseAbs().maxCoeff());
    EXPECT_LE((WG - ref.WG).cwiseAbs().maxCoeff(), kRelativeTolerance * h_scale) << n << " links, trial " << trial;
  }
}

TEST(RneaSecondOrder, MatchesNestedJetsOneLink) { checkChains(1, 11); }
TEST(RneaSecondOrder, MatchesNestedJetsTwoLinks) { checkChains(2, 12); }
TEST(RneaSecondOrder, MatchesNestedJetsThreeLinks) { checkChains(3, 13); }
TEST(RneaSecondOrder, MatchesNestedJetsFourLinks) { checkChains(4, 14); }

TEST(RneaSecondOrder, RefusesChainsBeyondTheCompiledRange) {
  std::mt19937 rng(3);
  const ad::Model m = randomModel(ad::kSecondOrderMaxLinks + 1, rng);
  const ad::Data data(m);
  Eigen::MatrixXd W;
  const Eigen::VectorXd x = Eigen::VectorXd::Zero(m.nx()), a = Eigen::VectorXd::Zero(m.nq());
  EXPECT_THROW(ad::inverseDynamicsHessian(m, data, x, a, a, W), std::invalid_argument);
}

}  // namespace
