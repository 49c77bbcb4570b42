// Physics that no comparison between formulations can show: the worked reference tables, statics,
// a closed-form pendulum, the pin's role, symmetries, energy balance and the reaction basis.
#include "factory.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/rnea.hpp"

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace armopt::dynamics;
using armopt::core::readCsv;
using armopt::core::Table;
using armopt::test::randomModel;
using armopt::test::randomState;
using armopt::test::scaleOf;
using armopt::test::sourcePath;
using armopt::test::State;

using armopt::test::kEps;
using armopt::test::kRel;
using armopt::test::maxAbs;

double totalMass(const Model& m) {
  double s = 0.0;
  for (const auto& l : m.links) s += l.mass();
  return s;
}

// An upper bound on the distance of any centre of mass from any joint (and from the origin).
double reach(const Model& m) {
  double s = 0.0;
  for (const auto& l : m.links) s += l.a.norm() + l.b.norm() + (l.pin - l.a).norm();
  return s;
}

std::vector<Model> randomModels(unsigned seed, int per_size) {
  std::vector<Model> out;
  std::mt19937 rng(seed);
  for (int n = 1; n <= 6; ++n)
    for (int k = 0; k < per_size; ++k) out.push_back(randomModel(n, rng));
  out.push_back(armopt::test::randomCoordinateAxisModel(4, rng));
  out.push_back(defaultArm());
  out.push_back(loadModel(sourcePath("tests/data/arm3_pins.json")));
  return out;
}

// ---- the worked reference tables ----

// The worked reference tables (states and expected accelerations and loads, computed outside
// armopt) are kept in tests/data.
std::string referenceFile(const std::string& name) { return sourcePath("tests/data/" + name); }

void checkReferenceTable(const std::string& model_path, const std::string& expected_name) {
  SCOPED_TRACE(expected_name);
  const Model m = loadModel(model_path);
  const int n = m.nq();
  const Table states = readCsv(referenceFile("states.csv"));
  const Table expected = readCsv(referenceFile(expected_name));
  ASSERT_EQ(states.rows(), expected.rows());
  ASSERT_GE(states.rows(), 5);
  const Eigen::MatrixXd Q = states.columns("q", n), QD = states.columns("qd", n), U = states.columns("u", n);
  for (int row = 0; row < states.rows(); ++row) {
    SCOPED_TRACE("states.csv line " + std::to_string(states.lineOf(row)));
    const Eigen::VectorXd q = Q.row(row).transpose(), qd = QD.row(row).transpose(), u = U.row(row).transpose();
    // Columns by name, so their order in the file does not matter.
    Eigen::VectorXd qdd_ref(n), loads_ref(5 * n);
    for (int i = 0; i < n; ++i) {
      const std::string j = std::to_string(i + 1);
      qdd_ref[i] = expected.column("qdd" + j)[row];
      loads_ref[5 * i + 0] = expected.column("f" + j + "_x")[row];
      loads_ref[5 * i + 1] = expected.column("f" + j + "_y")[row];
      loads_ref[5 * i + 2] = expected.column("f" + j + "_z")[row];
      loads_ref[5 * i + 3] = expected.column("r" + j + "_1")[row];
      loads_ref[5 * i + 4] = expected.column("r" + j + "_2")[row];
    }
    // The README asks for about 1e-12: both sides are direct double computations of a problem with
    // condition ~1e2, whose rounding is ~1e-14 of the largest entry.
    const double tol = 1e-12 * std::max(maxAbs(qdd_ref), maxAbs(loads_ref));
    Data d(m);
    const Eigen::VectorXd qdd = constraintDynamics(m, d, q, qd, u);
    Eigen::VectorXd loads(5 * n);
    for (int i = 0; i < n; ++i) {
      loads.segment<3>(5 * i) = d.f[i];
      loads.segment<2>(5 * i + 3) = d.r[i];
    }
    EXPECT_LE(maxAbs(qdd - qdd_ref), tol) << "qdd " << qdd.transpose() << "\nref " << qdd_ref.transpose();
    EXPECT_LE(maxAbs(loads - loads_ref), tol) << "loads " << loads.transpose() << "\nref   " << loads_ref.transpose();
    // The accelerations on their own scale too, and the other routes (ABA; RNEA's reactions).
    EXPECT_LE(maxAbs(qdd - qdd_ref), 1e-12 * scaleOf(qdd_ref));
    Data d2(m);
    const Eigen::VectorXd qdd_aba = aba(m, d2, q, qd, u);
    EXPECT_LE(maxAbs(qdd_aba - qdd_ref), 1e-12 * scaleOf(qdd_ref));
    inverseDynamics(m, d2, q, qd, qdd_ref);
    jointReactions(m, d2);
    for (int i = 0; i < n; ++i) {
      loads.segment<3>(5 * i) = d2.f[i];
      loads.segment<2>(5 * i + 3) = d2.r[i];
    }
    EXPECT_LE(maxAbs(loads - loads_ref), tol) << "rnea loads " << loads.transpose();
  }
}

TEST(Physics, ReproducesReferenceTableArm3) {
  checkReferenceTable(sourcePath("examples/models/arm3.json"), "expected_arm3.csv");
}

TEST(Physics, ReproducesReferenceTableArm3Pins) {
  checkReferenceTable(sourcePath("tests/data/arm3_pins.json"), "expected_arm3_pins.csv");
}

// ---- statics ----

TEST(Physics, StaticHoldingTorquesAndLoads) {
  int checked = 0;
  for (const Model& m : randomModels(3, 3)) {
    const int n = m.nq();
    SCOPED_TRACE(m.name + " n=" + std::to_string(n));
    std::mt19937 rng(static_cast<unsigned>(41 * n + checked));
    const double W = m.gravity * totalMass(m), L = reach(m);
    for (int k = 0; k < 3; ++k, ++checked) {
      const Eigen::VectorXd q = randomState(m, rng).q, zero = Eigen::VectorXd::Zero(n);
      Data d(m);
      // 1. At rest, inverse dynamics gives the gravity torques dV/dq.
      const Eigen::VectorXd ug = inverseDynamics(m, d, q, zero, zero);
      // Central differences of V: as a function of one q_j, every CoM height is c + A cos + B sin
      // with amplitude at most L (its distance from joint j's axis), so |V'''| <= W L and the
      // truncation error is at most h^2/6 W L; V itself (|V| <= W L) is summed with a rounding
      // error below 10 n eps W L, which the difference divides by h.
      const double h = 1e-4;
      const double tol_fd = h * h / 6.0 * W * L + 10.0 * n * kEps * W * L / h;
      for (int j = 0; j < n; ++j) {
        Eigen::VectorXd qp = q, qm = q;
        qp[j] += h;
        qm[j] -= h;
        const double dV = (potentialEnergy(m, d, qp) - potentialEnergy(m, d, qm)) / (2 * h);
        EXPECT_NEAR(ug[j], dV, tol_fd) << "joint " << j + 1;
      }
      // 2. Held by those torques, the arm does not accelerate (relative to the acceleration the
      // gravity torques would cause, M^-1 ug).
      Eigen::MatrixXd M;
      massMatrix(m, d, q, M);
      const double qdd_scale = std::max(1.0, maxAbs(M.partialPivLu().solve(ug)));
      const Eigen::VectorXd qdd = constraintDynamics(m, d, q, zero, ug);
      EXPECT_LE(maxAbs(qdd), kRel * qdd_scale) << qdd.transpose();
      // 3. The base joint carries the whole weight, straight up.
      EXPECT_NEAR(d.f[0].x(), 0.0, kRel * W);
      EXPECT_NEAR(d.f[0].y(), 0.0, kRel * W);
      EXPECT_NEAR(d.f[0].z(), W, kRel * W);
      // 4. Every joint: the load on the subtree i..n balances its weight. With P_i the pin in the
      // world, f_i = sum_k m_k g z0 and tau_i = sum_k (c_k - P_i) x m_k g z0, in frame i-1; its
      // component along the axis is the motor's (u_i) and the rest is r_i = S_i^T tau_i, so r holds
      // no torque about the axis: |tau|^2 = |r|^2 + u_i^2.
      forwardKinematics(m, d, q);
      for (int i = 0; i < n; ++i) {
        const Eigen::Matrix3d Rp = i == 0 ? Eigen::Matrix3d::Identity() : d.R_in0[i - 1];
        const Eigen::Vector3d op = i == 0 ? Eigen::Vector3d::Zero() : d.o_in0[i - 1];
        const Eigen::Vector3d P = op + Rp * m.links[i].pin;
        Eigen::Vector3d F = Eigen::Vector3d::Zero(), T = Eigen::Vector3d::Zero();
        for (int k = i; k < n; ++k) {
          const Eigen::Vector3d wk(0, 0, m.links[k].mass() * m.gravity);
          F += wk;
          T += (d.o_in0[k] - P).cross(wk);
        }
        const Eigen::Vector3d f_exp = Rp.transpose() * F, tau = Rp.transpose() * T;
        const Eigen::Vector2d r_exp = reactionBasis(m.links[i].axis).transpose() * tau;
        EXPECT_LE((d.f[i] - f_exp).lpNorm<Eigen::Infinity>(), kRel * W) << "f" << i + 1;
        EXPECT_LE((d.r[i] - r_exp).lpNorm<Eigen::Infinity>(), kRel * W * L) << "r" << i + 1;
        EXPECT_NEAR(m.links[i].axis.dot(tau), ug[i], kRel * W * L) << "axial torque, joint " << i + 1;
        EXPECT_NEAR(tau.squaredNorm(), d.r[i].squaredNorm() + ug[i] * ug[i], 4 * kRel * W * W * L * L) << i + 1;
      }
    }
  }
  EXPECT_GE(checked, 60);
}

// ---- one link: the compound pendulum in closed form ----

TEST(Physics, OneLinkIsTheCompoundPendulum) {
  // A single prism about a horizontal axis sigma*e_x or sigma*e_y through a, CoM at R b. With
  // theta = sigma q (Rot(sigma e, q) = Rot(e, sigma q)):
  //   axis x: Rb = (bx, by c - bz s, by s + bz c), V = m g (az + by s + bz c),
  //           dV/dq = sigma m g (by c - bz s), inertia about the axis J_xx + m (by^2 + bz^2);
  //   axis y: Rb = (bx c + bz s, by, -bx s + bz c), V = m g (az - bx s + bz c),
  //           dV/dq = -sigma m g (bx c + bz s), inertia J_yy + m (bx^2 + bz^2);
  //   qdd = (u - k qd - dV/dq) / inertia.
  // Loads, in the world (frame 0): with rho = R b, w = axis qd, al = axis qdd, the CoM accelerates
  // at al x rho + w x (w x rho), so f = m (that + g z0); Euler about the CoM,
  // J_w al + w x J_w w = tau_P + (P - c) x f, gives the torque about the pin P.
  // Tolerance: a few dozen flops on each side, so rounding ~ 1e-15 of the terms; 1e-12 of them.
  std::mt19937 rng(5);
  int checked = 0;
  for (int axis_kind = 0; axis_kind < 4; ++axis_kind) {
    const bool about_x = axis_kind < 2;
    const double sigma = axis_kind % 2 == 0 ? 1.0 : -1.0;
    for (int variant = 0; variant < 3; ++variant) {
      Model m;
      m.name = "pendulum";
      m.friction = {armopt::test::uniform(rng, 0.0, 1.0)};
      Link l;
      l.density = armopt::test::uniform(rng, 1000, 8000);
      l.size = armopt::test::uniformVector(rng, 0.05, 0.5);
      l.axis = sigma * (about_x ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
      l.a = armopt::test::uniformVector(rng, -0.5, 0.5);
      l.b = armopt::test::uniformVector(rng, -0.5, 0.5);
      l.pin = l.a + armopt::test::uniform(rng, -0.3, 0.3) * l.axis;
      l.pin_given = true;
      m.links = {l};
      m.validate();
      const double mass = l.density * l.size.prod(), g = m.gravity, k = m.friction[0];
      const Eigen::Vector3d s2 = l.size.cwiseAbs2();
      const Eigen::Vector3d Jd = mass / 12.0 * Eigen::Vector3d(s2.y() + s2.z(), s2.x() + s2.z(), s2.x() + s2.y());
      for (int st = 0; st < 4; ++st, ++checked) {
        const double q = armopt::test::uniform(rng, -3.1, 3.1), qd = armopt::test::uniform(rng, -3, 3);
        const double u = armopt::test::uniform(rng, -1, 1) * mass * g * l.b.norm();
        const double th = sigma * q, c = std::cos(th), s = std::sin(th);
        const Eigen::Vector3d& b = l.b;
        double dV, inertia;
        Eigen::Vector3d rho;
        if (about_x) {
          rho = {b.x(), b.y() * c - b.z() * s, b.y() * s + b.z() * c};
          dV = sigma * mass * g * (b.y() * c - b.z() * s);
          inertia = Jd.x() + mass * (b.y() * b.y() + b.z() * b.z());
        } else {
          rho = {b.x() * c + b.z() * s, b.y(), -b.x() * s + b.z() * c};
          dV = -sigma * mass * g * (b.x() * c + b.z() * s);
          inertia = Jd.y() + mass * (b.x() * b.x() + b.z() * b.z());
        }
        const double qdd_exp = (u - k * qd - dV) / inertia;
        const double qdd_tol = 1e-12 * (std::abs(u) + std::abs(k * qd) + std::abs(dV)) / inertia;
        const Eigen::VectorXd Q = Eigen::VectorXd::Constant(1, q), QD = Eigen::VectorXd::Constant(1, qd),
                              U = Eigen::VectorXd::Constant(1, u);
        Data d(m);
        EXPECT_NEAR(aba(m, d, Q, QD, U)[0], qdd_exp, qdd_tol) << "aba, axis " << l.axis.transpose();
        EXPECT_NEAR(constraintDynamics(m, d, Q, QD, U)[0], qdd_exp, qdd_tol) << "constraint";
        // Loads.
        const Eigen::Vector3d w = l.axis * qd, al = l.axis * qdd_exp;
        const Eigen::Vector3d f_exp = mass * (al.cross(rho) + w.cross(w.cross(rho)) + Eigen::Vector3d(0, 0, g));
        const Eigen::Matrix3d R = Eigen::AngleAxisd(th, l.axis * sigma).toRotationMatrix();
        const Eigen::Matrix3d Jw = R * Jd.asDiagonal() * R.transpose();
        const Eigen::Vector3d P = l.pin, C = l.a + rho;
        const Eigen::Vector3d tau = Jw * al + w.cross(Jw * w) - (P - C).cross(f_exp);
        const double fscale = mass * (g + std::abs(qdd_exp) * rho.norm() + qd * qd * rho.norm());
        const double tscale = fscale * (rho.norm() + (P - l.a).norm()) + Jd.maxCoeff() * (std::abs(qdd_exp) + qd * qd);
        EXPECT_LE((d.f[0] - f_exp).lpNorm<Eigen::Infinity>(), 1e-12 * fscale) << d.f[0].transpose() << " vs " << f_exp.transpose();
        const Eigen::Vector2d r_exp = reactionBasis(l.axis).transpose() * tau;
        EXPECT_LE((d.r[0] - r_exp).lpNorm<Eigen::Infinity>(), 1e-12 * tscale) << d.r[0].transpose() << " vs " << r_exp.transpose();
        // The torque about the axis is the motor's, net of friction: none of it is in r.
        EXPECT_NEAR(l.axis.dot(tau), u - k * qd, 1e-12 * tscale);
      }
    }
  }
  EXPECT_EQ(checked, 48);
}

// ---- the pin ----

TEST(Physics, PinsAlongTheAxisChangeOnlyTheReactionTorques) {
  // Moving pin_i to pin_i + s axis_i changes the torque about it by (P - P') x f = -s axis x f, so
  // r_i' = r_i - s S^T (axis x f_i), and nothing else (qdd, f) changes.
  std::mt19937 rng(17);
  int changed = 0;
  for (const Model& m : randomModels(23, 2)) {
    const int n = m.nq();
    SCOPED_TRACE(m.name + " n=" + std::to_string(n));
    Model moved = m;
    std::vector<double> shift(n);
    for (int i = 0; i < n; ++i) {
      shift[i] = armopt::test::uniform(rng, -0.5, 0.5);
      moved.links[i].pin = m.links[i].pin + shift[i] * m.links[i].axis;
      moved.links[i].pin_given = true;
    }
    moved.validate();
    for (int k = 0; k < 3; ++k) {
      const State s = randomState(m, rng);
      Data d0(m), d1(moved);
      const Eigen::VectorXd qdd0 = constraintDynamics(m, d0, s.q, s.qd, s.u);
      const Eigen::VectorXd qdd1 = constraintDynamics(moved, d1, s.q, s.qd, s.u);
      EXPECT_LE(maxAbs(qdd1 - qdd0), kRel * scaleOf(qdd0));
      double lscale = 0.0;
      for (int i = 0; i < n; ++i) lscale = std::max({lscale, d0.f[i].cwiseAbs().maxCoeff(), d0.r[i].cwiseAbs().maxCoeff()});
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d& axis = m.links[i].axis;
        EXPECT_LE((d1.f[i] - d0.f[i]).lpNorm<Eigen::Infinity>(), kRel * lscale) << "f" << i + 1;
        const Eigen::Vector2d predicted = d0.r[i] - shift[i] * reactionBasis(axis).transpose() * axis.cross(d0.f[i]);
        EXPECT_LE((d1.r[i] - predicted).lpNorm<Eigen::Infinity>(), kRel * lscale) << "r" << i + 1;
        if ((d1.r[i] - d0.r[i]).norm() > 1e-3 * lscale) ++changed;
      }
    }
  }
  EXPECT_GT(changed, 50);  // the pins do change the reported torques
}

// ---- symmetries ----

TEST(Physics, NegatedAxisWithNegatedCoordinateMirrorsTheMotion) {
  // Rot(-axis, -q) = Rot(axis, q): negating joint j's axis together with q_j, qd_j and u_j is the
  // same machine in the same state, so qdd_j flips sign, the rest and every f stay. The reaction
  // basis of -axis is [e_y e_z] again for +-x (docs/formats.md: either sign), and for a general axis
  // e1' = unit(-axis x c) = -e1, e2' = (-axis) x e1' = e2: r_1 flips, r_2 stays.
  std::mt19937 rng(29);
  int coordinate = 0, general = 0;
  for (const Model& m : randomModels(31, 2)) {
    const int n = m.nq();
    for (int j = 0; j < n; ++j) {
      SCOPED_TRACE(m.name + " n=" + std::to_string(n) + " joint " + std::to_string(j + 1));
      Model mirrored = m;
      mirrored.links[j].axis = -m.links[j].axis;
      mirrored.validate();
      const bool isCoord = (m.links[j].axis.array().abs() == 1.0).any();
      (isCoord ? coordinate : general)++;
      const State s = randomState(m, rng);
      State t = s;
      t.q[j] = -s.q[j];
      t.qd[j] = -s.qd[j];
      t.u[j] = -s.u[j];
      Data d0(m), d1(mirrored);
      const Eigen::VectorXd qdd0 = constraintDynamics(m, d0, s.q, s.qd, s.u);
      Eigen::VectorXd qdd1 = constraintDynamics(mirrored, d1, t.q, t.qd, t.u);
      qdd1[j] = -qdd1[j];
      EXPECT_LE(maxAbs(qdd1 - qdd0), kRel * scaleOf(qdd0));
      Data d2(mirrored);
      Eigen::VectorXd qdd2 = aba(mirrored, d2, t.q, t.qd, t.u);
      qdd2[j] = -qdd2[j];
      EXPECT_LE(maxAbs(qdd2 - qdd0), kRel * scaleOf(qdd0));
      double lscale = 0.0;
      for (int i = 0; i < n; ++i) lscale = std::max({lscale, d0.f[i].cwiseAbs().maxCoeff(), d0.r[i].cwiseAbs().maxCoeff()});
      for (int i = 0; i < n; ++i) {
        EXPECT_LE((d1.f[i] - d0.f[i]).lpNorm<Eigen::Infinity>(), kRel * lscale) << "f" << i + 1;
        Eigen::Vector2d r = d1.r[i];
        if (i == j && !isCoord) r[0] = -r[0];
        EXPECT_LE((r - d0.r[i]).lpNorm<Eigen::Infinity>(), kRel * lscale) << "r" << i + 1;
      }
    }
  }
  EXPECT_GT(coordinate, 5);
  EXPECT_GT(general, 5);
}

TEST(Physics, TurningAVerticalBaseJointRotatesTheWorldLoads) {
  // With joint 1 about +-z, q1 -> q1 + t turns the whole arm about a vertical line, which gravity
  // does not see: qdd and every load in frames 1..n-1 stay; f_1 and the torque at pin 1 (frame 0)
  // turn by Rz(sigma t), and with S_1 = [e_x e_y] so does r_1 in its plane.
  std::mt19937 rng(37);
  int checked = 0, index = 0, down = 0;
  for (Model m : randomModels(41, 2)) {
    const int n = m.nq();
    const double sigma = index++ % 2 == 0 ? 1.0 : -1.0;
    down += sigma < 0;
    Link& l = m.links[0];
    const double s_pin = (l.pin - l.a).norm();
    l.axis = Eigen::Vector3d(0, 0, sigma);
    l.pin = l.a + s_pin * l.axis;
    m.validate();
    SCOPED_TRACE(m.name + " n=" + std::to_string(n));
    for (int k = 0; k < 2; ++k, ++checked) {
      const State s = randomState(m, rng);
      const double t = armopt::test::uniform(rng, -3, 3);
      State s1 = s;
      s1.q[0] += t;
      Data d0(m), d1(m);
      const Eigen::VectorXd qdd0 = constraintDynamics(m, d0, s.q, s.qd, s.u);
      const Eigen::VectorXd qdd1 = constraintDynamics(m, d1, s1.q, s1.qd, s1.u);
      EXPECT_LE(maxAbs(qdd1 - qdd0), kRel * scaleOf(qdd0));
      double lscale = 0.0;
      for (int i = 0; i < n; ++i) lscale = std::max({lscale, d0.f[i].cwiseAbs().maxCoeff(), d0.r[i].cwiseAbs().maxCoeff()});
      const Eigen::Matrix3d Rz = Eigen::AngleAxisd(sigma * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      EXPECT_LE((d1.f[0] - Rz * d0.f[0]).lpNorm<Eigen::Infinity>(), kRel * lscale);
      EXPECT_LE((d1.r[0] - Rz.topLeftCorner<2, 2>() * d0.r[0]).lpNorm<Eigen::Infinity>(), kRel * lscale);
      for (int i = 1; i < n; ++i) {
        EXPECT_LE((d1.f[i] - d0.f[i]).lpNorm<Eigen::Infinity>(), kRel * lscale) << "f" << i + 1;
        EXPECT_LE((d1.r[i] - d0.r[i]).lpNorm<Eigen::Infinity>(), kRel * lscale) << "r" << i + 1;
      }
    }
  }
  EXPECT_EQ(checked, 30);
  EXPECT_GE(down, 7);  // both signs of the vertical axis
}

// ---- energy ----

TEST(Physics, PowerBalance) {
  // d/dt (T + V) = qd^T (u - k qd): the only power in or out is the motors' and friction's. The
  // time derivative of E(q, qd) along the motion is its directional derivative along (qd, qdd),
  // taken by central differences; as in test_formulations.cpp, |D(2h) - D(h)| bounds the
  // truncation error and the rounding of E (sums of |E| <= |T| + W L terms, ~10 n eps each) is
  // divided by h. A wrong qdd (a missing Coriolis term, say) changes the power by O(|qd^T M dqdd|).
  std::mt19937 rng(43);
  for (const Model& m : randomModels(47, 2)) {
    const int n = m.nq();
    SCOPED_TRACE(m.name + " n=" + std::to_string(n));
    for (int k = 0; k < 3; ++k) {
      const State s = randomState(m, rng);
      Data d(m);
      const Eigen::VectorXd qdd = aba(m, d, s.q, s.qd, s.u);
      auto E = [&](double e) {
        const Eigen::VectorXd q = s.q + e * s.qd, qd = s.qd + e * qdd;
        return kineticEnergy(m, d, q, qd) + potentialEnergy(m, d, q);
      };
      auto D = [&](double h) { return (E(h) - E(-h)) / (2 * h); };
      const double h = 1e-5;
      Eigen::VectorXd k_(n);
      for (int i = 0; i < n; ++i) k_[i] = m.frictionOf(i);
      const double power = s.qd.dot(s.u - k_.cwiseProduct(s.qd));
      const double Escale = kineticEnergy(m, d, s.q, s.qd) + m.gravity * totalMass(m) * reach(m);
      const double tol = 2 * std::abs(D(2 * h) - D(h)) + 10.0 * n * kEps * Escale / h;
      EXPECT_NEAR(D(h), power, tol);
    }
  }
}

// ---- the reaction basis ----

void expectBasisValid(const Eigen::Vector3d& axis) {
  const Eigen::Matrix<double, 3, 2> S = reactionBasis(axis);
  EXPECT_LE((S.transpose() * S - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 4 * kEps) << axis.transpose();
  EXPECT_LE((S.transpose() * axis).cwiseAbs().maxCoeff(), 4 * kEps) << axis.transpose();
  // Right-handed: (e1, e2, axis).
  EXPECT_NEAR(S.col(0).cross(S.col(1)).dot(axis), 1.0, 4 * kEps) << axis.transpose();
}

TEST(Physics, ReactionBasisCoordinateAxesExactly) {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(), ez = Eigen::Vector3d::UnitZ();
  struct Want {
    Eigen::Vector3d axis, e1, e2;
  };
  const std::vector<Want> wants = {{ez, ex, ey}, {-ez, ex, ey}, {ex, ey, ez}, {-ex, ey, ez}, {ey, ez, ex}, {-ey, ez, ex}};
  for (const auto& w : wants) {
    const Eigen::Matrix<double, 3, 2> S = reactionBasis(w.axis);
    EXPECT_EQ(S.col(0), w.e1) << "axis " << w.axis.transpose();
    EXPECT_EQ(S.col(1), w.e2) << "axis " << w.axis.transpose();
    // Orthonormal and perpendicular (for either sign: handedness is not asked of these).
    EXPECT_EQ(S.transpose() * S, Eigen::Matrix2d::Identity());
    EXPECT_EQ(S.transpose() * w.axis, Eigen::Vector2d::Zero());
  }
}

TEST(Physics, ReactionBasisGeneralAxes) {
  std::mt19937 rng(53);
  std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d(1, 1, 0).normalized(), Eigen::Vector3d(0, 1, -2).normalized(),
                                       Eigen::Vector3d(-3, 0.1, 1).normalized(), Eigen::Vector3d(1e-3, 1, 0).normalized()};
  for (int k = 0; k < 200; ++k) axes.push_back(armopt::test::randomUnitVector(rng));
  for (const auto& axis : axes) {
    expectBasisValid(axis);
    // c: the coordinate axis least aligned with the axis; e1 = unit(axis x c), e2 = axis x e1.
    int c = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(axis[i]) < std::abs(axis[c])) c = i;
    const Eigen::Vector3d e1 = axis.cross(Eigen::Vector3d::Unit(c)).normalized(), e2 = axis.cross(e1);
    const Eigen::Matrix<double, 3, 2> S = reactionBasis(axis);
    EXPECT_LE((S.col(0) - e1).cwiseAbs().maxCoeff(), 4 * kEps) << axis.transpose();
    EXPECT_LE((S.col(1) - e2).cwiseAbs().maxCoeff(), 4 * kEps) << axis.transpose();
    // e1 is perpendicular to c (it is built from axis x c).
    EXPECT_LE(std::abs(S(c, 0)), 4 * kEps) << axis.transpose();
  }
  // A worked case: axis (1,1,0)/sqrt2, c = z: e1 = (1,-1,0)/sqrt2, e2 = axis x e1 = (0,0,-1).
  const Eigen::Matrix<double, 3, 2> S = reactionBasis(Eigen::Vector3d(1, 1, 0).normalized());
  EXPECT_LE((S.col(0) - Eigen::Vector3d(1, -1, 0) / std::sqrt(2.0)).norm(), 4 * kEps);
  EXPECT_LE((S.col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 4 * kEps);
}

}  // namespace
