// The estimator's own simulation (shooting.hpp): accuracy of its RK4 substeps against a much
// tighter DOPRI5 integration, never stepping across a change of the held torque, and exact
// sensitivities.
#include "fixtures.hpp"

#include "armopt/identification/estimator.hpp"
#include "armopt/identification/shooting.hpp"
// The estimator's private residual block: what Ceres calls.
#include "../../identification/src/shooting_cost.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <utility>
#include <vector>

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;
using armopt::test::LogSpec;

namespace {

// A residual block that counts the evaluations its inner block refused (returned false for).
class CountingCost final : public ceres::CostFunction {
 public:
  explicit CountingCost(std::unique_ptr<ceres::CostFunction> inner) : inner_(std::move(inner)) {
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
    set_num_residuals(inner_->num_residuals());
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const bool ok = inner_->Evaluate(parameters, residuals, jacobians);
    if (!ok) ++refused_;
    return ok;
  }
  int refused() const { return refused_; }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  mutable int refused_ = 0;
};

double maxAngleError(const ai::Log& log, double max_substep) {
  const ad::Model truth = armopt::test::trueArm();
  const ai::ParameterMap map(truth, ai::FitSpec::all(3));
  const Eigen::MatrixXd X = ai::predict(map, log, map.nominalTheta(), armopt::test::startState(), max_substep);
  return (X.topRows(3).transpose() - log.q).cwiseAbs().maxCoeff();
}

}  // namespace

TEST(Shooting, SubstepsNeverSpanASampleInterval) {
  EXPECT_EQ(ai::substepsFor(0.01, 0.002), 5);  // exactly 5, not 6 from rounding
  EXPECT_EQ(ai::substepsFor(0.001, 0.002), 1);
  EXPECT_EQ(ai::substepsFor(0.0101, 0.002), 6);
  EXPECT_THROW(ai::substepsFor(0.0, 0.002), std::invalid_argument);
}

// The point: RK4 at one 10 ms step per sample is biased against 1e-3 rad data, 2 ms
// substeps are accurate far below the noise (~1e-7 rad at worst over 10 s of vigorous motion,
// speeds up to ~17 rad/s), and the error falls as h^4.
TEST(Shooting, Rk4SubstepsAreAccurateFarBelowTheNoise) {
  LogSpec spec;  // 10 s at 100 Hz, noise-free, DOPRI5 at rtol 1e-12
  const ai::Log log = armopt::test::makeLog(spec);
  const double e10 = maxAngleError(log, 10e-3), e5 = maxAngleError(log, 5e-3), e2 = maxAngleError(log, 2e-3),
               e1 = maxAngleError(log, 1e-3);
  char buf[96];
  std::snprintf(buf, sizeof buf, "10ms %.3g 5ms %.3g 2ms %.3g 1ms %.3g", e10, e5, e2, e1);
  RecordProperty("max_angle_error", buf);
  EXPECT_GT(e10, 1e-5);  // a bias of ~5 % of the noise level: visible in a fit
  EXPECT_LT(e2, 1e-6);   // 1000x below sigma_q = 1e-3 rad
  EXPECT_LT(e1, 2e-8);
  // Fourth order: halving h divides the error by ~16 (the 2 -> 1 ms ratio is ~15).
  EXPECT_GT(e5 / e2, 10.0);
  EXPECT_GT(e2 / e1, 8.0);
}

TEST(Shooting, UnevenSamplesAndHeldTorquesMatchTheTruth) {
  // Sample times with intervals of 3..17 ms (on a 1 ms grid); the torque changes at every sample.
  std::mt19937 rng(7);
  std::vector<double> t{0.0};
  while (t.back() < 2.98) t.push_back(t.back() + 1e-3 * std::uniform_int_distribution<int>(3, 17)(rng));
  const Eigen::VectorXd times = Eigen::Map<Eigen::VectorXd>(t.data(), static_cast<Eigen::Index>(t.size()));
  Eigen::MatrixXd u(times.size(), 3);
  for (Eigen::Index k = 0; k < times.size(); ++k)
    u.row(k) << 5 * std::sin(2.1 * times[k]), 8 * std::sin(1.3 * times[k] + 1), 2 * std::cos(3.3 * times[k]);
  const ad::Model truth = armopt::test::trueArm();
  // The truth at 1 kHz, then the rows at the sample times.
  ad::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const auto sim = ad::simulate(truth, armopt::test::startState(), ad::Input::zeroOrderHold(times, u), 3.0, 1000.0, o);
  ai::Log log;
  log.t = times;
  log.q.resize(times.size(), 3);
  log.u = u;
  log.qd.resize(times.size(), 0);
  for (Eigen::Index k = 0; k < times.size(); ++k) {
    const auto row = static_cast<Eigen::Index>(std::lround(times[k] * 1000.0));
    ASSERT_NEAR(sim.t[row], times[k], 1e-12);
    log.q.row(k) = sim.q.row(row);
  }
  const ai::ParameterMap map(truth, ai::FitSpec::all(3));
  const Eigen::MatrixXd X = ai::predict(map, log, map.nominalTheta(), armopt::test::startState());
  EXPECT_LT((X.topRows(3).transpose() - log.q).cwiseAbs().maxCoeff(), 1e-7);
}

// The sensitivities by the chain rule through the Jet step Jacobians are the derivatives of the
// simulation itself: against central differences of the same simulation.
TEST(Shooting, SensitivitiesMatchFiniteDifferences) {
  LogSpec spec;
  spec.duration = 2.0;
  const ai::Log log = armopt::test::makeLog(spec);
  const ad::Model model = armopt::test::nominalArm();
  for (const auto& fit : {std::string("friction,densities"), std::string("friction:per-joint,density2")}) {
    const ai::ParameterMap map(model, ai::FitSpec::parse(fit, 3));
    ai::ShootingSimulator sim(map);
    const int nf = map.nf(), nx = 6, nc = nx + nf;
    Eigen::VectorXd theta = map.nominalTheta() * 1.05;
    Eigen::VectorXd x0 = armopt::test::startState();
    sim.setTheta(theta);
    Eigen::MatrixXd X, S, Xa, Xb;
    const int first = 20, last = 150;
    sim.simulate(log, first, last, x0, X, S);
    ASSERT_EQ(S.cols(), (last - first + 1) * nc);
    Eigen::VectorXd z(nc);
    z << x0, theta;
    for (int c = 0; c < nc; ++c) {
      const double h = 1e-6;
      Eigen::VectorXd za = z, zb = z;
      za[c] += h;
      zb[c] -= h;
      sim.setTheta(za.tail(nf));
      sim.simulate(log, first, last, za.head(nx), Xa);
      sim.setTheta(zb.tail(nf));
      sim.simulate(log, first, last, zb.head(nx), Xb);
      const Eigen::MatrixXd fd = (Xa - Xb) / (2 * h);
      for (int k = 0; k <= last - first; ++k) {
        const Eigen::VectorXd exact = S.col(static_cast<Eigen::Index>(k) * nc + c);
        EXPECT_LE((exact - fd.col(k)).cwiseAbs().maxCoeff(), 1e-6 * std::max(1.0, exact.cwiseAbs().maxCoeff()))
            << fit << ": column " << c << ", sample " << k;
      }
    }
    // Values with and without sensitivities agree (to rounding: the two paths sum the RK4 stages
    // in different orders).
    sim.setTheta(theta);
    sim.simulate(log, first, last, x0, Xa);
    EXPECT_LT((Xa - X).cwiseAbs().maxCoeff(), 1e-10) << fit;
  }
}

// docs/formats.md, Limits: a parameter step into a negative density is refused by name outside a
// solver, and inside Ceres' callback (the residual block of every fit) it makes the evaluation
// return false, with no exception crossing Ceres, so that Ceres shrinks its step.
TEST(Shooting, ANegativeDensityStepIsRefusedWithoutAnExceptionThroughCeres) {
  LogSpec spec;
  spec.duration = 1.0;
  const ai::Log log = armopt::test::makeLog(spec);
  const ad::Model nominal = armopt::test::nominalArm();
  const ai::ParameterMap map(nominal, ai::FitSpec::all(3));
  Eigen::VectorXd theta = map.nominalTheta();
  theta[1] = -0.5;  // density 2 at minus half its nominal value
  try {
    ai::predict(map, log, theta, armopt::test::startState());
    ADD_FAILURE() << "a negative density was simulated";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("density 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not physical"), std::string::npos) << e.what();
  }

  const int last = static_cast<int>(log.t.size()) - 1;
  ai::detail::ShootingCost cost(map, log, 0, last, false, ai::detail::Weights{}, ai::kDefaultMaxSubstep);
  Eigen::VectorXd s = armopt::test::startState();
  std::vector<const double*> blocks;
  for (int j = 0; j < map.nf(); ++j) blocks.push_back(&theta[j]);
  blocks.push_back(s.data());
  std::vector<double> residuals(static_cast<std::size_t>(cost.num_residuals()));
  std::vector<std::vector<double>> jac;
  std::vector<double*> jacobians;
  for (const int size : cost.parameter_block_sizes()) {
    jac.emplace_back(residuals.size() * static_cast<std::size_t>(size));
    jacobians.push_back(jac.back().data());
  }
  bool ok = true;
  EXPECT_NO_THROW(ok = cost.Evaluate(blocks.data(), residuals.data(), nullptr));
  EXPECT_FALSE(ok);
  ok = true;
  EXPECT_NO_THROW(ok = cost.Evaluate(blocks.data(), residuals.data(), jacobians.data()));
  EXPECT_FALSE(ok);

  // A whole Ceres solve started there: the refused evaluations do not end the fit in an
  // exception; from the physical start the same block evaluates.
  // Copied into theta's own storage: `theta = map.nominalTheta()` would move the temporary's buffer
  // in and leave `blocks` pointing at freed memory.
  const Eigen::VectorXd nominal_theta = map.nominalTheta();
  theta = nominal_theta;
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residuals.data(), jacobians.data()));
  theta[1] = -0.5;
  ceres::Problem problem;
  std::vector<double*> mutable_blocks;
  for (int j = 0; j < map.nf(); ++j) mutable_blocks.push_back(&theta[j]);
  mutable_blocks.push_back(s.data());
  problem.AddResidualBlock(new ai::detail::ShootingCost(map, log, 0, last, false, ai::detail::Weights{},
                                                         ai::kDefaultMaxSubstep),
                           nullptr, mutable_blocks);
  ceres::Solver::Options o;
  o.max_num_iterations = 5;
  ceres::Solver::Summary summary;
  EXPECT_NO_THROW(ceres::Solve(o, &problem, &summary));
  EXPECT_EQ(summary.termination_type, ceres::FAILURE) << summary.message;  // no step from a refused start

  // Started at a physical point, density 2 at 3x nominal, the first trust-region steps overshoot
  // into a negative density: those evaluations are refused, Ceres treats each as a step of
  // infinite cost and shrinks its radius, and the fit still lands where the fit from the nominal
  // start does. That one lands ~4e-9 from the truth (the estimator's RK4 against the DOPRI5 truth
  // of this noise-free log); the refused steps must not move it on that scale (bound 1e-7).
  auto fitFrom = [&](double density2, int& refused) {
    Eigen::VectorXd t = nominal_theta, x0 = armopt::test::startState();
    t[1] = density2;
    std::vector<double*> b;
    for (int j = 0; j < map.nf(); ++j) b.push_back(&t[j]);
    b.push_back(x0.data());
    ceres::Problem p;
    auto* counting = new CountingCost(std::make_unique<ai::detail::ShootingCost>(
        map, log, 0, last, false, ai::detail::Weights{}, ai::kDefaultMaxSubstep));
    p.AddResidualBlock(counting, nullptr, b);
    ceres::Solver::Options so;
    so.max_num_iterations = 50;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary ss;
    EXPECT_NO_THROW(ceres::Solve(so, &p, &ss));
    EXPECT_EQ(ss.termination_type, ceres::CONVERGENCE) << ss.message;
    refused = counting->refused();
    return t;
  };
  int refused_nominal = -1, refused_far = -1;
  const Eigen::VectorXd from_nominal = fitFrom(nominal_theta[1], refused_nominal);
  const Eigen::VectorXd from_far = fitFrom(3.0 * nominal_theta[1], refused_far);
  EXPECT_EQ(refused_nominal, 0);
  EXPECT_GT(refused_far, 0) << "the steps from 3x nominal should have entered a negative density";
  const ad::Model true_arm = armopt::test::trueArm();
  const Eigen::VectorXd truth = map.scaled(Eigen::Vector4d(true_arm.links[0].density, true_arm.links[1].density,
                                                           true_arm.links[2].density, true_arm.friction[0]));
  EXPECT_LT((from_nominal - truth).cwiseAbs().maxCoeff(), 1e-7) << from_nominal.transpose();
  EXPECT_LT((from_far - from_nominal).cwiseAbs().maxCoeff(), 1e-7) << from_far.transpose();
  std::printf("refused steps from 3x nominal density 2: %d; |theta - truth| %.2e\n", refused_far,
              (from_far - truth).cwiseAbs().maxCoeff());
}
