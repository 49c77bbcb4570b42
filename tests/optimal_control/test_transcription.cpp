// The NLP of the transcriptions against finite differences of the whole NLP, its layout, guesses
// and argument checks.

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/transcription.hpp"
#include "optimal_control/systems.hpp"

namespace oc = armopt::optimal_control;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Everything switched on: free final time, effort + time + peak cost, a path constraint, bounds,
// a partly free final state and a non-uniform mesh.
oc::Problem everything() {
  oc::Problem p;
  p.initial_state = Eigen::Vector2d(0.1, -0.2);
  p.final_state = Eigen::Vector2d(1.0, kNaN);
  p.free_time = oc::FreeTime{0.5, 3.0, 1.5};
  p.x_lower = Eigen::Vector2d(-5.0, -5.0);
  p.x_upper = Eigen::Vector2d(5.0, 5.0);
  p.u_lower = VectorXd::Constant(1, -3.0);
  p.u_upper = VectorXd::Constant(1, 3.0);
  p.cost = {0.8, 0.3, 0.5};
  return p;
}

const oc::Mesh kMesh({1.0, 2.0, 1.5});

VectorXd random_z(const oc::Transcription& tr, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  VectorXd z(tr.numVariables());
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = U(gen);
  if (tr.freeTime()) z(tr.timeIndex()) = 1.3;
  if (tr.hasPeak()) z(tr.peakIndex()) = 0.7;
  return z;
}

MatrixXd dense(int rows, int cols, const std::vector<int>& r, const std::vector<int>& c, const VectorXd& v) {
  MatrixXd M = MatrixXd::Zero(rows, cols);
  for (std::size_t e = 0; e < r.size(); ++e) M(r[e], c[e]) += v(static_cast<Eigen::Index>(e));
  return M;
}

MatrixXd dense_jacobian(const oc::Transcription& tr, const VectorXd& z) {
  VectorXd v(static_cast<Eigen::Index>(tr.jacobianRows().size()));
  tr.jacobianValues(z, v);
  return dense(tr.numConstraints(), tr.numVariables(), tr.jacobianRows(), tr.jacobianCols(), v);
}

// Central differences of a vector function of z, column by column.
template <class F>
MatrixXd fd_jacobian(F&& f, const VectorXd& z, Eigen::Index rows, double step = 1e-6) {
  MatrixXd J(rows, z.size());
  VectorXd zp = z, zm = z, fp(rows), fm(rows);
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    zp(i) = z(i) + step;
    zm(i) = z(i) - step;
    f(zp, fp);
    f(zm, fm);
    J.col(i) = (fp - fm) / (2.0 * step);
    zp(i) = zm(i) = z(i);
  }
  return J;
}

void check_nlp_derivatives(const oc::Transcription& tr, unsigned seed) {
  const VectorXd z = random_z(tr, seed);
  const int n = tr.numVariables(), m = tr.numConstraints();

  // Gradient of the cost.
  VectorXd grad(n);
  tr.costGradient(z, grad);
  const MatrixXd fd_grad = fd_jacobian([&](const VectorXd& zz, VectorXd& out) { out(0) = tr.cost(zz); }, z, 1);
  EXPECT_LT((grad.transpose() - fd_grad).cwiseAbs().maxCoeff(), 1e-8) << tr.name();

  // Constraint Jacobian, and its pattern: no duplicates, nothing non-zero left out.
  const MatrixXd J = dense_jacobian(tr, z);
  const MatrixXd fd_J = fd_jacobian([&](const VectorXd& zz, VectorXd& out) { tr.constraints(zz, out); }, z, m);
  EXPECT_LT((J - fd_J).cwiseAbs().maxCoeff(), 1e-8) << tr.name();
  std::set<std::pair<int, int>> entries;
  for (std::size_t e = 0; e < tr.jacobianRows().size(); ++e)
    EXPECT_TRUE(entries.insert({tr.jacobianRows()[e], tr.jacobianCols()[e]}).second) << "duplicate entry";
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < n; ++c)
      if (std::abs(fd_J(r, c)) > 1e-9) {
        EXPECT_TRUE(entries.count({r, c})) << "missing (" << r << ", " << c << ")";
      }

  // Hessian of the Lagrangian against differences of its gradient obj_factor grad J + J' lambda.
  std::mt19937 gen(seed + 1);
  std::normal_distribution<double> N01;
  VectorXd lambda(m);
  for (int i = 0; i < m; ++i) lambda(i) = N01(gen);
  const double obj_factor = 0.7;
  VectorXd hv(static_cast<Eigen::Index>(tr.hessianRows().size()));
  tr.hessianValues(z, obj_factor, lambda, hv);
  std::set<std::pair<int, int>> hes;
  for (std::size_t e = 0; e < tr.hessianRows().size(); ++e) {
    EXPECT_GE(tr.hessianRows()[e], tr.hessianCols()[e]) << "not in the lower triangle";
    EXPECT_TRUE(hes.insert({tr.hessianRows()[e], tr.hessianCols()[e]}).second) << "duplicate entry";
  }
  MatrixXd H = dense(n, n, tr.hessianRows(), tr.hessianCols(), hv);
  H.triangularView<Eigen::StrictlyUpper>() = H.transpose().triangularView<Eigen::StrictlyUpper>();
  const MatrixXd fd_H = fd_jacobian(
      [&](const VectorXd& zz, VectorXd& out) {
        VectorXd g(n);
        tr.costGradient(zz, g);
        out = obj_factor * g + dense_jacobian(tr, zz).transpose() * lambda;
      },
      z, n);
  EXPECT_LT((H - fd_H).cwiseAbs().maxCoeff(), 1e-6) << tr.name();
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c)
      if (std::abs(fd_H(r, c)) > 1e-6) {
        EXPECT_TRUE(hes.count({r, c})) << "missing (" << r << ", " << c << ")";
      }
}

}  // namespace

TEST(Transcription, TrapezoidalDerivativesMatchFiniteDifferencesOfTheNlp) {
  const oc::testing::Toy toy;
  const oc::testing::ToyPath path;
  const oc::TrapezoidalCollocation tr(toy, everything(), kMesh, &path);
  check_nlp_derivatives(tr, 1);
}

TEST(Transcription, HermiteSimpsonDerivativesMatchFiniteDifferencesOfTheNlp) {
  const oc::testing::Toy toy;
  const oc::testing::ToyPath path;
  const oc::HermiteSimpsonCollocation tr(toy, everything(), kMesh, &path);
  check_nlp_derivatives(tr, 2);
}

TEST(Transcription, DerivativesWithFixedTimeAndDefaultSecondDerivatives) {
  const oc::testing::Toy toy(false);
  oc::Problem p = everything();
  p.free_time.reset();
  p.duration = 1.7;
  p.cost = {1.0, 0.0, 0.0};
  const oc::HermiteSimpsonCollocation hs(toy, p, 4);
  EXPECT_FALSE(hs.hessianIsExact());
  check_nlp_derivatives(hs, 3);
  const oc::testing::CartPole cp;
  oc::Problem q;
  q.initial_state = VectorXd::Zero(4);
  q.free_time = oc::FreeTime{1.0, 3.0};
  const oc::TrapezoidalCollocation trap(cp, q, 3);
  check_nlp_derivatives(trap, 4);
}

TEST(Transcription, DefaultSecondDerivativesApproximateExactOnes) {
  const oc::testing::Toy exact(true), approx(false);
  const Eigen::Vector2d x(0.3, -0.7), lambda(1.3, -0.4);
  const VectorXd u = VectorXd::Constant(1, 0.9);
  MatrixXd He(3, 3), Ha(3, 3);
  exact.hessian(x, u, lambda, He);
  approx.hessian(x, u, lambda, Ha);
  EXPECT_LT((He - Ha).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_TRUE(exact.hessianIsExact());
  EXPECT_FALSE(approx.hessianIsExact());
}

TEST(Transcription, CartPoleJacobianMatchesFiniteDifferences) {
  const oc::testing::CartPole cp;
  const Eigen::Vector4d x(0.2, 2.1, -0.4, 1.7);
  const VectorXd u = VectorXd::Constant(1, 3.0);
  VectorXd f(4);
  MatrixXd A(4, 4), B(4, 1);
  cp.jacobian(x, u, f, A, B);
  VectorXd z(5);
  z << x, u;
  const MatrixXd fd = fd_jacobian([&](const VectorXd& zz, VectorXd& out) { cp.eval(zz.head(4), zz.tail(1), out); }, z, 4);
  EXPECT_LT((A - fd.leftCols(4)).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((B - fd.rightCols(1)).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Transcription, LayoutAndSizes) {
  const oc::testing::Toy toy;
  const oc::testing::ToyPath path;
  const oc::TrapezoidalCollocation trap(toy, everything(), kMesh, &path);
  EXPECT_EQ(trap.nodes(), 4);
  EXPECT_EQ(trap.numVariables(), 4 * 3 + 2);          // nodes (x, u), T, s
  EXPECT_EQ(trap.numConstraints(), 3 * 2 + 4 * 2 + 4 * 2);  // defects, path, peak
  EXPECT_EQ(trap.order(), 2);
  const oc::HermiteSimpsonCollocation hs(toy, everything(), kMesh);
  EXPECT_EQ(hs.nodes(), 7);
  EXPECT_EQ(hs.numVariables(), 7 * 3 + 2);
  EXPECT_EQ(hs.numConstraints(), 3 * 2 * 2 + 7 * 2);
  EXPECT_EQ(hs.order(), 4);
  EXPECT_EQ(hs.timeIndex(), 21);
  EXPECT_EQ(hs.peakIndex(), 22);

  // Bounds: x(0) fixed, x(T) fixed where given, T and s bounded.
  VectorXd lo(hs.numVariables()), hi(hs.numVariables());
  hs.variableBounds(lo, hi);
  EXPECT_EQ(lo.segment(0, 2), everything().initial_state);
  EXPECT_EQ(hi.segment(0, 2), everything().initial_state);
  EXPECT_EQ(lo(hs.stateIndex(6)), 1.0);
  EXPECT_EQ(hi(hs.stateIndex(6)), 1.0);
  EXPECT_EQ(lo(hs.stateIndex(6) + 1), -5.0);
  EXPECT_EQ(lo(hs.controlIndex(3)), -3.0);
  EXPECT_EQ(lo(hs.timeIndex()), 0.5);
  EXPECT_EQ(hi(hs.timeIndex()), 3.0);
  EXPECT_EQ(lo(hs.peakIndex()), 0.0);

  // Node times on the non-uniform mesh: fractions 1/4.5, 2/4.5, 1.5/4.5 of T = 1.5 (the guess).
  const VectorXd t = hs.nodeTimes(hs.initialGuess());
  ASSERT_EQ(t.size(), 7);
  EXPECT_NEAR(t(2), 1.5 / 4.5, 1e-15);
  EXPECT_NEAR(t(3), 1.5 * 2.0 / 4.5, 1e-15);
  EXPECT_NEAR(t(6), 1.5, 1e-15);
  const oc::Trajectory traj = hs.trajectory(hs.initialGuess());
  EXPECT_EQ(traj.node, (std::vector<int>{0, 1, 0, 1, 0, 1, 0}));
}

TEST(Transcription, LinearGuessAndGivenTrajectory) {
  const oc::testing::DoubleIntegrator di;
  oc::Problem p;
  p.initial_state = Eigen::Vector2d(0.0, 0.5);
  p.final_state = Eigen::Vector2d(2.0, kNaN);  // free final velocity takes the initial value
  p.duration = 2.0;
  const oc::HermiteSimpsonCollocation hs(di, p, 2);
  const VectorXd z = hs.initialGuess();
  for (int j = 0; j < hs.nodes(); ++j) {
    EXPECT_DOUBLE_EQ(z(hs.stateIndex(j)), 0.5 * j);
    EXPECT_DOUBLE_EQ(z(hs.stateIndex(j) + 1), 0.5);
    EXPECT_EQ(z(hs.controlIndex(j)), 0.0);
  }
  oc::Trajectory g;
  g.t = Eigen::Vector2d(0.0, 2.0);
  g.x = MatrixXd::Zero(2, 2);
  g.x(1, 1) = 4.0;
  g.u = MatrixXd::Constant(1, 2, 1.0);
  g.u(0, 1) = 3.0;
  const VectorXd zg = hs.initialGuess(g);
  EXPECT_DOUBLE_EQ(zg(hs.stateIndex(1) + 1), 1.0);  // t = 0.5
  EXPECT_DOUBLE_EQ(zg(hs.controlIndex(3)), 2.5);    // t = 1.5
  EXPECT_EQ(zg.segment(0, 2), p.initial_state);      // fixed values win
}

TEST(Transcription, ControlInterpolants) {
  const oc::testing::DoubleIntegrator di;
  oc::Problem p;
  p.initial_state = Eigen::Vector2d(0.0, 0.0);
  const oc::HermiteSimpsonCollocation hs(di, p, 2);
  const oc::TrapezoidalCollocation trap(di, p, 2);
  VectorXd z = VectorXd::Zero(hs.numVariables());
  for (int j = 0; j < hs.nodes(); ++j) z(hs.controlIndex(j)) = std::pow(0.25 * j, 2);  // u = t^2
  VectorXd u(1);
  for (double s : {0.0, 0.3, 0.5, 0.9, 1.0}) {
    hs.control(z, 1, s, u);
    EXPECT_NEAR(u(0), std::pow(0.5 + 0.5 * s, 2), 1e-15);
  }
  VectorXd zt = VectorXd::Zero(trap.numVariables());
  zt(trap.controlIndex(1)) = 2.0;
  zt(trap.controlIndex(2)) = 4.0;
  trap.control(zt, 1, 0.25, u);
  EXPECT_DOUBLE_EQ(u(0), 2.5);
}

TEST(Transcription, PathConstraintActsLikeTheSameStateBound) {
  // A path constraint g = v <= 1.2 and the state bound v <= 1.2 give the same optimum (the
  // unconstrained peak velocity of the rest-to-rest double integrator is 1.5).
  class Velocity : public oc::PathConstraint {
   public:
    int ng() const override { return 1; }
    void bounds(oc::VectorRef lo, oc::VectorRef hi) const override {
      lo(0) = -std::numeric_limits<double>::infinity();
      hi(0) = 1.2;
    }
    void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef&, oc::VectorRef g) const override { g(0) = x(1); }
    void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef&, oc::VectorRef g, oc::MatrixRef Gx,
                  oc::MatrixRef Gu) const override {
      g(0) = x(1);
      Gx << 0.0, 1.0;
      Gu.setZero();
    }
  } velocity;
  const oc::testing::DoubleIntegrator di;
  oc::Problem p;
  p.initial_state = Eigen::Vector2d(0.0, 0.0);
  p.final_state = Eigen::Vector2d(1.0, 0.0);
  const oc::HermiteSimpsonCollocation with_path(di, p, 10, &velocity);
  p.x_upper = Eigen::Vector2d(10.0, 1.2);
  const oc::HermiteSimpsonCollocation with_bound(di, p, 10);
  const oc::Result a = oc::solveIpopt(with_path, with_path.initialGuess());
  const oc::Result b = oc::solveIpopt(with_bound, with_bound.initialGuess());
  ASSERT_TRUE(a.success && b.success) << a.status << " " << b.status;
  EXPECT_GT(a.cost, 12.5);  // the limit costs effort
  EXPECT_NEAR(a.cost, b.cost, 1e-7);
  EXPECT_LE(a.trajectory.x.row(1).maxCoeff(), 1.2 + 1e-7);
  // The double integrator's Hessian is exact (it is linear); the path constraint's is the
  // interface's difference default, and the note names it.
  EXPECT_EQ(a.hessian, "exact cost; path-constraint second derivatives by central differences of the jacobian");
  EXPECT_EQ(b.hessian, "exact");
}

TEST(Transcription, RefusesBadInput) {
  const oc::testing::DoubleIntegrator di;
  oc::Problem p;
  p.initial_state = Eigen::Vector2d(0.0, 0.0);
  EXPECT_NO_THROW(oc::TrapezoidalCollocation(di, p, 3));
  EXPECT_THROW(oc::Mesh(0), std::invalid_argument);
  EXPECT_THROW(oc::Mesh(std::vector<double>{1.0, -1.0}), std::invalid_argument);
  oc::Problem q = p;
  q.initial_state = Eigen::Vector3d(0.0, 0.0, 0.0);
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  q = p;
  q.initial_state(1) = kNaN;
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  q = p;
  q.x_upper = Eigen::Vector2d(1.0, -1.0);  // x(0) outside
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  q = p;
  q.cost.effort = -1.0;
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  q = p;
  q.free_time = oc::FreeTime{2.0, 1.0};
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  q.free_time = oc::FreeTime{0.0, 1.0};  // h -> 0 would make the defect scaling 1/h blow up
  EXPECT_THROW(oc::TrapezoidalCollocation(di, q, 3), std::invalid_argument);
  const oc::TrapezoidalCollocation tr(di, p, 3);
  EXPECT_THROW(oc::solveIpopt(tr, VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(oc::hessianModeFromName("bfgs"), std::invalid_argument);
  EXPECT_THROW(oc::Transcription::methodFromName("euler"), std::invalid_argument);
  EXPECT_EQ(oc::Transcription::methodFromName(tr.name()), oc::Transcription::Method::Trapezoidal);
  // Options given as text take the type Ipopt registered: numbers written like integers work,
  // an unknown key or a value outside an option's range is refused before the solve.
  oc::IpoptOptions o;
  o.text_options = {{"max_cpu_time", "60"}, {"mu_init", "1"}, {"print_frequency_iter", "1"}, {"mu_strategy", "adaptive"}};
  EXPECT_TRUE(oc::solveIpopt(tr, tr.initialGuess(), o).success);
  for (const auto& [k, v] : std::vector<std::pair<std::string, std::string>>{
           {"bogus", "1"}, {"mu_init", "abc"}, {"mu_init", "-1"}, {"max_iter", "2.5"}, {"mu_strategy", "fast"}}) {
    o.text_options = {{k, v}};
    try {
      oc::solveIpopt(tr, tr.initialGuess(), o);
      ADD_FAILURE() << k << "=" << v << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(k), std::string::npos) << e.what();
    }
  }
}
