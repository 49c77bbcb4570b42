// A faithful C++/Eigen transcription of the seed's MATLAB function GetRates (seed document
// "Homework 6 Solution", problem 2, hw6.m), kept in the
// tests as a witness: with every erratum corrected it must reproduce armopt's aba() and
// constraintDynamics(); with the errata left in (SeedFixes{} = the listing as printed) it must
// not. docs/derivation.md, section "Errata", explains each switch.
//
// What is transcribed as printed, and what is only a printing or OCR artifact:
// - The OCR of the seed reads the digit 1 as the letter l in several names: `R_lin0` (GetR's
//   output), `o_lin0`, `p_0lin0` (= robot.p_01in0), `p_0lin1` (= p_01in1), `w_0lin1` (= w_01in1).
//   Each pair is one variable: the listing defines `w_0lin1` and then uses `w_01in1`, defines
//   `p_0lin0` and uses `p_01in0`; MATLAB would stop with "undefined variable" otherwise. They are
//   spelled here with the digit.
// - Long lines of the listing are wrapped in the printout without MATLAB's `...` (e.g.
//   "o_3in0 = robot.a1 +" / "R_1in0*(...)", "-" / "R_2in1'*S12" inside F, "-" /
//   "wedge(w_01in1)*J_1in1*w_01in1;" inside h). Taken literally, a line break inside [ ] would be
//   a row separator; they are read as the continuations they obviously are.
// - "-1/m3*R_2in0 z32;" (no comma) is legal MATLAB: a space separates columns inside [ ].
// - gamma = inv(F)*h is done with an LU factorization with partial pivoting (the same solution,
//   without forming the inverse).
// - The listing hard-codes g = 9.81 and the axes z, x, x (GetR, z_0in0, x_1in1, x_2in2, S01, S12,
//   S23, t01, t12, t23); Robot carries g so that a Model's gravity can be used, and
//   robotFromModel refuses a model with other axes.
// - Inputs u1, u2, u3 are passed as one vector u; the listing's first output (thetadot, returned
//   unchanged) is dropped.
//
// The three errata of the listing (checked line by line against armopt's dense F and h by
// test_seed_errata.cpp, SeedListing.ErrataAreExactlyTheNamedEntries):
//   link2_euler_inertia    F, link-2 Euler rows, column thetadd_2: `x_1in1` must be J_2in2*x_1in1;
//   link3_newton_transpose h, link-3 Newton rows: `R_1in0'*wedge(w_01in1)^2*(b1+a2)` must be
//                          R_1in0*...;
//   pin_frame              F, link-1 Euler rows, column f_01: `-wedge(p_01in0)*R_1in0'` must use
//                          p_01in1 (the pin about link 1's centre of mass, in frame 1), which the
//                          listing computes (as p_0lin1) and never uses.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <cmath>
#include <stdexcept>
#include <string>

namespace seed {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
// The 18 x 18 system in dynamic-size storage: the same equations, and no fully unrolled
// fixed-size LU to compile (that instantiation cost this test file ~10 s of build).
using Mat18 = Eigen::MatrixXd;
using Vec18 = Eigen::VectorXd;

// Each flag switches one correction on; SeedFixes{} is the verbatim listing, allFixed() the
// corrected one.
struct SeedFixes {
  bool link2_euler_inertia = false;     // F(link-2 Euler, thetadd_2): x_1in1 -> J_2in2*x_1in1
  bool link3_newton_transpose = false;  // h(link-3 Newton): R_1in0'*wedge(w)^2*(b1+a2) -> R_1in0*...
  bool pin_frame = false;               // F(link-1 Euler, f_01): wedge(p_01in0) -> wedge(p_01in1)

  static SeedFixes none() { return {}; }
  static SeedFixes allFixed() { return {true, true, true}; }
};

// The listing's `robot` structure, reduced to what GetRates reads.
struct Robot {
  Vec3 a1 = Vec3::Zero(), b1 = Vec3::Zero(), a2 = Vec3::Zero(), b2 = Vec3::Zero(),
       a3 = Vec3::Zero(), b3 = Vec3::Zero();
  double m1 = 0.0, m2 = 0.0, m3 = 0.0;  // robot.link1.m, ...
  Mat3 J_1in1 = Mat3::Zero(), J_2in2 = Mat3::Zero(), J_3in3 = Mat3::Zero();  // robot.link1.J_in1, ...
  double kfriction = 0.0;               // robot.kfriction (one k for every joint)
  // Pin locations, each in the frame of the link before the joint, about that frame's origin:
  // robot.p_01in0 (printed p_0lin0), robot.p_12in1, robot.p_23in2.
  Vec3 p_01in0 = Vec3::Zero(), p_12in1 = Vec3::Zero(), p_23in2 = Vec3::Zero();
  double g = 9.81;  // hard-coded in the listing
};

// The seed's robot from an armopt model (3 links with axes z, x, x and one friction coefficient).
// armopt's pin is already "in frame i-1 about frame i-1's origin", which is the seed's p.
inline Robot robotFromModel(const armopt::dynamics::Model& model) {
  if (model.nq() != 3) throw std::invalid_argument("seed::robotFromModel: the listing has exactly 3 links");
  const Vec3 axes[3] = {Vec3::UnitZ(), Vec3::UnitX(), Vec3::UnitX()};
  for (int i = 0; i < 3; ++i)
    if ((model.links[i].axis - axes[i]).norm() > 1e-15)
      throw std::invalid_argument("seed::robotFromModel: the listing hard-codes the axes z, x, x; link " +
                                  std::to_string(i + 1) + " differs");
  if (model.frictionPerJoint())
    throw std::invalid_argument("seed::robotFromModel: the listing has one friction coefficient");
  const auto& L = model.links;
  Robot r;
  r.a1 = L[0].a; r.b1 = L[0].b;
  r.a2 = L[1].a; r.b2 = L[1].b;
  r.a3 = L[2].a; r.b3 = L[2].b;
  // GetmJ: m = rho*dx*dy*dz; J = m/12*diag([dy^2+dz^2; dx^2+dz^2; dx^2+dy^2]).
  auto getmJ = [](const armopt::dynamics::Link& l, double& m, Mat3& J) {
    const double dx = l.size.x(), dy = l.size.y(), dz = l.size.z();
    m = l.density * dx * dy * dz;
    J = m / 12 * Vec3(dy * dy + dz * dz, dx * dx + dz * dz, dx * dx + dy * dy).asDiagonal();
  };
  getmJ(L[0], r.m1, r.J_1in1);
  getmJ(L[1], r.m2, r.J_2in2);
  getmJ(L[2], r.m3, r.J_3in3);
  r.kfriction = model.frictionOf(0);
  r.p_01in0 = L[0].pin;
  r.p_12in1 = L[1].pin;
  r.p_23in2 = L[2].pin;
  r.g = model.gravity;
  return r;
}

// function [R_1in0, R_2in1, R_3in2] = GetR(theta)   (printed "R_lin0")
inline void GetR(const Vec3& theta, Mat3& R_1in0, Mat3& R_2in1, Mat3& R_3in2) {
  const double s1 = std::sin(theta(0)), c1 = std::cos(theta(0));
  const double s2 = std::sin(theta(1)), c2 = std::cos(theta(1));
  const double s3 = std::sin(theta(2)), c3 = std::cos(theta(2));
  R_1in0 << c1, -s1, 0,
            s1, c1, 0,
            0, 0, 1;
  R_2in1 << 1, 0, 0,
            0, c2, -s2,
            0, s2, c2;
  R_3in2 << 1, 0, 0,
            0, c3, -s3,
            0, s3, c3;
}

// function a_hat = wedge(a)
inline Mat3 wedge(const Vec3& a) {
  Mat3 a_hat;
  a_hat << 0, -a(2), a(1),
           a(2), 0, -a(0),
           -a(1), a(0), 0;
  return a_hat;
}

// The F and h that GetRates builds, unknowns ordered as the listing's gamma:
// [thetadd_1, f_01 (3), r_01 (2), thetadd_2, f_12 (3), r_12 (2), thetadd_3, f_23 (3), r_23 (2)].
struct System {
  Mat18 F = Mat18::Zero(18, 18);
  Vec18 h = Vec18::Zero(18);
};

inline System assemble(const Vec3& theta, const Vec3& thetadot, const Vec3& u, const Robot& robot,
                       SeedFixes fixes) {
  const double u1 = u(0), u2 = u(1), u3 = u(2);

  // Get all required R matrices
  Mat3 R_1in0, R_2in1, R_3in2;
  GetR(theta, R_1in0, R_2in1, R_3in2);
  const Mat3 R_2in0 = R_1in0 * R_2in1;
  const Mat3 R_3in0 = R_2in0 * R_3in2;
  const Mat3 R_3in1 = R_2in1 * R_3in2;

  const Vec3 a1 = robot.a1, b1 = robot.b1, a2 = robot.a2, b2 = robot.b2, a3 = robot.a3, b3 = robot.b3;

  // Get all coordinate frame position vectors
  const Vec3 o_1in0 = a1 + R_1in0 * b1;
  const Vec3 o_2in1 = a2 + R_2in1 * b2;
  const Vec3 o_3in2 = a3 + R_3in2 * b3;

  const Vec3 p_01in0 = robot.p_01in0;  // printed "p_0lin0 = robot.p_0lin0;"
  const Vec3 p_12in1 = robot.p_12in1;
  const Vec3 p_23in2 = robot.p_23in2;
  const Vec3 p_01in1 = R_1in0.transpose() * (p_01in0 - o_1in0);  // printed "p_0lin1"; unused by F as printed
  const Vec3 p_12in2 = R_2in1.transpose() * (p_12in1 - o_2in1);
  const Vec3 p_23in3 = R_3in2.transpose() * (p_23in2 - o_3in2);

  const double k = robot.kfriction;
  const double g = robot.g;  // m/s/s

  // Define the constant Matrices
  const Vec3 z_0in0(0, 0, 1);
  const Vec3 x_1in1(1, 0, 0);
  const Vec3 x_2in2(1, 0, 0);
  Eigen::Matrix<double, 3, 2> S01, S12, S23;
  S01 << 1, 0, 0, 1, 0, 0;
  S12 << 0, 0, 1, 0, 0, 1;
  S23 << 0, 0, 1, 0, 0, 1;
  const Vec3 t01(0, 0, 1);
  const Vec3 t12(1, 0, 0);
  const Vec3 t23(1, 0, 0);

  // Calculate angular rates
  const Vec3 w_01in1 = z_0in0 * thetadot(0);  // printed "w_0lin1 = ..."; used as w_01in1
  const Vec3 w_12in2 = x_1in1 * thetadot(1);
  const Vec3 w_23in3 = x_2in2 * thetadot(2);
  const Vec3 w_02in2 = R_2in1.transpose() * w_01in1 + w_12in2;
  const Vec3 w_03in3 = R_3in1.transpose() * w_01in1 + R_3in2.transpose() * w_12in2 + w_23in3;
  const Vec3 w_12in1 = R_2in1 * w_12in2;  // computed by the listing, not used
  (void)w_12in1;
  const Vec3 w_13in3 = R_3in2.transpose() * w_12in2 + w_23in3;

  const double m1 = robot.m1, m2 = robot.m2, m3 = robot.m3;
  const Mat3 J_1in1 = robot.J_1in1, J_2in2 = robot.J_2in2, J_3in3 = robot.J_3in3;

  const Mat3 z33 = Mat3::Zero();
  const Vec3 z31 = Vec3::Zero();
  const Eigen::Matrix<double, 3, 2> z32 = Eigen::Matrix<double, 3, 2>::Zero();
  const Mat3 eye3 = Mat3::Identity();

  const Vec3 alpha = -(R_1in0 * wedge(b1 + a2) + R_2in0 * wedge(b2) * R_2in1.transpose()) * z_0in0;
  const Vec3 beta = -(R_1in0 * wedge(b1 + a2) + R_2in0 * wedge(b2 + a3) * R_2in1.transpose() +
                      R_3in0 * wedge(b3) * R_3in1.transpose()) * z_0in0;
  const Vec3 lambda = -(R_2in0 * wedge(b2 + a3) + R_3in0 * wedge(b3) * R_3in2.transpose()) * x_1in1;

  // Erratum: link-1 Euler row, column f_01 (printed "-wedge(p_01in0)*R_1in0'").
  const Vec3 p_link1_row = fixes.pin_frame ? p_01in1 : p_01in0;
  // Erratum: link-2 Euler row, column thetadd_2 (printed "x_1in1").
  const Vec3 col_thdd2_link2_euler = fixes.link2_euler_inertia ? Vec3(J_2in2 * x_1in1) : x_1in1;

  System s;
  Mat18& F = s.F;
  // clang-format off
  F << -R_1in0*wedge(b1)*z_0in0, -1/m1*eye3, z32, z31, 1/m1*R_1in0, z32, z31, z33, z32,
       J_1in1*z_0in0, -wedge(p_link1_row)*R_1in0.transpose(), -R_1in0.transpose()*S01, z31, wedge(p_12in1), S12, z31, z33, z32,

       alpha, z33, z32, -R_2in0*wedge(b2)*x_1in1, -1/m2*R_1in0, z32, z31, 1/m2*R_2in0, z32,
       J_2in2*R_2in1.transpose()*z_0in0, z33, z32, col_thdd2_link2_euler, -wedge(p_12in2)*R_2in1.transpose(), -R_2in1.transpose()*S12, z31, wedge(p_23in2), S23,

       beta, z33, z32, lambda, z33, z32, -R_3in0*wedge(b3)*x_2in2, -1/m3*R_2in0, z32,
       J_3in3*R_3in1.transpose()*z_0in0, z33, z32, J_3in3*R_3in2.transpose()*x_1in1, z33, z32, J_3in3*x_2in2, -wedge(p_23in3)*R_3in2.transpose(), -R_3in2.transpose()*S23;
  // clang-format on

  // Erratum: link-3 Newton row (printed "- R_1in0'*wedge(w_01in1)^2*(b1+a2)").
  const Mat3 R_1in0_link3_row = fixes.link3_newton_transpose ? R_1in0 : Mat3(R_1in0.transpose());
  const Mat3 W1 = wedge(w_01in1), W2 = wedge(w_02in2), W3 = wedge(w_03in3);

  Vec18& h = s.h;
  h << -R_1in0*W1*W1*b1 - z_0in0*g,
       R_1in0.transpose()*t01*(u1 - k*thetadot(0)) - t12*(u2 - k*thetadot(1)) - W1*J_1in1*w_01in1,

       -R_1in0*W1*W1*(b1 + a2) - R_2in0*W2*W2*b2
           - R_2in0*wedge(b2)*R_2in1.transpose()*wedge(R_2in1*w_12in2)*w_01in1 - z_0in0*g,
       J_2in2*R_2in1.transpose()*wedge(R_2in1*w_12in2)*w_01in1 - W2*J_2in2*w_02in2
           + R_2in1.transpose()*t12*(u2 - k*thetadot(1)) - t23*(u3 - k*thetadot(2)),

       -z_0in0*g - R_1in0_link3_row*W1*W1*(b1 + a2) - R_2in0*W2*W2*(b2 + a3)
           - R_3in0*W3*W3*b3
           - R_2in0*wedge(b2 + a3)*R_2in1.transpose()*wedge(R_2in1*w_12in2)*w_01in1
           - R_3in0*wedge(b3)*R_3in1.transpose()*wedge(R_3in1*w_13in3)*w_01in1
           - R_3in0*wedge(b3)*R_3in2.transpose()*wedge(R_3in2*w_23in3)*w_12in2,
       R_3in2.transpose()*t23*(u3 - k*thetadot(2)) - W3*J_3in3*w_03in3
           + J_3in3*R_3in1.transpose()*wedge(R_3in1*w_13in3)*w_01in1
           + J_3in3*R_3in2.transpose()*wedge(R_3in2*w_23in3)*w_12in2;
  return s;
}

// function [thetadot, thetadotdot] = GetRates(theta, thetadot, u1, u2, u3, robot)
// Returns thetadotdot = [gamma(1); gamma(7); gamma(13)] (MATLAB's 1-based indices); gamma, when
// asked for, receives the whole solution of F gamma = h.
inline Vec3 getRates(const Vec3& theta, const Vec3& thetadot, const Vec3& u, const Robot& robot,
                     SeedFixes fixes, Vec18* gamma_out = nullptr) {
  const System s = assemble(theta, thetadot, u, robot, fixes);
  const Vec18 gamma = s.F.partialPivLu().solve(s.h);  // gamma = inv(F)*h
  if (gamma_out) *gamma_out = gamma;
  return Vec3(gamma(0), gamma(6), gamma(12));
}

}  // namespace seed
