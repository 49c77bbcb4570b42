// Tests of the arm simulator (simulate.hpp): time grid, validation, conservation laws of the
// frictionless arm, zero-order-hold inputs, noise statistics, RK4 against DOPRI5, CSV output.
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/simulate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>
#include <string>
#include <unistd.h>

namespace ad = armopt::dynamics;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

VectorXd swingState() {
  VectorXd x0(6);
  x0 << 0.3, -0.5, 2.0, 1.0, -2.0, 0.5;
  return x0;
}

ad::Model frictionless() {
  ad::Model m = ad::defaultArm();
  m.friction = {0.0};
  return m;
}

// Expects `f` to throw std::invalid_argument whose message contains `part`.
template <class F>
void expectInvalid(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << part << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

double totalEnergy(const ad::Model& model, ad::Data& data, const VectorXd& q, const VectorXd& qd) {
  return ad::kineticEnergy(model, data, q, qd) + ad::potentialEnergy(model, data, q);
}

// Angular momentum about the world z axis (joint 1's axis, through the origin):
// L_z = sum_i [m_i (o_i x v_i)_z + (R_i^0 J_i w_i)_z], v_i = R_i^0 (CoM velocity in frame i).
// `magnitude` receives the sum of the terms' absolute values: the scale against which the
// rounding and integration errors of L_z are judged.
double angularMomentumZ(const ad::Model& model, ad::Data& data, const VectorXd& q, const VectorXd& qd,
                        double* magnitude = nullptr) {
  ad::forwardKinematics(model, data, q, qd);
  double L = 0.0, mag = 0.0;
  for (int i = 0; i < data.n; ++i) {
    const Eigen::Vector3d v0 = data.R_in0[i] * data.v[i];
    const Eigen::Vector3d h = data.R_in0[i] * data.inertia[i].cwiseProduct(data.w[i]);
    const double orbital = data.mass[i] * data.o_in0[i].cross(v0).z();
    L += orbital + h.z();
    mag += std::abs(orbital) + std::abs(h.z());
  }
  if (magnitude) *magnitude = mag;
  return L;
}

armopt::core::Table tableFrom(const std::string& csv, const std::string& source = "inputs.csv") {
  std::istringstream in(csv);
  return armopt::core::parseCsv(in, source);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Time grid

TEST(SimulateGrid, SampleTimesAreComputedNotAccumulated) {
  const VectorXd t = ad::sampleTimes(1.0, 100.0);
  ASSERT_EQ(t.size(), 101);
  for (int k = 0; k < 101; ++k) EXPECT_EQ(t[k], k / 100.0);  // bitwise: k / rate
  EXPECT_EQ(t[100], 1.0);

  // 0.3 * 10 = 3.0000000000000004: an integer within 1e-9, so 4 samples and the last exactly 0.3.
  const VectorXd a = ad::sampleTimes(0.3, 10.0);
  ASSERT_EQ(a.size(), 4);
  EXPECT_EQ(a[3], 0.3);
  // 0.7 * 10 = 6.999999999999999: still 8 samples, the last exactly 0.7 (not 7/10 recomputed).
  const VectorXd b = ad::sampleTimes(0.7, 10.0);
  ASSERT_EQ(b.size(), 8);
  EXPECT_EQ(b[7], 0.7);
  // Not a whole number of samples: floor(10.5) + 1 = 11 samples, the last at 1.0 < 1.05.
  const VectorXd c = ad::sampleTimes(1.05, 10.0);
  ASSERT_EQ(c.size(), 11);
  EXPECT_EQ(c[10], 1.0);
}

TEST(SimulateGrid, LogHasTheGridAndTheInitialState) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = swingState();
  const ad::SimulationLog log = ad::simulate(model, x0, ad::Input::zero(), 0.5, 50.0);
  ASSERT_EQ(log.samples(), 26);
  EXPECT_EQ(log.joints(), 3);
  EXPECT_EQ(log.t, ad::sampleTimes(0.5, 50.0));
  EXPECT_EQ(VectorXd(log.q.row(0).transpose()), VectorXd(x0.head(3)));
  EXPECT_EQ(VectorXd(log.qd.row(0).transpose()), VectorXd(x0.tail(3)));
  EXPECT_TRUE(log.u.isZero(0.0));
  EXPECT_GT(log.stats.accepted, 0);
}

// ---------------------------------------------------------------------------------------------
// Validation

TEST(SimulateValidation, RejectsBadArguments) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = swingState();
  expectInvalid([&] { ad::simulate(model, VectorXd::Zero(5), ad::Input(), 1.0, 100.0); }, "needs 6");
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), 0.0, 100.0); }, "duration");
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), -1.0, 100.0); }, "duration");
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), std::nan(""), 100.0); }, "duration");
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), 1.0, 0.0); }, "rate");
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), 1.0, -5.0); }, "rate");
  VectorXd bad = x0;
  bad[2] = INFINITY;
  expectInvalid([&] { ad::simulate(model, bad, ad::Input(), 1.0, 100.0); }, "not finite");
  ad::SimulateOptions o;
  o.sigma_q = -1.0;
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), 1.0, 100.0, o); }, "sigma_q");
  o = {};
  o.rtol = -1e-3;
  expectInvalid([&] { ad::simulate(model, x0, ad::Input(), 1.0, 100.0, o); }, "rtol");
  // An input for 2 joints on a 3-joint arm.
  const ad::Input two = ad::Input::zeroOrderHold(VectorXd::Zero(1), MatrixXd::Zero(1, 2));
  expectInvalid([&] { ad::simulate(model, x0, two, 1.0, 100.0); }, "3 joints");
}

TEST(SimulateValidation, RejectsBadInputTables) {
  expectInvalid([] { ad::Input::zeroOrderHold(tableFrom("time,u1,u2,u3\n0,1,2,3\n"), 3); }, "missing column 't'");
  expectInvalid([] { ad::Input::zeroOrderHold(tableFrom("t,u1,u3\n0,1,3\n"), 3); }, "missing column 'u2'");
  expectInvalid([] { ad::Input::zeroOrderHold(tableFrom("t,u1,u2,u3,u4\n0,1,2,3,4\n"), 3); }, "'u4'");
  // Times that do not increase: the message names the file and the line (line 4 here).
  expectInvalid([] { ad::Input::zeroOrderHold(tableFrom("t,u1,u2,u3\n0,0,0,0\n0.5,1,1,1\n0.5,2,2,2\n"), 3); },
                "inputs.csv:4");
  expectInvalid([] { ad::Input::zeroOrderHold(VectorXd::LinSpaced(3, 0, 1), MatrixXd::Zero(2, 3)); }, "3 times");
  VectorXd back(2);
  back << 0.5, 0.2;
  expectInvalid([] { ad::Input::zeroOrderHold(VectorXd(), MatrixXd()); }, "no rows");
  expectInvalid([&] { ad::Input::zeroOrderHold(back, MatrixXd::Zero(2, 3)); }, "increase");
  expectInvalid([] { ad::Input::callback(nullptr); }, "empty");
}

// ---------------------------------------------------------------------------------------------
// Conservation laws

// The frictionless, unforced arm conserves E = T + V. A chaotic 10 s swing (speeds up to 30 rad/s),
// DOPRI5 at rtol 1e-12: each step commits a local error ~rtol |x| and the energy error is that
// times dE/dx, accumulated over the ~8000 steps. Measured, relative to the swing's energy above the
// lowest pose (E(0) - E_lowest = 27.8 J): 8e-12 at rtol 1e-12, 1.5e-10 at 1e-11 and 1.5e-9 at
// 1e-10. The bound 1e-9 thus holds with a margin of ~100 and has teeth: the simulator's default
// rtol 1e-10 would fail it.
TEST(SimulateConservation, EnergyOfFrictionlessSwing) {
  const ad::Model model = frictionless();
  ad::Data data(model);
  const VectorXd x0 = swingState();
  ad::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const ad::SimulationLog log = ad::simulate(model, x0, ad::Input::zero(), 10.0, 100.0, o);

  // Lowest pose: hanging straight down (q2 = -pi/2, q3 = 0; q1 does not change the height).
  const VectorXd down = (VectorXd(3) << 0.0, -std::numbers::pi / 2, 0.0).finished();
  const double e_lowest = ad::potentialEnergy(model, data, down);
  for (double q2 : {-2.0, -1.6, -1.5, 0.0, 1.0})  // it is a minimum over poses nearby and far
    for (double q3 : {-0.3, 0.0, 0.3, 2.0})
      EXPECT_GE(ad::potentialEnergy(model, data, (VectorXd(3) << 0.0, q2, q3).finished()), e_lowest);
  const double e0 = totalEnergy(model, data, x0.head(3), x0.tail(3));
  const double scale = e0 - e_lowest;
  ASSERT_GT(scale, 1.0);
  double worst = 0.0;
  for (int k = 0; k < log.samples(); ++k) {
    const double e = totalEnergy(model, data, log.q.row(k).transpose(), log.qd.row(k).transpose());
    worst = std::max(worst, std::abs(e - e0));
  }
  EXPECT_LT(worst, 1e-9 * scale) << "worst |E - E0| = " << worst << " J, E0 - E_lowest = " << scale << " J";
  // The swing is large: q3 moves over more than a radian (it is not a near-equilibrium test).
  EXPECT_GT(log.q.col(2).maxCoeff() - log.q.col(2).minCoeff(), 1.0);
}

// With u1 = 0 and no friction nothing exerts a torque about the world z axis (gravity is parallel
// to it, joint 1's constraint torque is perpendicular to it), so L_z is conserved while u2 and u3
// drive the arm. DOPRI5 at the simulator's default rtol 1e-10: L_z is a smooth function of x whose
// error follows the state's, ~rtol relative per step, partly accumulating over the ~2100 steps.
// Judged against the momentum scale (the largest sum of the terms' magnitudes, 17 kg m^2/s here):
// measured 1.6e-10 at rtol 1e-10 (and 1.6e-8 at rtol 1e-8: proportional to rtol). Bound 100 rtol =
// 1e-8: a margin of ~60, and a 100x looser integration would fail it.
TEST(SimulateConservation, AngularMomentumAboutZWhenU1IsZero) {
  const ad::Model model = frictionless();
  ad::Data data(model);
  const VectorXd x0 = swingState();
  const ad::Input drive = ad::Input::callback([](double t, const VectorXd&, VectorXd& u) {
    u << 0.0, 8.0 * std::sin(2.0 * t), -3.0 * std::cos(3.0 * t);
  });
  const ad::SimulationLog log = ad::simulate(model, x0, drive, 5.0, 100.0);
  const double L0 = angularMomentumZ(model, data, x0.head(3), x0.tail(3));
  double scale = 0.0, worst = 0.0;
  for (int k = 0; k < log.samples(); ++k) {
    const VectorXd q = log.q.row(k).transpose(), qd = log.qd.row(k).transpose();
    double mag = 0.0;
    worst = std::max(worst, std::abs(angularMomentumZ(model, data, q, qd, &mag) - L0));
    scale = std::max(scale, mag);
  }
  ASSERT_GT(std::abs(L0), 0.1);
  EXPECT_LT(worst, 1e-8 * scale) << "worst |L - L0| = " << worst << ", scale " << scale;
  // The drive really moved the arm (qd1 changes as the inertia about z changes).
  EXPECT_GT(log.qd.col(0).maxCoeff() - log.qd.col(0).minCoeff(), 0.1);
  // The recorded u is the callback's value at each sample.
  for (int k = 0; k < log.samples(); k += 37) {
    EXPECT_EQ(log.u(k, 0), 0.0);
    EXPECT_EQ(log.u(k, 1), 8.0 * std::sin(2.0 * log.t[k]));
  }
}

// ---------------------------------------------------------------------------------------------
// Zero-order hold

TEST(SimulateZeroOrderHold, SamplesCarryTheHeldValue) {
  const ad::Model model = ad::defaultArm();
  // Columns in any order, an unknown one ignored; rows start after t = 0 and end before T.
  const armopt::core::Table table = tableFrom(
      "u2,t,note,u1,u3\n"
      "1,0.1,7,10,0.5\n"
      "2,0.25,7,20,1\n"
      "3,0.5,7,30,1.5\n"
      "4,0.75,7,40,2\n");
  const ad::Input in = ad::Input::zeroOrderHold(table, 3);
  EXPECT_EQ(in.rowAt(-1.0), 0);
  EXPECT_EQ(in.rowAt(0.1), 0);
  EXPECT_EQ(in.rowAt(0.2499), 0);
  EXPECT_EQ(in.rowAt(0.25), 1);
  EXPECT_EQ(in.rowAt(5.0), 3);
  const ad::SimulationLog log = ad::simulate(model, swingState(), in, 1.0, 100.0);
  ASSERT_EQ(log.samples(), 101);
  for (int k = 0; k < log.samples(); ++k) {
    const double t = log.t[k];
    // Expected row: the first before t = 0.25 (including before the table's first time, 0.1),
    // then the last row with t_k <= t, held past the end (t >= 0.75).
    const int row = t < 0.25 ? 0 : t < 0.5 ? 1 : t < 0.75 ? 2 : 3;
    EXPECT_EQ(log.u(k, 0), 10.0 * (row + 1)) << "t = " << t;
    EXPECT_EQ(log.u(k, 1), 1.0 * (row + 1)) << "t = " << t;
    EXPECT_EQ(log.u(k, 2), 0.5 * (row + 1)) << "t = " << t;
  }
  EXPECT_EQ(log.u(25, 0), 20.0);  // t = 0.25 exactly: the new row is in force
  EXPECT_EQ(log.u(24, 0), 10.0);
}

// The held input is integrated exactly piecewise: one run across the switch equals two runs with
// constant inputs chained at the switch. The switch time 0.37 is not on the sample grid. Both
// integrate the same two smooth pieces at rtol 1e-10 with slightly different steps (the single run
// also carries its step size across the switch), so they agree far better than either's global
// error: measured 5e-13; bound 1e-10 (rad, rad/s). Stepping blindly across the jump would be off by
// orders of magnitude more.
TEST(SimulateZeroOrderHold, MatchesPiecewiseConstantRuns) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = swingState();
  VectorXd ua(3), ub(3);
  ua << 5.0, 12.0, -2.0;
  ub << -4.0, -15.0, 3.0;
  MatrixXd values(2, 3);
  values << ua.transpose(), ub.transpose();
  const double ts = 0.37, T = 1.0;
  const ad::Input both = ad::Input::zeroOrderHold((VectorXd(2) << 0.0, ts).finished(), values);
  const ad::SimulationLog log = ad::simulate(model, x0, both, T, 100.0);

  const ad::SimulationLog first = ad::simulate(model, x0, ad::Input::zeroOrderHold(VectorXd::Zero(1), ua.transpose()), ts, 1.0 / ts);
  ASSERT_EQ(first.samples(), 2);
  VectorXd x_switch(6);
  x_switch << first.q.row(1).transpose(), first.qd.row(1).transpose();
  const ad::SimulationLog second =
      ad::simulate(model, x_switch, ad::Input::zeroOrderHold(VectorXd::Zero(1), ub.transpose()), T - ts, 1.0 / (T - ts));
  ASSERT_EQ(second.samples(), 2);
  const int last = log.samples() - 1;
  EXPECT_LT((log.q.row(last) - second.q.row(1)).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_LT((log.qd.row(last) - second.qd.row(1)).lpNorm<Eigen::Infinity>(), 1e-10);
  // The switch really mattered: a run with ua throughout ends far away.
  const ad::SimulationLog only_a = ad::simulate(model, x0, ad::Input::zeroOrderHold(VectorXd::Zero(1), ua.transpose()), T, 100.0);
  EXPECT_GT((log.qd.row(last) - only_a.qd.row(last)).lpNorm<Eigen::Infinity>(), 0.1);
}

// ---------------------------------------------------------------------------------------------
// Noise

// Noise on q and qd: iid N(0, sigma^2), added after integration. With N draws per quantity the
// sample mean has standard error sigma/sqrt(N) and the sample standard deviation ~sigma/sqrt(2N):
// both must be within 5 standard errors (a false alarm has probability ~1e-6 per check).
TEST(SimulateNoise, StatisticsSeedAndTrueInput) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = swingState();
  const ad::Input in = ad::Input::zeroOrderHold(VectorXd::Zero(1), (MatrixXd(1, 3) << 1.0, 2.0, 3.0).finished());
  ad::SimulateOptions clean;
  const ad::SimulationLog truth = ad::simulate(model, x0, in, 2.0, 1000.0, clean);
  ad::SimulateOptions noisy;
  noisy.sigma_q = 0.01;
  noisy.sigma_qd = 0.05;
  noisy.seed = 42;
  const ad::SimulationLog log = ad::simulate(model, x0, in, 2.0, 1000.0, noisy);
  ASSERT_EQ(log.samples(), truth.samples());

  for (auto [noise, sigma, what] : {std::tuple{MatrixXd(log.q - truth.q), noisy.sigma_q, "q"},
                                    std::tuple{MatrixXd(log.qd - truth.qd), noisy.sigma_qd, "qd"}}) {
    const double N = static_cast<double>(noise.size());
    const double mean = noise.mean();
    const double sd = std::sqrt((noise.array() - mean).square().sum() / (N - 1.0));
    EXPECT_LT(std::abs(mean), 5.0 * sigma / std::sqrt(N)) << what;
    EXPECT_LT(std::abs(sd - sigma), 5.0 * sigma / std::sqrt(2.0 * N)) << what;
  }
  EXPECT_EQ(log.u, truth.u);  // the recorded u is the true u
  EXPECT_EQ(log.t, truth.t);

  // Same seed, same log; another seed, another one; the q noise does not depend on sigma_qd.
  EXPECT_EQ(ad::simulate(model, x0, in, 2.0, 1000.0, noisy).q, log.q);
  ad::SimulateOptions other = noisy;
  other.seed = 43;
  EXPECT_NE(ad::simulate(model, x0, in, 2.0, 1000.0, other).q, log.q);
  ad::SimulateOptions q_only = noisy;
  q_only.sigma_qd = 0.0;
  const ad::SimulationLog qlog = ad::simulate(model, x0, in, 2.0, 1000.0, q_only);
  EXPECT_EQ(qlog.q, log.q);
  EXPECT_EQ(qlog.qd, truth.qd);
}

// ---------------------------------------------------------------------------------------------
// RK4 against DOPRI5

// A smooth case (friction, a smooth feedback controller). Against a DOPRI5 run at rtol 1e-13,
// RK4 with h = 1 ms is off by 2.5e-10 (its C h^4 global error) and DOPRI5 at the default rtol 1e-10
// by 7e-11, so they agree to 2.5e-10 (measured). Bound 1e-8 on every sample (rad, rad/s): a margin
// of 40. A 10x coarser RK4 (error ~1e4x larger: measured 2.9e-6) must be visibly worse, which shows
// the comparison has teeth.
TEST(SimulateIntegrators, Rk4AgreesWithDopri5OnSmoothMotion) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = swingState();
  const ad::Input ctrl = ad::Input::callback([](double t, const VectorXd& x, VectorXd& u) {
    u << -2.0 * x[3], 10.0 * std::cos(t) - 5.0 * x[4], 2.0 * std::sin(3.0 * t) - 2.0 * x[5];
  });
  const ad::SimulationLog a = ad::simulate(model, x0, ctrl, 2.0, 50.0);
  ad::SimulateOptions o;
  o.integrator = ad::IntegratorKind::RungeKutta4;
  o.rk4_step = 1e-3;
  const ad::SimulationLog b = ad::simulate(model, x0, ctrl, 2.0, 50.0, o);
  ASSERT_EQ(a.samples(), b.samples());
  const double dq = (a.q - b.q).lpNorm<Eigen::Infinity>();
  const double dqd = (a.qd - b.qd).lpNorm<Eigen::Infinity>();
  EXPECT_LT(dq, 1e-8);
  EXPECT_LT(dqd, 1e-8);
  EXPECT_EQ(b.stats.evaluations, 4 * b.stats.steps);
  EXPECT_EQ(b.stats.steps, 2000);  // 20 ms between samples, 20 steps each

  o.rk4_step = 1e-2;
  const ad::SimulationLog c = ad::simulate(model, x0, ctrl, 2.0, 50.0, o);
  EXPECT_GT((a.qd - c.qd).lpNorm<Eigen::Infinity>(), 10.0 * dqd);
}

// RK4 lands on the input's switch times (0.3333 here, between samples and off its step grid), so
// it keeps its order across the jump: halving h (1 ms -> 0.5 ms) divides the error against a DOPRI5
// reference (rtol 1e-13, itself ~1e-12 off) by ~16 (measured 16.2, errors 3.8e-8 -> 2.4e-9).
// Stepping across the jump would leave an O(h) error: ratio ~2. Band [12, 20] (the O(h) correction
// of a fast motion, speeds up to ~30 rad/s).
TEST(SimulateIntegrators, Rk4KeepsOrderAcrossZeroOrderHoldSwitch) {
  const ad::Model model = ad::defaultArm();
  MatrixXd values(2, 3);
  values << 5.0, 12.0, -2.0, -4.0, -15.0, 3.0;
  const ad::Input in = ad::Input::zeroOrderHold((VectorXd(2) << 0.0, 0.3333).finished(), values);
  ad::SimulateOptions ref;
  ref.rtol = 1e-13;
  ref.atol = 1e-15;
  const ad::SimulationLog a = ad::simulate(model, swingState(), in, 1.0, 20.0, ref);
  ad::SimulateOptions o;
  o.integrator = ad::IntegratorKind::RungeKutta4;
  o.rk4_step = 1e-3;
  const ad::SimulationLog b1 = ad::simulate(model, swingState(), in, 1.0, 20.0, o);
  o.rk4_step = 5e-4;
  const ad::SimulationLog b2 = ad::simulate(model, swingState(), in, 1.0, 20.0, o);
  const double e1 = (a.qd - b1.qd).lpNorm<Eigen::Infinity>();
  const double e2 = (a.qd - b2.qd).lpNorm<Eigen::Infinity>();
  EXPECT_GT(e1 / e2, 12.0) << e1 << " " << e2;
  EXPECT_LT(e1 / e2, 20.0) << e1 << " " << e2;
  EXPECT_LT(e2, 1e-8);
  EXPECT_EQ(a.u, b1.u);
}

// ---------------------------------------------------------------------------------------------
// CSV

TEST(SimulateCsv, WritesColumnsAndRoundTrips) {
  const ad::Model model = ad::defaultArm();
  ad::SimulateOptions o;
  o.sigma_q = 1e-3;
  const ad::SimulationLog log = ad::simulate(model, swingState(), ad::Input::zero(), 0.2, 100.0, o);
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("armopt_sim_test_" + std::to_string(::getpid()) + ".csv");
  ad::writeSimulationLog(path.string(), log);
  const armopt::core::Table t = armopt::core::readCsv(path.string());
  std::filesystem::remove(path);
  const std::vector<std::string> names{"t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "u1", "u2", "u3"};
  EXPECT_EQ(t.names, names);
  ASSERT_EQ(t.rows(), log.samples());
  EXPECT_EQ(t.column("t"), log.t);
  EXPECT_EQ(t.columns("q", 3), log.q);  // 17 significant digits: exact
  EXPECT_EQ(t.columns("qd", 3), log.qd);
  EXPECT_EQ(t.columns("u", 3), log.u);
  // A log read back is a valid input table (its q, qd columns are ignored).
  EXPECT_NO_THROW(ad::Input::zeroOrderHold(t, 3));
}

// docs/formats.md, Limits: the run's step cap at its boundary (the message names the cap and the
// time reached), noise levels and initial states just inside and just outside their limits.
TEST(SimulateLimits, StepCapNoiseAndInitialState) {
  const ad::Model model = ad::defaultArm();
  const VectorXd x0 = (VectorXd(6) << 0, 0.5, 0.5, 0, 0, 0).finished();
  const ad::SimulationLog probe = ad::simulate(model, x0, ad::Input::zero(), 0.5, 10.0);
  const long needed = probe.stats.steps;
  ad::SimulateOptions o;
  o.max_steps = needed;
  EXPECT_NO_THROW(ad::simulate(model, x0, ad::Input::zero(), 0.5, 10.0, o));
  o.max_steps = needed - 1;
  try {
    ad::simulate(model, x0, ad::Input::zero(), 0.5, 10.0, o);
    ADD_FAILURE() << "expected IntegrationError";
  } catch (const armopt::core::IntegrationError& e) {
    EXPECT_NE(std::string(e.what()).find("max_steps = " + std::to_string(needed - 1)), std::string::npos) << e.what();
    EXPECT_GT(e.t(), 0.0);
  }
  EXPECT_EQ(ad::SimulateOptions{}.max_steps, 2'000'000);

  auto simulateWith = [&](double sigma_q, double sigma_qd, const VectorXd& x) {
    ad::SimulateOptions n;
    n.sigma_q = sigma_q;
    n.sigma_qd = sigma_qd;
    return ad::simulate(model, x, ad::Input::zero(), 0.1, 10.0, n);
  };
  EXPECT_TRUE(simulateWith(10.0, 1000.0, x0).q.allFinite());
  EXPECT_THROW(simulateWith(std::nextafter(10.0, 11.0), 0.0, x0), std::invalid_argument);
  EXPECT_THROW(simulateWith(0.0, std::nextafter(1000.0, 2000.0), x0), std::invalid_argument);
  EXPECT_THROW(simulateWith(1e308, 0.0, x0), std::invalid_argument);
  VectorXd x = x0;
  x[0] = 1e4;
  x[3] = -1e3;
  EXPECT_NO_THROW(simulateWith(0.0, 0.0, x));
  x[0] = std::nextafter(1e4, 2e4);
  EXPECT_THROW(simulateWith(0.0, 0.0, x), std::invalid_argument);
  x[0] = 0.0;
  x[3] = std::nextafter(-1e3, -2e3);
  EXPECT_THROW(simulateWith(0.0, 0.0, x), std::invalid_argument);
}
