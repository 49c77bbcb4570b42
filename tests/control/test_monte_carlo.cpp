// Monte Carlo over plants (control/include/armopt/control/monte_carlo.hpp): the draws have the
// distribution they claim (moments, truncation, correlation from a fit file), the quantiles are
// numpy's, a batch is the same bit for bit for any thread count and each plant reproducible on its
// own, and the issue's bar: 100 plants around SU-1's model tracked by TVLQR with the defaults.
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/controller.hpp"

#include "control/su1.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

namespace {

using namespace armopt::control;

TEST(MonteCarlo, QuantilesAreNumpysLinear) {
  // numpy.quantile([3, 1, 4, 1, 5], [0, 0.5, 0.95, 1]) = 1, 3, 4.8, 5.
  const std::vector<double> v{3, 1, 4, 1, 5};
  EXPECT_DOUBLE_EQ(quantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(quantile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(quantile(v, 0.95), 4.8);
  EXPECT_DOUBLE_EQ(quantile(v, 1.0), 5.0);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(quantile({1.0, inf}, 1.0), inf);
  EXPECT_DOUBLE_EQ(quantile({1.0, 2.0, inf}, 0.5), 2.0);
  EXPECT_THROW(quantile({}, 0.5), std::invalid_argument);
}

TEST(MonteCarlo, SpreadDrawsHaveTheirMomentsAndStayInTheBox) {
  armopt::dynamics::Model m = test::su1Problem().model;
  m.friction = {0.2, 0.1, 0.05};
  const PlantDistribution d = PlantDistribution::fromSpread(m, {0.05, 0.4});
  ASSERT_EQ(d.names().size(), 6u);
  EXPECT_EQ(d.names()[3], "friction1");
  const int draws = 20000;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(6), sum2 = Eigen::VectorXd::Zero(6);
  std::mt19937_64 rng(7);
  for (int k = 0; k < draws; ++k) {
    const Eigen::VectorXd p = d.draw(rng);
    ASSERT_TRUE(((p - d.mean()).cwiseAbs().array() <= 0.5 * d.mean().array()).all());
    sum += p;
    sum2 += p.cwiseAbs2();
  }
  const Eigen::VectorXd mean = sum / draws, var = sum2 / draws - mean.cwiseAbs2();
  for (int j = 0; j < 6; ++j) {
    const double rel = j < 3 ? 0.05 : 0.4, sigma = rel * d.mean()(j);
    // Truncation at 1.25 sigma (friction: 0.5 / 0.4) shrinks the variance: for a standard normal
    // truncated to [-a, a] it is 1 - 2 a phi(a) / (2 Phi(a) - 1).
    const double a = 0.5 / rel, phi = std::exp(-0.5 * a * a) / std::sqrt(2 * M_PI),
                 mass = std::erf(a / std::sqrt(2.0));
    const double truncated = sigma * sigma * (1.0 - 2.0 * a * phi / mass);
    EXPECT_NEAR(mean(j), d.mean()(j), 5.0 * sigma / std::sqrt(draws)) << d.names()[static_cast<std::size_t>(j)];
    EXPECT_NEAR(var(j) / truncated, 1.0, 0.05) << d.names()[static_cast<std::size_t>(j)];
  }
  const armopt::dynamics::Model plant = d.plant(d.mean());
  EXPECT_EQ(plant.friction, m.friction);
  EXPECT_THROW(PlantDistribution::fromSpread(m, {-0.1, 0.2}), std::invalid_argument);
}

nlohmann::json syntheticFit() {
  return nlohmann::json::parse(R"({
    "densities": [{"value": 2800.0, "std": 28.0}, {"value": 2600.0, "std": null}, {"value": 2500.0, "std": 50.0}],
    "friction": [{"value": 0.12, "std": 0.012}],
    "parameters": ["density1", "density3", "friction"],
    "correlation": [[1.0, -0.6, 0.8], [-0.6, 1.0, -0.3], [0.8, -0.3, 1.0]]})");
}

TEST(MonteCarlo, FitDrawsCarryTheFitsCorrelation) {
  const armopt::dynamics::Model& m = test::su1Problem().model;
  const PlantDistribution d = PlantDistribution::fromFit(m, syntheticFit());
  ASSERT_EQ(d.names().size(), 4u);
  EXPECT_EQ(d.names()[3], "friction");
  ASSERT_EQ(d.notes().size(), 1u);
  EXPECT_NE(d.notes()[0].find("density2"), std::string::npos);
  EXPECT_DOUBLE_EQ(d.covariance()(0, 3), 28.0 * 0.012 * 0.8);
  const int draws = 20000;
  Eigen::MatrixXd P(4, draws);
  std::mt19937_64 rng(3);
  for (int k = 0; k < draws; ++k) P.col(k) = d.draw(rng);
  EXPECT_TRUE((P.row(1).array() == 2600.0).all());  // held
  const Eigen::VectorXd mean = P.rowwise().mean();
  const Eigen::MatrixXd C = P.colwise() - mean;
  const Eigen::MatrixXd cov = C * C.transpose() / (draws - 1);
  // std 1-2 % of the value: the box [0.5, 1.5] x is 25 sigma away and changes nothing.
  for (const auto& [i, j] : {std::pair{0, 2}, {0, 3}, {2, 3}}) {
    const double r = cov(i, j) / std::sqrt(cov(i, i) * cov(j, j)), expected = d.covariance()(i, j) /
        std::sqrt(d.covariance()(i, i) * d.covariance()(j, j));
    EXPECT_NEAR(r, expected, 0.02) << i << ", " << j;  // sampling error of r ~ (1 - r^2) / sqrt(N) < 0.01
  }
  EXPECT_NEAR(std::sqrt(cov(3, 3)), 0.012, 0.012 * 0.03);
  EXPECT_EQ(d.plant(d.mean()).friction.size(), 1u);
}

TEST(MonteCarlo, FitFilesThatDoNotFitAreRefused) {
  const armopt::dynamics::Model& m = test::su1Problem().model;
  const auto refused = [&m](nlohmann::json fit, const std::string& part) {
    try {
      PlantDistribution::fromFit(m, fit);
      ADD_FAILURE() << "accepted: " << fit.dump();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  nlohmann::json f = syntheticFit();
  f["densities"].erase(2);
  refused(f, "another arm");
  f = syntheticFit();
  f["correlation"][0][2] = 0.7;
  refused(f, "symmetric");
  f = syntheticFit();
  f["correlation"] = {{1.0, 0.99, 0.99}, {0.99, 1.0, -0.99}, {0.99, -0.99, 1.0}};  // not a correlation
  refused(f, "positive semi-definite");
  f = syntheticFit();
  f["parameters"][1] = "mass3";
  refused(f, "mass3");
  refused(nlohmann::json::object(), "densities");
  EXPECT_THROW(PlantDistribution::fromFitFile(m, "/nonexistent/fit.json"), std::invalid_argument);
}

MonteCarloOptions su1Batch(int plants, int threads) {
  MonteCarloOptions o;
  o.plants = plants;
  o.seed = 11;
  o.threads = threads;
  o.closed_loop.sigma_q = 1e-3;
  o.closed_loop.sigma_qd = 1e-2;
  return o;
}

TEST(MonteCarlo, SameResultForAnyThreadCountAndEachPlantOnItsOwn) {
  const auto ref = test::su1Reference();
  const auto c = makeTvlqrController(ref);
  const PlantDistribution d = PlantDistribution::fromSpread(*ref->model(), {});
  const MonteCarloResult one = runMonteCarlo(d, *ref, *c, su1Batch(6, 1));
  for (int threads : {2, 3, 6}) {
    const MonteCarloResult r = runMonteCarlo(d, *ref, *c, su1Batch(6, threads));
    EXPECT_EQ(r.threads, threads);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_EQ(r.plants[i].parameters, one.plants[i].parameters);
      EXPECT_EQ(r.plants[i].noise_seed, one.plants[i].noise_seed);
      EXPECT_EQ(r.plants[i].final_error, one.plants[i].final_error) << "plant " << i << ", " << threads << " threads";
      EXPECT_EQ(r.plants[i].max_tracking_error, one.plants[i].max_tracking_error);
    }
    EXPECT_EQ(r.final_error_quantiles.p95, one.final_error_quantiles.p95);
    EXPECT_EQ(r.worst, one.worst);
  }
  // Plant 4 of the batch is the first plant of a batch seeded 4 later.
  MonteCarloOptions later = su1Batch(1, 1);
  later.seed += 4;
  const MonteCarloResult alone = runMonteCarlo(d, *ref, *c, later);
  EXPECT_EQ(alone.plants[0].final_error, one.plants[4].final_error);
  // The plants differ from each other and their summary is consistent.
  EXPECT_NE(one.plants[0].parameters, one.plants[1].parameters);
  double worst = 0.0;
  for (const MonteCarloPlant& p : one.plants) worst = std::max(worst, p.final_error);
  EXPECT_EQ(one.final_error_quantiles.max, worst);
  EXPECT_EQ(one.plants[static_cast<std::size_t>(one.worst)].final_error, worst);
  const nlohmann::json j = monteCarloJson(one);
  EXPECT_EQ(j["worst_plant"]["parameters"].size(), 4u);
  EXPECT_EQ(j["final_error_quantiles"]["max"].get<double>(), worst);
}

// The issue's bar: 100 plants (densities 5 % sigma, friction 20 % sigma, truncated to [0.5, 1.5]x),
// sigma_q = 1e-3 rad and sigma_qd = 1e-2 rad/s, TVLQR with the defaults: >= 95 % end within
// 0.02 rad after the 1 s hold. The batch's time is printed, and measured in bench/
// (BM_MonteCarlo100SU1), not asserted: under the sanitizers of the asan preset it runs several
// times slower than a release build.
TEST(MonteCarlo, Su1HundredPlantsTrackedByTvlqrDefaults) {
  const auto ref = test::su1Reference();
  const auto c = makeTvlqrController(ref);
  const PlantDistribution d = PlantDistribution::fromSpread(*ref->model(), {0.05, 0.2});
  const MonteCarloResult r = runMonteCarlo(d, *ref, *c, su1Batch(100, 2));
  std::printf("100 plants, 2 threads: success %.2f, final error p50 %.4f p95 %.4f max %.4f rad, %.2f s\n",
              r.success_rate, r.final_error_quantiles.p50, r.final_error_quantiles.p95, r.final_error_quantiles.max,
              r.seconds);
  const MonteCarloPlant& w = r.plants[static_cast<std::size_t>(r.worst)];
  std::printf("worst plant %d:", r.worst);
  for (std::size_t k = 0; k < r.names.size(); ++k)
    std::printf(" %s %.4g (x%.3f)", r.names[k].c_str(), w.parameters(static_cast<Eigen::Index>(k)),
                w.parameters(static_cast<Eigen::Index>(k)) / r.mean(static_cast<Eigen::Index>(k)));
  std::printf("\n");
  EXPECT_GE(r.success_rate, 0.95);
}

}  // namespace
