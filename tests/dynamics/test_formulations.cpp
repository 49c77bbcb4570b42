// The formulations of the dynamics agree with each other and with an independent reference.
//
// - aba (articulated-body algorithm, reduced coordinates) == constraintDynamics (the seed's F g = h
//   with the reaction loads as unknowns, solved by structured elimination);
// - constraintDynamics == a plain dense LU solve of assembleConstraintSystem's F, h (all of gamma);
// - the reaction loads of constraintDynamics == those recovered by jointReactions after RNEA;
// - inverseDynamics o aba = identity and aba o inverseDynamics = identity;
// - massMatrix is symmetric positive definite and M qdd + b = u - k qd;
// - aba == Lagrange's equations in the world frame with exact (Jet) derivatives
//   (lagrange_reference.hpp, which shares no code with the library's algorithms);
// - aba and constraintDynamics run with DataTpl<ceres::Jet> and their derivatives with respect to q
//   match central differences of the double versions.
//
// This is the only test file that instantiates ceres::Jet (one type, Jet<double, 6>), to keep the
// compile time of the suite down.
//
// Tolerances. Every comparison here is between two direct (non-iterative) double computations of
// the same quantity, so the only discrepancy is rounding: a backward-stable solve of a system with
// condition number kappa has a forward error of about kappa * c * n * eps relative to the solution's
// scale. The factory keeps kappa(M) below kMaxCondition (asserted below, so the assumption cannot
// silently break), which gives kappa * 6 * 6 * eps ~ 1e4 * 36 * 2.2e-16 ~ 1e-10 at worst and
// ~1e-13 typically; hence 1e-10 relative to max(1, |qdd|_inf), and to the largest load for loads.
#include "factory.hpp"
#include "lagrange_reference.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/rnea.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include <algorithm>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace armopt::dynamics;
using armopt::test::namedModels;
using armopt::test::randomModel;
using armopt::test::randomState;
using armopt::test::scaleOf;
using armopt::test::State;

using armopt::test::kEps;
using armopt::test::kRel;                // see the header comment
using armopt::test::maxAbs;
constexpr double kMaxCondition = 1e4;    // assumed by kRel; asserted on every case

struct Case {
  std::string label;
  Model model;
  State state;
};

// Every named model with several random states, plus random chains of 1..6 links over several
// seeds. Some states are special: zero velocity, zero torque, q = 0 (links aligned with the
// coordinate axes, where the reaction basis and the geometry are least generic).
std::vector<Case> sweep() {
  std::vector<Case> cases;
  auto addStates = [&](const std::string& name, const Model& m, unsigned seed, int count) {
    std::mt19937 rng(seed);
    for (int k = 0; k < count; ++k) {
      State s = randomState(m, rng);
      if (k == 1) s.qd.setZero();
      if (k == 2) s.u.setZero();
      if (k == 3) s.q.setZero();
      cases.push_back({name + " state " + std::to_string(k), m, s});
    }
  };
  unsigned seed = 1;
  for (const auto& nm : namedModels()) addStates(nm.name, nm.model, seed++, 5);
  for (int n = 1; n <= 6; ++n)
    for (unsigned s = 0; s < 6; ++s) {
      std::mt19937 rng(100 * n + s);
      const Model m = randomModel(n, rng);
      addStates("random n=" + std::to_string(n) + " seed " + std::to_string(s), m, 7919 * n + s, 4);
    }
  return cases;
}

const std::vector<Case>& cases() {
  static const std::vector<Case> c = sweep();
  return c;
}


// For RecordProperty: the margins below the tolerances show in the XML report (--gtest_output).
std::string scientific(double x) {
  std::ostringstream os;
  os << std::scientific << std::setprecision(2) << x;
  return os.str();
}

// The 5n reaction loads (f_i, r_i), in gamma's order without the accelerations.
Eigen::VectorXd loadsOf(const Data& d) {
  Eigen::VectorXd y(5 * d.n);
  for (int i = 0; i < d.n; ++i) {
    y.segment<3>(5 * i) = d.f[i];
    y.segment<2>(5 * i + 3) = d.r[i];
  }
  return y;
}

double conditionOf(const Eigen::MatrixXd& M) {
  return M.lpNorm<Eigen::Infinity>() * M.inverse().lpNorm<Eigen::Infinity>();
}

TEST(Formulations, SweepCoversEveryKindOfModel) {
  // Guards the sweep itself: it must hold 1..6 links, coordinate and general axes, pins, and both
  // kinds of friction, or the tests below would silently cover less.
  bool nq[7] = {}, coord = false, general = false, pin = false, shared = false, perJoint = false;
  for (const auto& c : cases()) {
    nq[c.model.nq()] = true;
    for (const auto& l : c.model.links) {
      const bool isCoord = (l.axis.array().abs() == 1.0).any();
      coord |= isCoord;
      general |= !isCoord;
      pin |= (l.pin - l.a).norm() > 1e-3;
    }
    shared |= !c.model.frictionPerJoint();
    perJoint |= c.model.frictionPerJoint();
  }
  for (int n = 1; n <= 6; ++n) EXPECT_TRUE(nq[n]) << n << " links missing";
  EXPECT_TRUE(coord && general && pin && shared && perJoint);
  EXPECT_GE(cases().size(), 150u);
}

TEST(Formulations, FactoryModelsAreWellConditioned) {
  // The precondition of kRel (see the header comment).
  double worst = 0.0;
  for (const auto& c : cases()) {
    Data d(c.model);
    Eigen::MatrixXd M;
    massMatrix(c.model, d, c.state.q, M);
    const double kappa = conditionOf(M);
    worst = std::max(worst, kappa);
    EXPECT_LT(kappa, kMaxCondition) << c.label;
  }
  RecordProperty("worst_condition", scientific(worst));
}

TEST(Formulations, AbaEqualsConstraintDynamics) {
  double worst = 0.0;
  for (const auto& c : cases()) {
    Data d1(c.model), d2(c.model);
    const Eigen::VectorXd qdd_aba = aba(c.model, d1, c.state.q, c.state.qd, c.state.u);
    const Eigen::VectorXd qdd_con = constraintDynamics(c.model, d2, c.state.q, c.state.qd, c.state.u);
    const double err = maxAbs(qdd_aba - qdd_con) / scaleOf(qdd_aba);
    worst = std::max(worst, err);
    EXPECT_LE(err, kRel) << c.label << "\n aba " << qdd_aba.transpose() << "\n con " << qdd_con.transpose();
  }
  RecordProperty("worst_relative_error", scientific(worst));
}

TEST(Formulations, ConstraintDynamicsSolvesTheDenseSystem) {
  for (const auto& c : cases()) {
    const int n = c.model.nq();
    Data d(c.model);
    Eigen::MatrixXd F;
    Eigen::VectorXd h;
    assembleConstraintSystem(c.model, d, c.state.q, c.state.qd, c.state.u, F, h);
    ASSERT_EQ(F.rows(), 6 * n);
    ASSERT_EQ(F.cols(), 6 * n);
    ASSERT_EQ(h.size(), 6 * n);
    const Eigen::VectorXd gamma = F.partialPivLu().solve(h);
    constraintDynamics(c.model, d, c.state.q, c.state.qd, c.state.u);
    Eigen::VectorXd qdd_dense(n), loads_dense(5 * n);
    for (int i = 0; i < n; ++i) {
      qdd_dense[i] = gamma[6 * i];
      loads_dense.segment<5>(5 * i) = gamma.segment<5>(6 * i + 1);
    }
    const Eigen::VectorXd loads = loadsOf(d);
    EXPECT_LE(maxAbs(d.qdd - qdd_dense) / scaleOf(d.qdd), kRel) << c.label;
    EXPECT_LE(maxAbs(loads - loads_dense) / scaleOf(loads), kRel)
        << c.label << "\n structured " << loads.transpose() << "\n dense      " << loads_dense.transpose();
    // The structured solution satisfies F gamma = h to rounding of the terms: |F| |gamma| + |h|
    // scales the rows, taken per 3-vector equation (Newton's rows of link i, Euler's rows of link
    // i) since the components of one vector equation mix under rotation and the two equations carry
    // different units.
    Eigen::VectorXd g(6 * n);
    for (int i = 0; i < n; ++i) {
      g[6 * i] = d.qdd[i];
      g.segment<5>(6 * i + 1) = loads.segment<5>(5 * i);
    }
    const Eigen::VectorXd rowScale = F.cwiseAbs() * g.cwiseAbs() + h.cwiseAbs();
    const Eigen::VectorXd residual = F * g - h;
    for (int k = 0; k < 6 * n; ++k) {
      const double scale = rowScale.segment<3>(3 * (k / 3)).maxCoeff();
      EXPECT_LE(std::abs(residual[k]), kRel * scale) << c.label << " row " << k;
    }
  }
}

TEST(Formulations, ReactionsEqualRneaReactions) {
  for (const auto& c : cases()) {
    Data d1(c.model), d2(c.model);
    const Eigen::VectorXd qdd = constraintDynamics(c.model, d1, c.state.q, c.state.qd, c.state.u);
    const Eigen::VectorXd loads = loadsOf(d1);
    const Eigen::VectorXd u = inverseDynamics(c.model, d2, c.state.q, c.state.qd, qdd);
    jointReactions(c.model, d2);
    const Eigen::VectorXd loads_rnea = loadsOf(d2);
    const double scale = std::max(maxAbs(loads), maxAbs(loads_rnea));
    EXPECT_LE(maxAbs(loads - loads_rnea), kRel * scale)
        << c.label << "\n constraint " << loads.transpose() << "\n rnea       " << loads_rnea.transpose();
    EXPECT_LE(maxAbs(u - c.state.u), kRel * std::max(1.0, maxAbs(c.state.u))) << c.label;
  }
}

TEST(Formulations, InverseAndForwardDynamicsAreInverses) {
  for (const auto& c : cases()) {
    Data d(c.model);
    // inverse o forward: u -> qdd -> u.
    const Eigen::VectorXd qdd = aba(c.model, d, c.state.q, c.state.qd, c.state.u);
    const Eigen::VectorXd u = inverseDynamics(c.model, d, c.state.q, c.state.qd, qdd);
    EXPECT_LE(maxAbs(u - c.state.u), kRel * std::max(1.0, maxAbs(c.state.u))) << c.label;
    // forward o inverse: qdd -> u -> qdd, from an arbitrary acceleration.
    std::mt19937 rng(static_cast<unsigned>(c.label.size() * 31 + c.model.nq()));
    const Eigen::VectorXd qdd0 = 10.0 * Eigen::VectorXd::NullaryExpr(c.model.nq(), [&] {
      return armopt::test::uniform(rng, -1.0, 1.0);
    });
    const Eigen::VectorXd u0 = inverseDynamics(c.model, d, c.state.q, c.state.qd, qdd0);
    const Eigen::VectorXd qdd1 = aba(c.model, d, c.state.q, c.state.qd, u0);
    EXPECT_LE(maxAbs(qdd1 - qdd0), kRel * scaleOf(qdd0)) << c.label;
  }
}

TEST(Formulations, MassMatrixAndBiasReproduceTheDynamics) {
  for (const auto& c : cases()) {
    const int n = c.model.nq();
    Data d(c.model);
    Eigen::MatrixXd M;
    massMatrix(c.model, d, c.state.q, M);
    ASSERT_EQ(M.rows(), n);
    ASSERT_EQ(M.cols(), n);
    // Symmetric (to rounding of its largest entry) and positive definite.
    EXPECT_LE((M - M.transpose()).cwiseAbs().maxCoeff(), 8 * kEps * M.cwiseAbs().maxCoeff()) << c.label;
    const Eigen::LLT<Eigen::MatrixXd> llt(M);
    EXPECT_EQ(llt.info(), Eigen::Success) << c.label << "\n" << M;
    // Column j of M is the torque an acceleration e_j needs at rest without gravity's part:
    // inverseDynamics(q, 0, e_j) - inverseDynamics(q, 0, 0).
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    const Eigen::VectorXd g = inverseDynamics(c.model, d, c.state.q, zero, zero);
    for (int j = 0; j < n; ++j) {
      const Eigen::VectorXd e_j = Eigen::VectorXd::Unit(n, j);  // a VectorXd: one instantiation only
      const Eigen::VectorXd col = inverseDynamics(c.model, d, c.state.q, zero, e_j) - g;
      EXPECT_LE(maxAbs(col - M.col(j)), kRel * std::max(maxAbs(g), M.cwiseAbs().maxCoeff())) << c.label << " col " << j;
    }
    // M qdd + b = u - k qd with b = inverseDynamics(q, qd, 0) - k qd.
    Eigen::VectorXd k(n);
    for (int i = 0; i < n; ++i) k[i] = c.model.frictionOf(i);
    const Eigen::VectorXd b = inverseDynamics(c.model, d, c.state.q, c.state.qd, zero) - k.cwiseProduct(c.state.qd);
    const Eigen::VectorXd qdd = aba(c.model, d, c.state.q, c.state.qd, c.state.u);
    const Eigen::VectorXd lhs = M * qdd + b, rhs = c.state.u - k.cwiseProduct(c.state.qd);
    const double scale = std::max({1.0, maxAbs(c.state.u), maxAbs(b), maxAbs(M * qdd)});
    EXPECT_LE(maxAbs(lhs - rhs), kRel * scale) << c.label;
    // Kinetic energy is 1/2 qd^T M qd (a sum of positive terms: relative rounding only).
    const double T = kineticEnergy(c.model, d, c.state.q, c.state.qd);
    EXPECT_NEAR(T, 0.5 * c.state.qd.dot(M * c.state.qd), 1e-12 * std::max(1.0, T)) << c.label;
  }
}

// ---- the independent reference: Lagrange's equations with exact Jet derivatives ----

TEST(Formulations, AbaEqualsLagrangianReference) {
  double worst = 0.0;
  for (const auto& c : cases()) {
    const int n = c.model.nq();
    Data d(c.model);
    const Eigen::VectorXd qdd = aba(c.model, d, c.state.q, c.state.qd, c.state.u);
    const Eigen::VectorXd ref = armopt::test::lagrange::forwardDynamics(c.model, c.state.q, c.state.qd, c.state.u);
    const double err = maxAbs(qdd - ref) / scaleOf(ref);
    worst = std::max(worst, err);
    EXPECT_LE(err, kRel) << c.label << "\n aba      " << qdd.transpose() << "\n lagrange " << ref.transpose();
    // The pieces, for a diagnosis when the sum disagrees: M, and the bias b.
    const auto terms = armopt::test::lagrange::lagrangeTerms(c.model, c.state.q, c.state.qd);
    Eigen::MatrixXd M;
    massMatrix(c.model, d, c.state.q, M);
    EXPECT_LE((M - terms.M).cwiseAbs().maxCoeff(), kRel * terms.M.cwiseAbs().maxCoeff()) << c.label;
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    Eigen::VectorXd kqd(n);
    for (int i = 0; i < n; ++i) kqd[i] = c.model.frictionOf(i) * c.state.qd[i];
    const Eigen::VectorXd b = inverseDynamics(c.model, d, c.state.q, c.state.qd, zero) - kqd;
    EXPECT_LE(maxAbs(b - terms.bias), kRel * std::max(1.0, maxAbs(terms.bias))) << c.label;
    const Eigen::VectorXd grav = inverseDynamics(c.model, d, c.state.q, zero, zero);
    EXPECT_LE(maxAbs(grav - terms.gravity), kRel * std::max(1.0, maxAbs(terms.gravity))) << c.label;
  }
  RecordProperty("worst_relative_error", scientific(worst));
}

TEST(Formulations, LagrangianReferenceIsNotTrivial) {
  // Guards the reference against agreeing vacuously: on a model and state with velocity, the
  // velocity-product part of its bias is far from zero, and it changes qdd.
  const Model m = defaultArm();
  Eigen::VectorXd q(3), qd(3), u(3);
  q << 0.3, -1.0, 2.0;
  qd << 1.0, -2.0, 0.5;
  u << 3.0, -4.0, 1.0;
  const auto moving = armopt::test::lagrange::lagrangeTerms(m, q, qd);
  const auto still = armopt::test::lagrange::lagrangeTerms(m, q, Eigen::VectorXd::Zero(3));
  EXPECT_GT(maxAbs(moving.bias - still.bias), 1.0);
  EXPECT_LE(maxAbs(still.bias - still.gravity), 1e-12 * maxAbs(still.gravity));
}

// ---- Jet compile-and-run: derivatives with respect to q against central differences ----

using Jet = armopt::test::lagrange::Jet;
using VecJ = Eigen::Matrix<Jet, Eigen::Dynamic, 1>;

// Outputs of one forward-dynamics call flattened: qdd (aba), then qdd, f, r (constraintDynamics).
template <class S>
Eigen::Matrix<S, Eigen::Dynamic, 1> outputs(const Model& m, DataTpl<S>& d, const Eigen::Matrix<S, Eigen::Dynamic, 1>& q,
                                            const Eigen::VectorXd& qd, const Eigen::VectorXd& u) {
  const int n = m.nq();
  Eigen::Matrix<S, Eigen::Dynamic, 1> out(7 * n);
  out.head(n) = aba(m, d, q, qd, u);
  out.segment(n, n) = constraintDynamics(m, d, q, qd, u);
  for (int i = 0; i < n; ++i) {
    out.template segment<3>(2 * n + 5 * i) = d.f[i];
    out.template segment<2>(2 * n + 5 * i + 3) = d.r[i];
  }
  return out;
}

TEST(Formulations, JetDerivativesMatchCentralDifferences) {
  // Central differences D(h) = (f(q + h e_j) - f(q - h e_j)) / 2h have truncation error
  // h^2/6 f''' + O(h^4) and rounding error ~ delta_f / h (delta_f: rounding of one evaluation).
  // Since D(2h) - D(h) = h^2/2 f''' + O(h^4), |D(2h) - D(h)| bounds the truncation error of D(h)
  // three times over; the rounding term uses delta_f = kRel * scale (the accuracy established
  // above). A wrong derivative (a missed term) is off by O(|df/dq|), orders above this.
  const double h = 1e-4;
  int checked = 0;
  for (const auto& nm : namedModels(11)) {
    const Model& m = nm.model;
    const int n = m.nq();
    std::mt19937 rng(static_cast<unsigned>(n * 17 + nm.name.size()));
    for (int k = 0; k < 2; ++k) {
      const State s = randomState(m, rng);
      DataTpl<Jet> dj(m);
      VecJ qj(n);
      for (int i = 0; i < n; ++i) qj[i] = Jet(s.q[i], i);
      const VecJ yj = outputs<Jet>(m, dj, qj, s.qd, s.u);
      Data d(m);
      const Eigen::VectorXd y0 = outputs<double>(m, d, s.q, s.qd, s.u);
      const double yscale = scaleOf(y0.head(2 * n)), lscale = scaleOf(y0.tail(5 * n));
      for (int r = 0; r < y0.size(); ++r) {
        const double sc = r < 2 * n ? yscale : lscale;
        // The Jet's value part is the same computation in the same arithmetic.
        EXPECT_NEAR(yj[r].a, y0[r], kRel * sc) << nm.name << " output " << r;
      }
      for (int j = 0; j < n; ++j) {
        auto D = [&](double step) {
          Eigen::VectorXd qp = s.q, qm = s.q;
          qp[j] += step;
          qm[j] -= step;
          Data dp(m), dm(m);
          return Eigen::VectorXd((outputs<double>(m, dp, qp, s.qd, s.u) - outputs<double>(m, dm, qm, s.qd, s.u)) /
                                 (2 * step));
        };
        const Eigen::VectorXd Dh = D(h), D2h = D(2 * h);
        for (int r = 0; r < y0.size(); ++r) {
          const double sc = r < 2 * n ? yscale : lscale;
          const double tol = 2.0 * std::abs(D2h[r] - Dh[r]) + 2.0 * kRel * sc / h;
          EXPECT_NEAR(yj[r].v[j], Dh[r], tol) << nm.name << " d output " << r << " / d q" << j + 1;
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

}  // namespace
