// The seed's MATLAB GetRates (tests/dynamics/seed_listing.hpp) against armopt's dynamics: the
// corrected listing is armopt's formulation, entry for entry; the listing as printed is not, and
// each of its three errata, left in alone, breaks either the agreement with the reduced path
// (aba) or the conservation of energy. docs/derivation.md, "Errata", describes each one.
//
// Tolerances:
// - Agreement of two direct solves of the same well-conditioned system: kappa(F) * eps. The seed's
//   F has kappa ~ 2e3 on these arms (checked below), so kappa * eps ~ 4e-13 and 1e-12 relative is
//   the level of a backward-stable solve; the measured agreement is 2e-14 at worst.
// - Entries of F and h computed in two ways: a few rounding errors of the largest term, 1e-13 of
//   the largest entry.
// - Energy: fixed-step RK4 with h = 1e-4 s for T = 1 s. Its global error is bounded by
//   T * omega^5 * h^4 (local error h^5 |x^(5)| / 120 <= (omega h)^5 |x| per step, over T/h steps,
//   with omega the fastest rate of the motion: here the largest joint speed seen, ~20 rad/s), i.e.
//   ~3e-10 of the kinetic energy. Exact dynamics conserve energy, so the corrected listing must
//   drift less than that; an erratum whose drift is far above it, and the same at h and 2h to
//   within the bound, changes the differential equation itself, not just its integration.

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "dynamics/factory.hpp"
#include "dynamics/seed_listing.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using armopt::dynamics::Data;
using armopt::dynamics::Model;
using Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;

using armopt::test::kEps;
constexpr double kSolveTol = 1e-12;  // see the header comment

enum class Erratum { Link2EulerInertia, Link3NewtonTranspose, PinFrame };
const Erratum kErrata[] = {Erratum::Link2EulerInertia, Erratum::Link3NewtonTranspose, Erratum::PinFrame};

const char* name(Erratum e) {
  switch (e) {
    case Erratum::Link2EulerInertia: return "link2_euler_inertia";
    case Erratum::Link3NewtonTranspose: return "link3_newton_transpose";
    case Erratum::PinFrame: return "pin_frame";
  }
  return "?";
}

// Every correction on except the one for `e`: that erratum alone is left in.
seed::SeedFixes onlyLeftIn(Erratum e) {
  seed::SeedFixes f = seed::SeedFixes::allFixed();
  if (e == Erratum::Link2EulerInertia) f.link2_euler_inertia = false;
  if (e == Erratum::Link3NewtonTranspose) f.link3_newton_transpose = false;
  if (e == Erratum::PinFrame) f.pin_frame = false;
  return f;
}

// tests/data/arm3_pins.json: the default arm with the pins of joints 2 and 3 moved along
// their axes (built here so the test does not depend on a file outside the repository).
Model arm3Pins() {
  Model m = armopt::dynamics::defaultArm();
  m.name = "arm3-pins";
  m.links[1].pin = Vector3d(0.25, 0.0, 0.5);
  m.links[2].pin = Vector3d(0.0, 0.25, 0.0);
  m.links[1].pin_given = m.links[2].pin_given = true;
  m.validate();
  return m;
}

// The default arm with joint 1's axis moved off frame 0's origin (a1 = (0.3, -0.2, 0), pin at
// a1): the same machine, translated. Its motion must equal the default arm's.
Model shiftedBase() {
  Model m = armopt::dynamics::defaultArm();
  m.name = "arm3-shifted";
  m.links[0].a = Vector3d(0.3, -0.2, 0.0);
  m.links[0].pin = m.links[0].a;
  m.validate();
  return m;
}

// A random 3-link arm with the seed's axes z, x, x: random prisms, joint locations, centre
// offsets and pins (along the axes), so that no term of F or h is hidden by a zero component.
Model randomArm(std::mt19937& gen) {
  std::uniform_real_distribution<double> len(0.05, 0.5), off(-0.3, 0.3), rho(1000.0, 8000.0), k(0.0, 0.5);
  Model m = armopt::dynamics::defaultArm();
  m.name = "random";
  m.friction = {k(gen)};
  for (auto& l : m.links) {
    l.density = rho(gen);
    l.size = Vector3d(len(gen), len(gen), len(gen));
    l.a = Vector3d(off(gen), off(gen), off(gen));
    l.b = Vector3d(off(gen), off(gen), off(gen));
    l.pin = l.a + off(gen) * l.axis;
    l.pin_given = true;
  }
  m.validate();
  return m;
}

struct State {
  Vector3d q, qd, u;
};

State randomState(std::mt19937& gen) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const double pi = std::numbers::pi;
  return {Vector3d(pi * U(gen), pi * U(gen), pi * U(gen)), Vector3d(3 * U(gen), 3 * U(gen), 3 * U(gen)),
          Vector3d(10 * U(gen), 10 * U(gen), 5 * U(gen))};
}

// A random state in which link 1 turns (|qd1| >= 1 rad/s) away from theta1 = 0 or pi
// (|sin q1| >= 1/2): there the link-3 Newton transpose erratum, which is
// (R_1in0 - R_1in0') wedge(w_01in1)^2 (b1 + a2), is not zero.
State randomTurningState(std::mt19937& gen) {
  State s = randomState(gen);
  std::uniform_real_distribution<double> angle(std::numbers::pi / 6, 5 * std::numbers::pi / 6), rate(1.0, 3.0);
  std::bernoulli_distribution sign(0.5);
  s.q(0) = (sign(gen) ? 1.0 : -1.0) * angle(gen);
  s.qd(0) = (sign(gen) ? 1.0 : -1.0) * rate(gen);
  return s;
}

// A number for RecordProperty (visible with --gtest_output=json).
std::string sci(double x) {
  std::ostringstream os;
  os.precision(3);
  os << std::scientific << x;
  return os.str();
}

double relErr(const Eigen::VectorXd& a, const Eigen::VectorXd& ref) { return (a - ref).norm() / ref.norm(); }

// The loads of the seed's gamma, (f_01, r_01, f_12, r_12, f_23, r_23), as one 15-vector.
Eigen::VectorXd seedLoads(const seed::Vec18& gamma) {
  Eigen::VectorXd y(15);
  for (int i = 0; i < 3; ++i) y.segment<5>(5 * i) = gamma.segment<5>(6 * i + 1);
  return y;
}
Eigen::VectorXd armoptLoads(const Data& d) {
  Eigen::VectorXd y(15);
  for (int i = 0; i < 3; ++i) {
    y.segment<3>(5 * i) = d.f[i];
    y.segment<2>(5 * i + 3) = d.r[i];
  }
  return y;
}

// Fixed-step RK4 of the seed's listing with u = 0 (friction set to zero by the caller). Returns
// max_t |E(t) - E(0)| / max_t KE(t), the drift relative to the kinetic energy scale (free of the
// potential energy's datum), and the largest joint speed seen.
struct Drift {
  double relative = 0.0;
  double omega_max = 0.0;
};
Drift energyDrift(const Model& model, const seed::Robot& robot, seed::SeedFixes fixes, const Vec6& x0, double h,
                  double T) {
  Data d(model);
  const Vector3d u = Vector3d::Zero();
  auto f = [&](const Vec6& x) {
    Vec6 dx;
    dx.head<3>() = x.tail<3>();
    dx.tail<3>() = seed::getRates(x.head<3>(), x.tail<3>(), u, robot, fixes);
    return dx;
  };
  auto kinetic = [&](const Vec6& x) { return armopt::dynamics::kineticEnergy(model, d, x.head<3>(), x.tail<3>()); };
  auto energy = [&](const Vec6& x) { return kinetic(x) + armopt::dynamics::potentialEnergy(model, d, x.head<3>()); };
  const double E0 = energy(x0);
  double ke_max = kinetic(x0), dE_max = 0.0, w_max = x0.tail<3>().cwiseAbs().maxCoeff();
  Vec6 x = x0;
  const long steps = std::lround(T / h);
  for (long s = 0; s < steps; ++s) {
    const Vec6 k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2), k4 = f(x + h * k3);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    ke_max = std::max(ke_max, kinetic(x));
    dE_max = std::max(dE_max, std::abs(energy(x) - E0));
    w_max = std::max(w_max, x.tail<3>().cwiseAbs().maxCoeff());
  }
  return {dE_max / ke_max, w_max};
}

// RK4's global error bound T * omega^5 * h^4 (header comment), relative to the state's scale.
double rk4Bound(double omega, double h, double T) { return T * std::pow(omega, 5) * std::pow(h, 4); }

// The entries where two matrices differ by more than `tol`, as (row, col) pairs.
std::vector<std::pair<int, int>> support(const Eigen::MatrixXd& D, double tol) {
  std::vector<std::pair<int, int>> s;
  for (int i = 0; i < D.rows(); ++i)
    for (int j = 0; j < D.cols(); ++j)
      if (std::abs(D(i, j)) > tol) s.emplace_back(i, j);
  return s;
}

}  // namespace

// (a) The corrected listing is the reduced-coordinate dynamics (aba) and the constraint
// formulation (constraintDynamics, accelerations and reaction loads) on random states of the
// default arm and of arm3_pins.
TEST(SeedListing, CorrectedEqualsAbaAndConstraintDynamics) {
  for (const Model& model : {armopt::dynamics::defaultArm(), arm3Pins()}) {
    SCOPED_TRACE(model.name);
    Data d(model);
    const seed::Robot robot = seed::robotFromModel(model);
    std::mt19937 gen(20240611);
    double worst_aba = 0.0, worst_cd = 0.0, worst_loads = 0.0, worst_kappa = 0.0;
    for (int t = 0; t < 200; ++t) {
      const State s = randomState(gen);
      seed::Vec18 gamma;
      const Vector3d qdd = seed::getRates(s.q, s.qd, s.u, robot, seed::SeedFixes::allFixed(), &gamma);
      const Eigen::VectorXd ref = armopt::dynamics::aba(model, d, s.q, s.qd, s.u);
      worst_aba = std::max(worst_aba, relErr(qdd, ref));
      const Eigen::VectorXd cd = armopt::dynamics::constraintDynamics(model, d, s.q, s.qd, s.u);
      worst_cd = std::max(worst_cd, relErr(qdd, cd));
      worst_loads = std::max(worst_loads, relErr(seedLoads(gamma), armoptLoads(d)));
      const seed::System sys = seed::assemble(s.q, s.qd, s.u, robot, seed::SeedFixes::allFixed());
      worst_kappa = std::max(worst_kappa, 1.0 / sys.F.partialPivLu().rcond());
    }
    // The tolerance is kappa * eps with room: keep the reasoning valid.
    EXPECT_LT(worst_kappa * kEps, 0.5 * kSolveTol) << "kappa(F) ~ " << worst_kappa;
    EXPECT_LT(worst_aba, kSolveTol);
    EXPECT_LT(worst_cd, kSolveTol);
    EXPECT_LT(worst_loads, kSolveTol);
    RecordProperty(model.name + "_kappa", sci(worst_kappa));
    RecordProperty(model.name + "_worst_vs_aba", sci(worst_aba));
    RecordProperty(model.name + "_worst_vs_constraintDynamics", sci(worst_cd));
    RecordProperty(model.name + "_worst_loads", sci(worst_loads));
  }
}

// The corrected F and h are armopt's dense system (assembleConstraintSystem), entry for entry, on
// random geometries with the seed's axes: the listing has no further errata in F or h than the
// three switched by SeedFixes (a wrong term would show in some entry for some geometry and state).
TEST(SeedListing, CorrectedSystemIsArmoptsDenseSystem) {
  std::mt19937 gen(7);
  for (int mi = 0; mi < 30; ++mi) {
    const Model model = randomArm(gen);
    Data d(model);
    const seed::Robot robot = seed::robotFromModel(model);
    for (int t = 0; t < 10; ++t) {
      const State s = randomState(gen);
      Eigen::MatrixXd F;
      Eigen::VectorXd h;
      armopt::dynamics::assembleConstraintSystem(model, d, s.q, s.qd, s.u, F, h);
      const seed::System sys = seed::assemble(s.q, s.qd, s.u, robot, seed::SeedFixes::allFixed());
      ASSERT_LE((sys.F - F).cwiseAbs().maxCoeff(), 1e-13 * F.cwiseAbs().maxCoeff()) << "model " << mi;
      ASSERT_LE((sys.h - h).cwiseAbs().maxCoeff(), 1e-13 * h.cwiseAbs().maxCoeff()) << "model " << mi;
      // And the solution, on a geometry the seed never had (random prisms can be thin, so the
      // tolerance follows this F's condition number).
      const Eigen::VectorXd ref = armopt::dynamics::aba(model, d, s.q, s.qd, s.u);
      const double tol = std::max(kSolveTol, 10.0 * kEps / sys.F.partialPivLu().rcond());
      ASSERT_LT(relErr(seed::getRates(s.q, s.qd, s.u, robot, seed::SeedFixes::allFixed()), ref), tol)
          << "model " << mi;
    }
  }
}

// Where the listing as printed differs from armopt's F and h: exactly the three places named in
// docs/derivation.md, each erratum in its own block and nowhere else.
//   rows: 0-2 link-1 Newton, 3-5 link-1 Euler, 6-8 link-2 Newton, 9-11 link-2 Euler,
//         12-14 link-3 Newton, 15-17 link-3 Euler;
//   columns: 0 thetadd_1, 1-3 f_01, 4-5 r_01, 6 thetadd_2, 7-9 f_12, ..., 12 thetadd_3, ...
TEST(SeedListing, ErrataAreExactlyTheNamedEntries) {
  struct Block {
    int r0, r1, c0, c1;  // inclusive
  };
  auto inside = [](const std::vector<std::pair<int, int>>& s, Block b) {
    return std::all_of(s.begin(), s.end(),
                       [&](auto rc) { return rc.first >= b.r0 && rc.first <= b.r1 && rc.second >= b.c0 && rc.second <= b.c1; });
  };
  const Block link2_euler_thdd2{9, 11, 6, 6}, link3_newton_h{12, 14, 0, 0}, link1_euler_f01{3, 5, 1, 3};
  std::mt19937 gen(11);
  for (int mi = 0; mi < 10; ++mi) {
    const Model model = mi == 0 ? armopt::dynamics::defaultArm() : randomArm(gen);
    Data d(model);
    const seed::Robot robot = seed::robotFromModel(model);
    for (int t = 0; t < 10; ++t) {
      const State s = randomTurningState(gen);
      Eigen::MatrixXd F;
      Eigen::VectorXd h;
      armopt::dynamics::assembleConstraintSystem(model, d, s.q, s.qd, s.u, F, h);
      const double tolF = 1e-13 * F.cwiseAbs().maxCoeff(), tolh = 1e-13 * h.cwiseAbs().maxCoeff();
      for (Erratum e : kErrata) {
        SCOPED_TRACE(name(e));
        const seed::System sys = seed::assemble(s.q, s.qd, s.u, robot, onlyLeftIn(e));
        const auto sF = support(sys.F - F, tolF);
        const auto sh = support(sys.h - h, tolh);
        switch (e) {
          case Erratum::Link2EulerInertia:
            EXPECT_FALSE(sF.empty());
            EXPECT_TRUE(inside(sF, link2_euler_thdd2));
            EXPECT_TRUE(sh.empty());
            break;
          case Erratum::Link3NewtonTranspose:
            EXPECT_TRUE(sF.empty());
            EXPECT_FALSE(sh.empty());
            EXPECT_TRUE(inside(sh, link3_newton_h));
            break;
          case Erratum::PinFrame:
            EXPECT_FALSE(sF.empty());
            EXPECT_TRUE(inside(sF, link1_euler_f01));
            EXPECT_TRUE(sh.empty());
            break;
        }
      }
      // The verbatim listing: the union of the three, nothing else.
      const seed::System verbatim = seed::assemble(s.q, s.qd, s.u, robot, seed::SeedFixes::none());
      for (auto [i, j] : support(verbatim.F - F, tolF))
        EXPECT_TRUE(inside({{i, j}}, link2_euler_thdd2) || inside({{i, j}}, link1_euler_f01)) << i << "," << j;
      EXPECT_TRUE(inside(support(verbatim.h - h, tolh), link3_newton_h));
    }
  }
}

// (b) The listing as printed is wrong by more than 100 %. Row 2 of tests/data/
// expected_arm3.csv (the arm horizontal, at rest, no torque: it falls) has
// qdd = (0, -26.454018454723602, 39.217943973273513); the printed listing makes link 3 fall the
// wrong way (qdd3 < 0). Over random states its error reaches several hundred per cent.
TEST(SeedErrata, VerbatimListingIsWrongByMoreThan100Percent) {
  const Model model = armopt::dynamics::defaultArm();
  const seed::Robot robot = seed::robotFromModel(model);
  const Vector3d zero = Vector3d::Zero();
  const Vector3d expected(0.0, -26.454018454723602, 39.217943973273513);
  const Vector3d fixed = seed::getRates(zero, zero, zero, robot, seed::SeedFixes::allFixed());
  const Vector3d verbatim = seed::getRates(zero, zero, zero, robot, seed::SeedFixes::none());
  EXPECT_LT(relErr(fixed, expected), kSolveTol);
  EXPECT_LT(verbatim(2), 0.0) << verbatim.transpose();
  EXPECT_GT(std::abs(verbatim(2) - expected(2)) / std::abs(expected(2)), 1.0) << verbatim.transpose();
  EXPECT_GT(relErr(verbatim, expected), 1.0) << verbatim.transpose();
  // The culprit at rest is the link-2 Euler inertia (the other two terms need motion or an
  // off-origin pin): with it alone left in, the same wrong answer.
  EXPECT_LT(relErr(seed::getRates(zero, zero, zero, robot, onlyLeftIn(Erratum::Link2EulerInertia)), verbatim),
            kSolveTol);

  Data d(model);
  std::mt19937 gen(3);
  double worst = 0.0;
  for (int t = 0; t < 200; ++t) {
    const State s = randomState(gen);
    const Eigen::VectorXd ref = armopt::dynamics::aba(model, d, s.q, s.qd, s.u);
    worst = std::max(worst, relErr(seed::getRates(s.q, s.qd, s.u, robot, seed::SeedFixes::none()), ref));
  }
  EXPECT_GT(worst, 1.0);
  RecordProperty("verbatim_at_row2", sci(verbatim(0)) + " " + sci(verbatim(1)) + " " + sci(verbatim(2)));
  RecordProperty("verbatim_worst_rel_err", sci(worst));
}

// (c) Each erratum alone, in states where its term matters, against aba: the corrected listing
// agrees to 1e-12 on the same states, the erratum is off by far more than 1e-6 on every one.
TEST(SeedErrata, EachErratumAloneBreaksAgreementWithAba) {
  // The pin term: p_01in0 - p_01in1 = a1 + b1 (pin = a1 + s z), and only its part off joint 1's
  // axis has a moment about that axis. On the seed's arm a1 + b1 is along z, so the erratum
  // changes only the reaction torque r_01 (next test); on the shifted arm it changes the motion.
  struct Case {
    Erratum e;
    Model model;
  };
  const Case cases[] = {{Erratum::Link2EulerInertia, armopt::dynamics::defaultArm()},
                        {Erratum::Link3NewtonTranspose, armopt::dynamics::defaultArm()},
                        {Erratum::PinFrame, shiftedBase()}};
  for (const Case& c : cases) {
    SCOPED_TRACE(name(c.e));
    Data d(c.model);
    const seed::Robot robot = seed::robotFromModel(c.model);
    std::mt19937 gen(99);
    std::vector<double> errs;
    for (int t = 0; t < 200; ++t) {
      const State s = randomTurningState(gen);
      const Eigen::VectorXd ref = armopt::dynamics::aba(c.model, d, s.q, s.qd, s.u);
      ASSERT_LT(relErr(seed::getRates(s.q, s.qd, s.u, robot, seed::SeedFixes::allFixed()), ref), kSolveTol);
      const double e = relErr(seed::getRates(s.q, s.qd, s.u, robot, onlyLeftIn(c.e)), ref);
      EXPECT_GT(e, 1e-6) << "state " << t;
      errs.push_back(e);
    }
    std::sort(errs.begin(), errs.end());
    EXPECT_GT(errs[errs.size() / 2], 1e-2) << "median";
    RecordProperty(std::string(name(c.e)) + "_rel_err_min_median_max",
                   sci(errs.front()) + " " + sci(errs[errs.size() / 2]) + " " + sci(errs.back()));
  }
}

// The link-3 transpose term vanishes where R_1in0 = R_1in0' (theta1 = 0) or where link 1 does not
// turn (thetadot1 = 0): there the erratum is invisible, which is what the state choice above avoids.
TEST(SeedErrata, Link3NewtonTransposeOnlyMattersWhenLink1TurnsAwayFromZero) {
  const Model model = armopt::dynamics::defaultArm();
  Data d(model);
  const seed::Robot robot = seed::robotFromModel(model);
  std::mt19937 gen(5);
  for (int t = 0; t < 50; ++t) {
    State s = randomTurningState(gen);
    State at_zero = s, still = s;
    at_zero.q(0) = 0.0;
    still.qd(0) = 0.0;
    for (const State& x : {at_zero, still}) {
      const Eigen::VectorXd ref = armopt::dynamics::aba(model, d, x.q, x.qd, x.u);
      EXPECT_LT(relErr(seed::getRates(x.q, x.qd, x.u, robot, onlyLeftIn(Erratum::Link3NewtonTranspose)), ref),
                kSolveTol);
    }
  }
}

// The pin erratum on the seed's own arm: the motion is right (pin and centre of link 1 on the z
// axis, so the wrong lever arm has no moment about the joint axis) but the reported reaction
// torque r_01 is not. And it makes the motion depend on where frame 0's origin is: the shifted
// arm (a translated copy of the default arm) must move exactly as the default arm does.
TEST(SeedErrata, PinFrameBreaksReactionsAndTranslationInvariance) {
  const Model model = armopt::dynamics::defaultArm(), shifted = shiftedBase();
  Data d(model);
  const seed::Robot robot = seed::robotFromModel(model), robot_shifted = seed::robotFromModel(shifted);
  const seed::SeedFixes pin_left_in = onlyLeftIn(Erratum::PinFrame);
  std::mt19937 gen(17);
  std::vector<double> r01_errs, shift_errs;
  for (int t = 0; t < 200; ++t) {
    const State s = randomState(gen);
    const Eigen::VectorXd ref = armopt::dynamics::constraintDynamics(model, d, s.q, s.qd, s.u);
    seed::Vec18 gamma;
    const Vector3d qdd = seed::getRates(s.q, s.qd, s.u, robot, pin_left_in, &gamma);
    EXPECT_LT(relErr(qdd, ref), kSolveTol);  // the motion of the seed's arm is unaffected ...
    r01_errs.push_back((gamma.segment<2>(4) - d.r[0]).norm() / d.r[0].norm());  // ... its r_01 is not
    // Translation invariance: corrected, the shifted arm moves as the default arm; not so with the erratum.
    EXPECT_LT(relErr(seed::getRates(s.q, s.qd, s.u, robot_shifted, seed::SeedFixes::allFixed()), ref), kSolveTol);
    shift_errs.push_back(relErr(seed::getRates(s.q, s.qd, s.u, robot_shifted, pin_left_in), ref));
  }
  std::sort(r01_errs.begin(), r01_errs.end());
  std::sort(shift_errs.begin(), shift_errs.end());
  EXPECT_GT(r01_errs[r01_errs.size() / 2], 1e-2) << "median relative error of r_01";
  EXPECT_GT(shift_errs[shift_errs.size() / 2], 1e-2) << "median relative error of qdd, shifted arm";
  EXPECT_GT(shift_errs.front(), 1e-6);
  RecordProperty("r01_rel_err_median", sci(r01_errs[r01_errs.size() / 2]));
  RecordProperty("shifted_qdd_rel_err_min_median", sci(shift_errs.front()) + " " + sci(shift_errs[shift_errs.size() / 2]));
}

// (c) Energy: with k = 0 and u = 0 the arm conserves energy. Integrated by RK4 for 1 s at
// h = 1e-4, the corrected listing keeps it to within RK4's error bound (and its drift falls as
// h^4: a 16th at half the step, the signature of truncation error); each erratum alone, and the
// verbatim listing, drift by many orders of magnitude more, by the same amount at h and 2h. The
// arm is the shifted one so that the pin term acts (it moves like the default arm when corrected).
TEST(SeedErrata, EachErratumBreaksEnergyConservation) {
  const Model model = shiftedBase();
  seed::Robot robot = seed::robotFromModel(model);
  robot.kfriction = 0.0;
  Vec6 x0;
  x0 << 0.3, -1.0, 2.0, 1.5, -2.0, 0.5;  // link 1 turning away from theta1 = 0: every term acts
  const double T = 1.0, h = 1e-4;

  const Drift ok = energyDrift(model, robot, seed::SeedFixes::allFixed(), x0, h, T);
  const Drift ok2 = energyDrift(model, robot, seed::SeedFixes::allFixed(), x0, 2 * h, T);
  const double bound = rk4Bound(ok.omega_max, h, T), bound2 = rk4Bound(ok2.omega_max, 2 * h, T);
  EXPECT_LT(ok.omega_max, 25.0);  // the scale the bound was reasoned with
  EXPECT_LT(ok.relative, bound);
  EXPECT_LT(ok2.relative, bound2);
  EXPECT_GT(ok2.relative, 4.0 * ok.relative) << "corrected drift should be RK4 truncation (ratio ~16)";
  RecordProperty("corrected_drift_h_2h_bound_h", sci(ok.relative) + " " + sci(ok2.relative) + " " + sci(bound));

  struct Run {
    std::string label;
    seed::SeedFixes fixes;
  };
  std::vector<Run> runs;
  for (Erratum e : kErrata) runs.push_back({name(e), onlyLeftIn(e)});
  runs.push_back({"verbatim", seed::SeedFixes::none()});
  for (const Run& r : runs) {
    SCOPED_TRACE(r.label);
    const Drift bad = energyDrift(model, robot, r.fixes, x0, h, T);
    const Drift bad2 = energyDrift(model, robot, r.fixes, x0, 2 * h, T);
    const double b = rk4Bound(std::max(bad.omega_max, bad2.omega_max), 2 * h, T);
    EXPECT_GT(bad.relative, 1e4 * b) << "drift " << bad.relative << " vs RK4 bound " << b;
    EXPECT_LT(std::abs(bad.relative - bad2.relative), b) << "the drift belongs to the equations, not to RK4";
    RecordProperty(r.label + "_drift_h_2h_bound_2h",
                   sci(bad.relative) + " " + sci(bad2.relative) + " " + sci(b));
  }
}
